//! Pass 3, raw obscurance (DESIGN.md §3.3), driving `obscurance.wgsl`: one invocation per
//! 2×2 quad. The falloff kernel is an override constant, so there is one pipeline per
//! kernel, all four built up front (the key of [`ObscurancePass::pipeline`]).

use std::mem::size_of;

use sao::constants::MAX_SAMPLES;
use sao::obscurance::SpiralTap;
use sao::{Falloff, SaoUniforms};

use super::{bind_group, compute_pipeline, groups, shader, storage_entry, texture_entry, uniform_entry};

/// Bytes of the spiral-tap uniform array (`array<SpiralTap, MAX_SAMPLES>`).
pub(crate) const TAPS_BYTES: u64 = (MAX_SAMPLES as usize * size_of::<SpiralTap>()) as u64;

/// Layout and per-kernel pipelines of the obscurance pass.
#[derive(Debug)]
pub(crate) struct ObscurancePass {
    layout: wgpu::BindGroupLayout,
    pipelines: [wgpu::ComputePipeline; 4],
}

impl ObscurancePass {
    pub(crate) fn new(device: &wgpu::Device) -> ObscurancePass {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.obscurance"),
            entries: &[
                uniform_entry(0, wgpu::ShaderStages::COMPUTE, size_of::<SaoUniforms>() as u64),
                uniform_entry(1, wgpu::ShaderStages::COMPUTE, TAPS_BYTES),
                texture_entry(
                    2,
                    wgpu::ShaderStages::COMPUTE,
                    wgpu::TextureSampleType::Float { filterable: false },
                ),
                storage_entry(3, wgpu::TextureFormat::Rgba8Unorm),
            ],
        });
        let module = shader(device, "sao.obscurance", include_str!("obscurance.wgsl"));
        let pipelines = Falloff::ALL.map(|falloff| {
            compute_pipeline(
                device,
                "sao.obscurance",
                &layout,
                &module,
                "obscurance",
                &[("FALLOFF", falloff.index() as f64)],
            )
        });
        ObscurancePass { layout, pipelines }
    }

    /// The pipeline for one falloff kernel.
    pub(crate) fn pipeline(&self, falloff: Falloff) -> &wgpu::ComputePipeline {
        &self.pipelines[falloff.index() as usize]
    }

    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        taps: &wgpu::Buffer,
        pyramid: &wgpu::TextureView,
        ao_key: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.obscurance",
            &self.layout,
            [
                uniforms.as_entire_binding(),
                taps.as_entire_binding(),
                wgpu::BindingResource::TextureView(pyramid),
                wgpu::BindingResource::TextureView(ao_key),
            ],
        )
    }

    /// Records the pass over a `size` image: one invocation per quad.
    pub(crate) fn record(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        falloff: Falloff,
        bind_group: &wgpu::BindGroup,
        size: (u32, u32),
    ) {
        pass.set_pipeline(self.pipeline(falloff));
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(groups(size.0.div_ceil(2)), groups(size.1.div_ceil(2)), 1);
    }
}
