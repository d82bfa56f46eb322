//! Pass 1, camera-space z (DESIGN.md §3.1), driving `csz.wgsl`: depth texture in, level 0 of
//! the z pyramid out (a full-screen triangle into that R32Float mip). Two pipelines, for depth formats (`Depth32Float`, `Depth24Plus`, the
//! depth aspect of the stencil formats, `Depth16Unorm`: bound as `texture_depth_2d`) and
//! `R32Float` (bound as `texture_2d<f32>`), each compiled on first use; which depth
//! *meaning* (window, linear, distance) the values have is a uniform.

use std::mem::size_of;
use std::sync::OnceLock;

use sao::SaoUniforms;

use super::{
    bind_group, color_target, fullscreen_pipeline, fullscreen_shader, texture_entry, uniform_entry,
    uniform_slot, Ctx,
};
use crate::pass::Z_FORMAT;

/// How the depth texture is bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum DepthBinding {
    /// A depth format's depth aspect: `texture_depth_2d`.
    Depth,
    /// `R32Float`: `texture_2d<f32>`, unfilterable.
    Float,
}

const DEPTH_DECL: &str = "
@group(0) @binding(1) var depth_in: texture_depth_2d;
fn load_depth(p: vec2<i32>) -> f32 { return textureLoad(depth_in, p, 0); }
";
const FLOAT_DECL: &str = "
@group(0) @binding(1) var depth_in: texture_2d<f32>;
fn load_depth(p: vec2<i32>) -> f32 { return textureLoad(depth_in, p, 0).x; }
";

/// One way of binding the depth: its layout (made up front, it is cheap) and its pipeline
/// (compiled on first use).
#[derive(Debug)]
struct Variant {
    binding: DepthBinding,
    layout: wgpu::BindGroupLayout,
    pipeline: OnceLock<wgpu::RenderPipeline>,
}

impl Variant {
    fn decl(&self) -> (&'static str, &'static str) {
        match self.binding {
            DepthBinding::Depth => (DEPTH_DECL, "sao.csz.depth"),
            DepthBinding::Float => (FLOAT_DECL, "sao.csz.r32float"),
        }
    }
}

/// Layouts and pipelines of the CSZ pass.
#[derive(Debug)]
pub(crate) struct CszPass {
    depth: Variant,
    float: Variant,
}

impl CszPass {
    pub(crate) fn new(device: &wgpu::Device) -> CszPass {
        let variant = |binding: DepthBinding| {
            let (sample_type, label) = match binding {
                DepthBinding::Depth => (wgpu::TextureSampleType::Depth, "sao.csz.depth"),
                DepthBinding::Float => (
                    wgpu::TextureSampleType::Float { filterable: false },
                    "sao.csz.r32float",
                ),
            };
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &[
                    uniform_entry(
                        0,
                        wgpu::ShaderStages::FRAGMENT,
                        size_of::<SaoUniforms>() as u64,
                        true,
                    ),
                    texture_entry(1, wgpu::ShaderStages::FRAGMENT, sample_type),
                ],
            });
            Variant {
                binding,
                layout,
                pipeline: OnceLock::new(),
            }
        };
        CszPass {
            depth: variant(DepthBinding::Depth),
            float: variant(DepthBinding::Float),
        }
    }

    fn variant(&self, binding: DepthBinding) -> &Variant {
        match binding {
            DepthBinding::Depth => &self.depth,
            DepthBinding::Float => &self.float,
        }
    }

    /// The pipeline for `binding`, compiled on first use.
    pub(crate) fn pipeline(&self, ctx: &Ctx, binding: DepthBinding) -> &wgpu::RenderPipeline {
        let variant = self.variant(binding);
        variant.pipeline.get_or_init(|| {
            let (decl, label) = variant.decl();
            let source = format!("{}{decl}", include_str!("csz.wgsl"));
            let module = fullscreen_shader(&ctx.device, label, &source);
            fullscreen_pipeline(
                ctx,
                label,
                &[&variant.layout],
                &module,
                "csz",
                &[],
                &[color_target(Z_FORMAT, wgpu::ColorWrites::RED)],
            )
        })
    }

    /// Labels of the pipelines compiled so far.
    pub(crate) fn compiled(&self, out: &mut Vec<&'static str>) {
        for v in [&self.depth, &self.float] {
            if v.pipeline.get().is_some() {
                out.push(v.decl().1);
            }
        }
    }

    /// The bind group for one depth view.
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        binding: DepthBinding,
        uniforms: &wgpu::Buffer,
        depth: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.csz",
            &self.variant(binding).layout,
            [
                uniform_slot(uniforms, size_of::<SaoUniforms>() as u64),
                wgpu::BindingResource::TextureView(depth),
            ],
        )
    }

    /// Records the pass into a render pass whose target is level 0 of the z pyramid (or the
    /// full-size z); `offset` picks the view's uniforms.
    pub(crate) fn record(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        binding: DepthBinding,
        (bind_group, offset): (&wgpu::BindGroup, u32),
    ) {
        pass.set_pipeline(self.pipeline(ctx, binding));
        pass.set_bind_group(0, bind_group, &[offset]);
        pass.draw(0..3, 0..1);
    }
}
