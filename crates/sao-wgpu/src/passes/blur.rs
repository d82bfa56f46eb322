//! Passes 4 and 5, the bilateral blur (DESIGN.md §3.4), driving `blur.wgsl`: the horizontal
//! pass is a compute dispatch into the RGBA8 AO + key intermediate; the vertical pass draws a
//! full-screen triangle into an R8Unorm target (r8unorm is always renderable but not a core
//! storage format): the output, or half resolution's half-size visibility, or the frame's
//! visibility that temporal accumulation reads.

use std::mem::size_of;

use sao::SaoUniforms;

use super::{
    bind_group, color_target, compute_pipeline, fullscreen_pipeline, fullscreen_shader, groups,
    storage_entry, texture_entry, uniform_entry,
};

/// Format of the 8-bit visibility targets (the output and the R8Unorm intermediates).
pub(crate) const VISIBILITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Unorm;

/// Layouts and pipelines of both blur passes.
#[derive(Debug)]
pub(crate) struct BlurPass {
    h_layout: wgpu::BindGroupLayout,
    h_pipeline: wgpu::ComputePipeline,
    v_layout: wgpu::BindGroupLayout,
    v_pipeline: wgpu::RenderPipeline,
}

impl BlurPass {
    pub(crate) fn new(device: &wgpu::Device) -> BlurPass {
        let uniform_size = size_of::<SaoUniforms>() as u64;
        let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
        let h_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.blur_h"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::COMPUTE, uniform_size),
                texture_entry(1, wgpu::ShaderStages::COMPUTE, unfilterable),
                storage_entry(2, wgpu::TextureFormat::Rgba8Unorm),
            ],
        });
        let v_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.blur_v"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::FRAGMENT, uniform_size),
                texture_entry(1, wgpu::ShaderStages::FRAGMENT, unfilterable),
            ],
        });
        let module = fullscreen_shader(device, "sao.blur", include_str!("blur.wgsl"));
        let h_pipeline = compute_pipeline(device, "sao.blur_h", &h_layout, &module, "blur_h", &[]);
        let v_pipeline = fullscreen_pipeline(
            device,
            "sao.blur_v",
            &[&v_layout],
            &module,
            "blur_v",
            &[color_target(VISIBILITY_FORMAT, wgpu::ColorWrites::RED)],
        );
        BlurPass {
            h_layout,
            h_pipeline,
            v_layout,
            v_pipeline,
        }
    }

    pub(crate) fn h_bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        src: &wgpu::TextureView,
        dst: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.blur_h",
            &self.h_layout,
            [
                uniforms.as_entire_binding(),
                wgpu::BindingResource::TextureView(src),
                wgpu::BindingResource::TextureView(dst),
            ],
        )
    }

    pub(crate) fn v_bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        src: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.blur_v",
            &self.v_layout,
            [
                uniforms.as_entire_binding(),
                wgpu::BindingResource::TextureView(src),
            ],
        )
    }

    pub(crate) fn record_h(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        bind_group: &wgpu::BindGroup,
        size: (u32, u32),
    ) {
        pass.set_pipeline(&self.h_pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(groups(size.0), groups(size.1), 1);
    }

    pub(crate) fn record_v(&self, pass: &mut wgpu::RenderPass<'_>, bind_group: &wgpu::BindGroup) {
        pass.set_pipeline(&self.v_pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
