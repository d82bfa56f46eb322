//! Passes 4 and 5, the bilateral blur (DESIGN.md §3.4), driving `blur.wgsl`: both draw a
//! full-screen triangle, the horizontal pass into the RGBA8 AO + key intermediate, the
//! vertical pass into an R8Unorm target (r8unorm is always renderable but not a core
//! storage format): the output, or half resolution's half-size visibility, or the frame's
//! visibility that temporal accumulation reads.

use std::mem::size_of;
use std::sync::OnceLock;

use sao::SaoUniforms;

use super::{
    bind_group, color_target, fullscreen_pipeline, fullscreen_shader, texture_entry, uniform_entry,
    uniform_slot, Ctx,
};
use crate::pass::AO_KEY_FORMAT;

/// Format of the 8-bit visibility targets (the output and the R8Unorm intermediates).
pub(crate) const VISIBILITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Unorm;

/// Layouts and pipelines of both blur passes (module and pipelines compiled on first use).
#[derive(Debug)]
pub(crate) struct BlurPass {
    h_layout: wgpu::BindGroupLayout,
    v_layout: wgpu::BindGroupLayout,
    module: OnceLock<wgpu::ShaderModule>,
    h_pipeline: OnceLock<wgpu::RenderPipeline>,
    v_pipeline: OnceLock<wgpu::RenderPipeline>,
}

impl BlurPass {
    pub(crate) fn new(device: &wgpu::Device) -> BlurPass {
        let uniform_size = size_of::<SaoUniforms>() as u64;
        let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
        let h_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.blur_h"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::FRAGMENT, uniform_size, true),
                texture_entry(1, wgpu::ShaderStages::FRAGMENT, unfilterable),
            ],
        });
        let v_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.blur_v"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::FRAGMENT, uniform_size, true),
                texture_entry(1, wgpu::ShaderStages::FRAGMENT, unfilterable),
            ],
        });
        BlurPass {
            h_layout,
            v_layout,
            module: OnceLock::new(),
            h_pipeline: OnceLock::new(),
            v_pipeline: OnceLock::new(),
        }
    }

    fn module(&self, ctx: &Ctx) -> &wgpu::ShaderModule {
        self.module
            .get_or_init(|| fullscreen_shader(&ctx.device, "sao.blur", include_str!("blur.wgsl")))
    }

    fn h(&self, ctx: &Ctx) -> &wgpu::RenderPipeline {
        self.h_pipeline.get_or_init(|| {
            fullscreen_pipeline(
                ctx,
                "sao.blur_h",
                &[&self.h_layout],
                self.module(ctx),
                "blur_h",
                &[],
                &[color_target(AO_KEY_FORMAT, wgpu::ColorWrites::ALL)],
            )
        })
    }

    fn v(&self, ctx: &Ctx) -> &wgpu::RenderPipeline {
        self.v_pipeline.get_or_init(|| {
            fullscreen_pipeline(
                ctx,
                "sao.blur_v",
                &[&self.v_layout],
                self.module(ctx),
                "blur_v",
                &[],
                &[color_target(VISIBILITY_FORMAT, wgpu::ColorWrites::RED)],
            )
        })
    }

    /// Compiles both pipelines.
    pub(crate) fn prepare(&self, ctx: &Ctx) {
        self.h(ctx);
        self.v(ctx);
    }

    /// Labels of the pipelines compiled so far.
    pub(crate) fn compiled(&self, out: &mut Vec<&'static str>) {
        if self.h_pipeline.get().is_some() {
            out.push("sao.blur_h");
        }
        if self.v_pipeline.get().is_some() {
            out.push("sao.blur_v");
        }
    }

    pub(crate) fn h_bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        src: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.blur_h",
            &self.h_layout,
            [
                uniform_slot(uniforms, size_of::<SaoUniforms>() as u64),
                wgpu::BindingResource::TextureView(src),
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
                uniform_slot(uniforms, size_of::<SaoUniforms>() as u64),
                wgpu::BindingResource::TextureView(src),
            ],
        )
    }

    /// Records the horizontal pass into a render pass whose target is the blurred AO + key
    /// texture; `offset` picks the view's uniforms.
    pub(crate) fn record_h(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        (bind_group, offset): (&wgpu::BindGroup, u32),
    ) {
        pass.set_pipeline(self.h(ctx));
        pass.set_bind_group(0, bind_group, &[offset]);
        pass.draw(0..3, 0..1);
    }

    /// Records the vertical pass; `offset` picks the view's uniforms.
    pub(crate) fn record_v(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        (bind_group, offset): (&wgpu::BindGroup, u32),
    ) {
        pass.set_pipeline(self.v(ctx));
        pass.set_bind_group(0, bind_group, &[offset]);
        pass.draw(0..3, 0..1);
    }
}
