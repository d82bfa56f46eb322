//! Passes 4 and 5, the bilateral blur (DESIGN.md §3.4), driving `blur.wgsl`: both draw a
//! full-screen triangle, the horizontal pass into the RGBA8 AO + key intermediate, the
//! vertical pass into an R8Unorm target (r8unorm is always renderable but not a core
//! storage format): the output, or half resolution's half-size visibility, or the frame's
//! visibility that temporal accumulation reads.

use std::mem::size_of;
use std::sync::OnceLock;

use sao::constants::MAX_BLUR_RADIUS;
use sao::SaoUniforms;

use super::{
    bind_group, color_target, fullscreen_pipeline, fullscreen_shader, texture_entry, uniform_entry,
    uniform_slot, Ctx,
};
use crate::pass::AO_KEY_FORMAT;

/// Format of the 8-bit visibility targets (the output and the R8Unorm intermediates).
pub(crate) const VISIBILITY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R8Unorm;

/// One pipeline per blur radius 0..=MAX_BLUR_RADIUS (the `BLUR_RADIUS` override constant).
const RADII: usize = MAX_BLUR_RADIUS as usize + 1;

/// Labels of the horizontal pass's pipelines, by radius.
const H_LABELS: [&str; RADII] = [
    "sao.blur_h.r0",
    "sao.blur_h.r1",
    "sao.blur_h.r2",
    "sao.blur_h.r3",
    "sao.blur_h.r4",
    "sao.blur_h.r5",
    "sao.blur_h.r6",
];

/// Labels of the vertical pass's pipelines, by radius.
const V_LABELS: [&str; RADII] = [
    "sao.blur_v.r0",
    "sao.blur_v.r1",
    "sao.blur_v.r2",
    "sao.blur_v.r3",
    "sao.blur_v.r4",
    "sao.blur_v.r5",
    "sao.blur_v.r6",
];

/// Layouts and pipelines of both blur passes (module and pipelines compiled on first use,
/// a pipeline per pass and blur radius: `blur.wgsl` explains why the radius is a constant).
#[derive(Debug)]
pub(crate) struct BlurPass {
    h_layout: wgpu::BindGroupLayout,
    v_layout: wgpu::BindGroupLayout,
    module: OnceLock<wgpu::ShaderModule>,
    h_pipelines: [OnceLock<wgpu::RenderPipeline>; RADII],
    v_pipelines: [OnceLock<wgpu::RenderPipeline>; RADII],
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
            h_pipelines: Default::default(),
            v_pipelines: Default::default(),
        }
    }

    fn module(&self, ctx: &Ctx) -> &wgpu::ShaderModule {
        self.module
            .get_or_init(|| fullscreen_shader(&ctx.device, "sao.blur", include_str!("blur.wgsl")))
    }

    /// The pipeline of one pass (`entry_point` `blur_h` or `blur_v`) for `radius`.
    fn pipeline<'a>(&'a self, ctx: &Ctx, horizontal: bool, radius: u32) -> &'a wgpu::RenderPipeline {
        assert!(
            radius <= MAX_BLUR_RADIUS,
            "Settings::validate bounds the blur radius"
        );
        let r = radius as usize;
        let (slot, label, layout, entry_point, target) = if horizontal {
            let target = color_target(AO_KEY_FORMAT, wgpu::ColorWrites::ALL);
            (
                &self.h_pipelines[r],
                H_LABELS[r],
                &self.h_layout,
                "blur_h",
                target,
            )
        } else {
            let target = color_target(VISIBILITY_FORMAT, wgpu::ColorWrites::RED);
            (
                &self.v_pipelines[r],
                V_LABELS[r],
                &self.v_layout,
                "blur_v",
                target,
            )
        };
        slot.get_or_init(|| {
            fullscreen_pipeline(
                ctx,
                label,
                &[layout],
                self.module(ctx),
                entry_point,
                &[("BLUR_RADIUS", f64::from(radius))],
                &[target],
            )
        })
    }

    /// Compiles both passes' pipelines for `radius`.
    pub(crate) fn prepare(&self, ctx: &Ctx, radius: u32) {
        self.pipeline(ctx, true, radius);
        self.pipeline(ctx, false, radius);
    }

    /// Labels of the pipelines compiled so far, horizontal before vertical, by radius.
    pub(crate) fn compiled(&self, out: &mut Vec<&'static str>) {
        for (pipelines, labels) in [(&self.h_pipelines, H_LABELS), (&self.v_pipelines, V_LABELS)] {
            for (pipeline, label) in pipelines.iter().zip(labels) {
                if pipeline.get().is_some() {
                    out.push(label);
                }
            }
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

    /// Records the horizontal pass of blur radius `radius` into a render pass whose target
    /// is the blurred AO + key texture; `offset` picks the view's uniforms.
    pub(crate) fn record_h(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        radius: u32,
        (bind_group, offset): (&wgpu::BindGroup, u32),
    ) {
        pass.set_pipeline(self.pipeline(ctx, true, radius));
        pass.set_bind_group(0, bind_group, &[offset]);
        pass.draw(0..3, 0..1);
    }

    /// Records the vertical pass of blur radius `radius`; `offset` picks the view's uniforms.
    pub(crate) fn record_v(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        radius: u32,
        (bind_group, offset): (&wgpu::BindGroup, u32),
    ) {
        pass.set_pipeline(self.pipeline(ctx, false, radius));
        pass.set_bind_group(0, bind_group, &[offset]);
        pass.draw(0..3, 0..1);
    }
}
