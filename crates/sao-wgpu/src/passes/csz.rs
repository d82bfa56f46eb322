//! Pass 1, camera-space z (DESIGN.md §3.1), driving `csz.wgsl`: depth texture in, level 0 of
//! the z pyramid out. Two pipelines, for `Depth32Float` (bound as `texture_depth_2d`) and
//! `R32Float` (bound as `texture_2d<f32>`) inputs; which depth *meaning* (window, linear,
//! distance) the values have is a uniform.

use std::mem::size_of;

use sao::SaoUniforms;

use super::{bind_group, compute_pipeline, groups, shader, storage_entry, texture_entry, uniform_entry};

/// How the depth texture is bound.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub(crate) enum DepthBinding {
    /// `Depth32Float`: `texture_depth_2d`.
    Depth,
    /// `R32Float`: `texture_2d<f32>`, unfilterable.
    Float,
}

const DEPTH_DECL: &str = "
@group(0) @binding(2) var depth_in: texture_depth_2d;
fn load_depth(p: vec2<i32>) -> f32 { return textureLoad(depth_in, p, 0); }
";
const FLOAT_DECL: &str = "
@group(0) @binding(2) var depth_in: texture_2d<f32>;
fn load_depth(p: vec2<i32>) -> f32 { return textureLoad(depth_in, p, 0).x; }
";

#[derive(Debug)]
struct Variant {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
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
            let (decl, sample_type, label) = match binding {
                DepthBinding::Depth => (DEPTH_DECL, wgpu::TextureSampleType::Depth, "sao.csz.depth32float"),
                DepthBinding::Float => (
                    FLOAT_DECL,
                    wgpu::TextureSampleType::Float { filterable: false },
                    "sao.csz.r32float",
                ),
            };
            let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries: &[
                    uniform_entry(0, wgpu::ShaderStages::COMPUTE, size_of::<SaoUniforms>() as u64),
                    storage_entry(1, wgpu::TextureFormat::R32Float),
                    texture_entry(2, wgpu::ShaderStages::COMPUTE, sample_type),
                ],
            });
            let source = format!("{}{decl}", include_str!("csz.wgsl"));
            let module = shader(device, label, &source);
            let pipeline = compute_pipeline(device, label, &layout, &module, "csz", &[]);
            Variant { layout, pipeline }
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

    /// The bind group for one depth view.
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        binding: DepthBinding,
        uniforms: &wgpu::Buffer,
        level0: &wgpu::TextureView,
        depth: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.csz",
            &self.variant(binding).layout,
            [
                uniforms.as_entire_binding(),
                wgpu::BindingResource::TextureView(level0),
                wgpu::BindingResource::TextureView(depth),
            ],
        )
    }

    pub(crate) fn record(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        binding: DepthBinding,
        bind_group: &wgpu::BindGroup,
        size: (u32, u32),
    ) {
        pass.set_pipeline(&self.variant(binding).pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(groups(size.0), groups(size.1), 1);
    }
}
