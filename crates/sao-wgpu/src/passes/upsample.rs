//! Half resolution's depth-aware bilateral upsample (`sao::upsample`), driving
//! `upsample.wgsl`: a full-screen triangle into a full-size R8Unorm target, reading the
//! half-size blurred visibility and keys and the full-size z. (The half-size z that the
//! passes before it run on comes from [`super::minify::MinifyPass::record_half_depth`].)

use std::mem::size_of;

use sao::SaoUniforms;

use super::blur::VISIBILITY_FORMAT;
use super::{bind_group, color_target, fullscreen_pipeline, fullscreen_shader, texture_entry, uniform_entry};

/// Layout and pipeline of the upsample pass.
#[derive(Debug)]
pub(crate) struct UpsamplePass {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::RenderPipeline,
}

impl UpsamplePass {
    pub(crate) fn new(device: &wgpu::Device) -> UpsamplePass {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.upsample"),
            entries: &[
                uniform_entry(0, fragment, size_of::<SaoUniforms>() as u64),
                texture_entry(1, fragment, unfilterable),
                texture_entry(2, fragment, unfilterable),
                texture_entry(3, fragment, unfilterable),
            ],
        });
        let module = fullscreen_shader(device, "sao.upsample", include_str!("upsample.wgsl"));
        let pipeline = fullscreen_pipeline(
            device,
            "sao.upsample",
            &[&layout],
            &module,
            "upsample",
            &[color_target(VISIBILITY_FORMAT, wgpu::ColorWrites::RED)],
        );
        UpsamplePass { layout, pipeline }
    }

    /// `uniforms` are the full-size ones; the views in `upsample.wgsl`'s binding order.
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        half_visibility: &wgpu::TextureView,
        half_ao_key: &wgpu::TextureView,
        full_z: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.upsample",
            &self.layout,
            [
                uniforms.as_entire_binding(),
                wgpu::BindingResource::TextureView(half_visibility),
                wgpu::BindingResource::TextureView(half_ao_key),
                wgpu::BindingResource::TextureView(full_z),
            ],
        )
    }

    pub(crate) fn record(&self, pass: &mut wgpu::RenderPass<'_>, bind_group: &wgpu::BindGroup) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
