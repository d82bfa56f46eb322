//! Half resolution's depth-aware bilateral upsample (`sao::upsample`), driving
//! `upsample.wgsl`: a full-screen triangle into a full-size R8Unorm target, reading the
//! half-size blurred visibility and keys and the full-size z. (The half-size z that the
//! passes before it run on comes from [`super::minify::MinifyPass::record_half_depth`].)

use std::mem::size_of;
use std::sync::OnceLock;

use sao::SaoUniforms;

use super::blur::VISIBILITY_FORMAT;
use super::{
    bind_group, color_target, fullscreen_pipeline, fullscreen_shader, texture_entry, uniform_entry,
    uniform_slot, Ctx,
};

/// Layout and pipeline (compiled on first use, i.e. only with half resolution) of the
/// upsample pass.
#[derive(Debug)]
pub(crate) struct UpsamplePass {
    layout: wgpu::BindGroupLayout,
    pipeline: OnceLock<wgpu::RenderPipeline>,
}

impl UpsamplePass {
    pub(crate) fn new(device: &wgpu::Device) -> UpsamplePass {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.upsample"),
            entries: &[
                uniform_entry(0, fragment, size_of::<SaoUniforms>() as u64, true),
                texture_entry(1, fragment, unfilterable),
                texture_entry(2, fragment, unfilterable),
                texture_entry(3, fragment, unfilterable),
            ],
        });
        UpsamplePass {
            layout,
            pipeline: OnceLock::new(),
        }
    }

    /// The pipeline, compiled on first use.
    pub(crate) fn prepare(&self, ctx: &Ctx) -> &wgpu::RenderPipeline {
        self.pipeline.get_or_init(|| {
            let module = fullscreen_shader(&ctx.device, "sao.upsample", include_str!("upsample.wgsl"));
            fullscreen_pipeline(
                ctx,
                "sao.upsample",
                &[&self.layout],
                &module,
                "upsample",
                &[],
                &[color_target(VISIBILITY_FORMAT, wgpu::ColorWrites::RED)],
            )
        })
    }

    /// Labels of the pipelines compiled so far.
    pub(crate) fn compiled(&self, out: &mut Vec<&'static str>) {
        if self.pipeline.get().is_some() {
            out.push("sao.upsample");
        }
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
                uniform_slot(uniforms, size_of::<SaoUniforms>() as u64),
                wgpu::BindingResource::TextureView(half_visibility),
                wgpu::BindingResource::TextureView(half_ao_key),
                wgpu::BindingResource::TextureView(full_z),
            ],
        )
    }

    /// Records the pass; `offset` picks the view's full-size uniforms.
    pub(crate) fn record(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        (bind_group, offset): (&wgpu::BindGroup, u32),
    ) {
        pass.set_pipeline(self.prepare(ctx));
        pass.set_bind_group(0, bind_group, &[offset]);
        pass.draw(0..3, 0..1);
    }
}
