//! Pass 2, the z pyramid (DESIGN.md §3.2), driving `minify.wgsl`: one dispatch per level
//! 1..=5, each reading the level below through a single-mip view. With half resolution, the
//! same layout's `half_depth` pipeline first writes the half-size level 0 from the full-size z
//! (`sao::upsample::half_depth`).

use std::sync::OnceLock;

use super::{bind_group, compute_pipeline, groups, shader, storage_entry, texture_entry, Ctx};

/// Layout and pipelines of the minify pass (and of half resolution's half depth); the module
/// and pipelines are compiled on first use.
#[derive(Debug)]
pub(crate) struct MinifyPass {
    layout: wgpu::BindGroupLayout,
    module: OnceLock<wgpu::ShaderModule>,
    pipeline: OnceLock<wgpu::ComputePipeline>,
    half_depth: OnceLock<wgpu::ComputePipeline>,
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
        MinifyPass {
            layout,
            module: OnceLock::new(),
            pipeline: OnceLock::new(),
            half_depth: OnceLock::new(),
        }
    }

    fn module(&self, ctx: &Ctx) -> &wgpu::ShaderModule {
        self.module
            .get_or_init(|| shader(&ctx.device, "sao.minify", include_str!("minify.wgsl")))
    }

    fn pipeline(&self, ctx: &Ctx) -> &wgpu::ComputePipeline {
        self.pipeline.get_or_init(|| {
            compute_pipeline(ctx, "sao.minify", &self.layout, self.module(ctx), "minify", &[])
        })
    }

    fn half_depth_pipeline(&self, ctx: &Ctx) -> &wgpu::ComputePipeline {
        self.half_depth.get_or_init(|| {
            compute_pipeline(
                ctx,
                "sao.half_depth",
                &self.layout,
                self.module(ctx),
                "half_depth",
                &[],
            )
        })
    }

    /// Compiles the pyramid's pipeline, and half resolution's half depth if `half`.
    pub(crate) fn prepare(&self, ctx: &Ctx, half: bool) {
        self.pipeline(ctx);
        if half {
            self.half_depth_pipeline(ctx);
        }
    }

    /// Labels of the pipelines compiled so far.
    pub(crate) fn compiled(&self, out: &mut Vec<&'static str>) {
        if self.pipeline.get().is_some() {
            out.push("sao.minify");
        }
        if self.half_depth.get().is_some() {
            out.push("sao.half_depth");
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
        ctx: &Ctx,
        pass: &mut wgpu::ComputePass<'_>,
        bind_group: &wgpu::BindGroup,
        dst_size: (u32, u32),
    ) {
        pass.set_pipeline(self.pipeline(ctx));
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(groups(dst_size.0), groups(dst_size.1), 1);
    }

    /// Records half resolution's level 0; `dst_size` is the half size.
    pub(crate) fn record_half_depth(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::ComputePass<'_>,
        bind_group: &wgpu::BindGroup,
        dst_size: (u32, u32),
    ) {
        pass.set_pipeline(self.half_depth_pipeline(ctx));
        pass.set_bind_group(0, bind_group, &[]);
        pass.dispatch_workgroups(groups(dst_size.0), groups(dst_size.1), 1);
    }
}
