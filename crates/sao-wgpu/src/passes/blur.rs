//! Passes 4 and 5, the bilateral blur (DESIGN.md §3.4), driving `blur.wgsl`: the horizontal
//! pass is a compute dispatch into the RGBA8 AO + key intermediate; the vertical pass draws a
//! full-screen triangle into the R8Unorm visibility target (r8unorm is always renderable but
//! not a core storage format).

use std::mem::size_of;

use sao::SaoUniforms;

use super::{bind_group, compute_pipeline, groups, shader, storage_entry, texture_entry, uniform_entry};

/// Format of the final visibility target.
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
        let module = shader(device, "sao.blur", include_str!("blur.wgsl"));
        let h_pipeline = compute_pipeline(device, "sao.blur_h", &h_layout, &module, "blur_h", &[]);
        let v_pipeline_layout = device.create_pipeline_layout(&wgpu::PipelineLayoutDescriptor {
            label: Some("sao.blur_v"),
            bind_group_layouts: &[Some(&v_layout)],
            immediate_size: 0,
        });
        let v_pipeline = device.create_render_pipeline(&wgpu::RenderPipelineDescriptor {
            label: Some("sao.blur_v"),
            layout: Some(&v_pipeline_layout),
            vertex: wgpu::VertexState {
                module: &module,
                entry_point: Some("fullscreen"),
                compilation_options: Default::default(),
                buffers: &[],
            },
            primitive: wgpu::PrimitiveState::default(),
            depth_stencil: None,
            multisample: wgpu::MultisampleState::default(),
            fragment: Some(wgpu::FragmentState {
                module: &module,
                entry_point: Some("blur_v"),
                compilation_options: Default::default(),
                targets: &[Some(wgpu::ColorTargetState {
                    format: VISIBILITY_FORMAT,
                    blend: None,
                    write_mask: wgpu::ColorWrites::RED,
                })],
            }),
            multiview_mask: None,
            cache: None,
        });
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
