//! Pass 2, the z pyramid (DESIGN.md §3.2), driving `minify.wgsl`: one dispatch per level
//! 1..=5, each reading the level below through a single-mip view. With half resolution, the
//! same layout's `half_depth` pipeline first writes the half-size level 0 from the full-size z
//! (`sao::upsample::half_depth`).

use super::{bind_group, compute_pipeline, groups, shader, storage_entry, texture_entry};

/// Layout and pipelines of the minify pass (and of half resolution's half depth).
#[derive(Debug)]
pub(crate) struct MinifyPass {
    layout: wgpu::BindGroupLayout,
    pipeline: wgpu::ComputePipeline,
    half_depth: wgpu::ComputePipeline,
}

impl MinifyPass {
    pub(crate) fn new(device: &wgpu::Device) -> MinifyPass {
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.minify"),
            entries: &[
                texture_entry(
                    0,
                    wgpu::ShaderStages::COMPUTE,
                    wgpu::TextureSampleType::Float { filterable: false },
                ),
                storage_entry(1, wgpu::TextureFormat::R32Float),
            ],
        });
        let module = shader(device, "sao.minify", include_str!("minify.wgsl"));
        let pipeline = compute_pipeline(device, "sao.minify", &layout, &module, "minify", &[]);
        let half_depth = compute_pipeline(device, "sao.half_depth", &layout, &module, "half_depth", &[]);
        MinifyPass {
            layout,
            pipeline,
            half_depth,
        }
    }

    /// The bind group that builds level `i + 1` from level `i` (or, for [`MinifyPass::record_half_depth`],
    /// the half-size level 0 from the full-size z).
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        src: &wgpu::TextureView,
        dst: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.minify",
            &self.layout,
            [
                wgpu::BindingResource::TextureView(src),
                wgpu::BindingResource::TextureView(dst),
            ],
        )
    }

    /// Records one level; `dst_size` is that level's size.
    pub(crate) fn record(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        bind_group: &wgpu::BindGroup,
        dst_size: (u32, u32),
    ) {
        pass.set_pipeline(&self.pipeline);
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(groups(dst_size.0), groups(dst_size.1), 1);
    }

    /// Records half resolution's level 0; `dst_size` is the half size.
    pub(crate) fn record_half_depth(
        &self,
        pass: &mut wgpu::ComputePass<'_>,
        bind_group: &wgpu::BindGroup,
        dst_size: (u32, u32),
    ) {
        pass.set_pipeline(&self.half_depth);
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(groups(dst_size.0), groups(dst_size.1), 1);
    }
}
