//! The conditioning of quantised depth before pass 1 ([`sao::Settings::depth_step`], issue
//! 19), driving `condition.wgsl`: the treads turned into ramps (one compute pass, two
//! dispatches of one invocation per [`RAMP_SEGMENT`] pixels of a line: the columns'
//! estimates, then the rows', combined with them into the ramps' target), then two full-screen
//! triangles, the row fit into one R32Float target and the column fit (clamped to the
//! measurements) into another, which CSZ reads in place of the depth texture. The column
//! estimates live in that last target, free until the column fit renders it. Window depth is
//! never conditioned (as on the CPU), so the input is always an `R32Float` texture.

use std::mem::size_of;
use std::sync::OnceLock;

use sao::constants::{RAMP_SEGMENT, WORKGROUP_SIZE};
use sao::quantisation::ConditionUniforms;

use super::{
    bind_group, bind_group_at, color_target, compute_pipeline, fullscreen_pipeline, fullscreen_shader,
    storage_entry, texture_entry, uniform_entry, Ctx,
};
use crate::pass::Z_FORMAT;

/// The ramps' compute pass's label.
pub(crate) const RAMPS: &str = "sao.condition_ramps";
/// The column estimates' label (pipeline and bind group) and entry point.
pub(crate) const RAMP_COLUMNS: (&str, &str) = ("sao.condition_ramp_columns", "condition_ramp_columns");
/// The row estimates' (and the combination's) label and entry point.
pub(crate) const RAMP_ROWS: (&str, &str) = ("sao.condition_ramp_rows", "condition_ramp_rows");
/// The row fit's label (its pipeline's and its render pass's) and entry point.
pub(crate) const ROWS: (&str, &str) = ("sao.condition_rows", "condition_rows");
/// The column fit's label and entry point.
pub(crate) const COLUMNS: (&str, &str) = ("sao.condition_columns", "condition_columns");

/// Layouts and pipelines of the conditioning's passes (module and pipelines compiled on first
/// use).
#[derive(Debug)]
pub(crate) struct ConditionPass {
    ramp_columns_layout: wgpu::BindGroupLayout,
    ramp_rows_layout: wgpu::BindGroupLayout,
    rows_layout: wgpu::BindGroupLayout,
    columns_layout: wgpu::BindGroupLayout,
    module: OnceLock<wgpu::ShaderModule>,
    /// The ramps' pipelines in the order they run: the columns', then the rows'.
    ramp_pipelines: [OnceLock<wgpu::ComputePipeline>; 2],
    rows_pipeline: OnceLock<wgpu::RenderPipeline>,
    columns_pipeline: OnceLock<wgpu::RenderPipeline>,
}

/// The bind groups of one depth texture's conditioning, in the order the passes run.
#[derive(Debug)]
pub(crate) struct ConditionGroups {
    ramp_columns: wgpu::BindGroup,
    ramp_rows: wgpu::BindGroup,
    rows: wgpu::BindGroup,
    columns: wgpu::BindGroup,
}

/// The conditioning's images besides the depth: the ramps' result, the row fit's, and the
/// conditioned depth (which holds the column estimates before it).
#[derive(Debug, Clone, Copy)]
pub(crate) struct ConditionViews<'a> {
    pub(crate) ramped: &'a wgpu::TextureView,
    pub(crate) rows: &'a wgpu::TextureView,
    pub(crate) conditioned: &'a wgpu::TextureView,
}

impl ConditionPass {
    pub(crate) fn new(device: &wgpu::Device) -> ConditionPass {
        let float = wgpu::TextureSampleType::Float { filterable: false };
        let (fragment, compute) = (wgpu::ShaderStages::FRAGMENT, wgpu::ShaderStages::COMPUTE);
        let size = size_of::<ConditionUniforms>() as u64;
        let layout = |label, entries: &[wgpu::BindGroupLayoutEntry]| {
            device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
                label: Some(label),
                entries,
            })
        };
        ConditionPass {
            ramp_columns_layout: layout(
                RAMP_COLUMNS.0,
                &[
                    uniform_entry(0, compute, size, false),
                    texture_entry(1, compute, float),
                    storage_entry(3, Z_FORMAT),
                ],
            ),
            ramp_rows_layout: layout(
                RAMP_ROWS.0,
                &[
                    uniform_entry(0, compute, size, false),
                    texture_entry(1, compute, float),
                    texture_entry(4, compute, float),
                    storage_entry(5, Z_FORMAT),
                ],
            ),
            rows_layout: layout(
                ROWS.0,
                &[
                    uniform_entry(0, fragment, size, false),
                    texture_entry(1, fragment, float),
                ],
            ),
            columns_layout: layout(
                COLUMNS.0,
                &[
                    uniform_entry(0, fragment, size, false),
                    texture_entry(1, fragment, float),
                    texture_entry(2, fragment, float),
                ],
            ),
            module: OnceLock::new(),
            ramp_pipelines: Default::default(),
            rows_pipeline: OnceLock::new(),
            columns_pipeline: OnceLock::new(),
        }
    }

    fn module(&self, ctx: &Ctx) -> &wgpu::ShaderModule {
        self.module
            .get_or_init(|| fullscreen_shader(&ctx.device, "sao.condition", include_str!("condition.wgsl")))
    }

    /// The ramps' dispatches in order: (label and entry point, layout).
    fn ramps(&self) -> [((&'static str, &'static str), &wgpu::BindGroupLayout); 2] {
        [
            (RAMP_COLUMNS, &self.ramp_columns_layout),
            (RAMP_ROWS, &self.ramp_rows_layout),
        ]
    }

    fn ramp_pipeline<'a>(&'a self, ctx: &Ctx, i: usize) -> &'a wgpu::ComputePipeline {
        let ((label, entry_point), layout) = self.ramps()[i];
        self.ramp_pipelines[i]
            .get_or_init(|| compute_pipeline(ctx, label, layout, self.module(ctx), entry_point, &[]))
    }

    fn fit_pipeline<'a>(&'a self, ctx: &Ctx, columns: bool) -> &'a wgpu::RenderPipeline {
        let (slot, (label, entry_point), layout) = if columns {
            (&self.columns_pipeline, COLUMNS, &self.columns_layout)
        } else {
            (&self.rows_pipeline, ROWS, &self.rows_layout)
        };
        slot.get_or_init(|| {
            fullscreen_pipeline(
                ctx,
                label,
                &[layout],
                self.module(ctx),
                entry_point,
                &[],
                &[color_target(Z_FORMAT, wgpu::ColorWrites::RED)],
            )
        })
    }

    /// Compiles every pipeline.
    pub(crate) fn prepare(&self, ctx: &Ctx) {
        for i in 0..2 {
            self.ramp_pipeline(ctx, i);
        }
        self.fit_pipeline(ctx, false);
        self.fit_pipeline(ctx, true);
    }

    /// Labels of the pipelines compiled so far.
    pub(crate) fn compiled(&self, out: &mut Vec<&'static str>) {
        let ramps = self.ramps().map(|r| r.0 .0);
        let ramps = self.ramp_pipelines.iter().map(|p| p.get().is_some()).zip(ramps);
        let fits = [
            (self.rows_pipeline.get().is_some(), ROWS.0),
            (self.columns_pipeline.get().is_some(), COLUMNS.0),
        ];
        out.extend(ramps.into_iter().chain(fits).filter(|p| p.0).map(|p| p.1));
    }

    /// The bind groups of the conditioning of `depth` (the depth as given) into `views`.
    pub(crate) fn bind_groups(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        depth: &wgpu::TextureView,
        views: ConditionViews<'_>,
    ) -> ConditionGroups {
        use wgpu::BindingResource::TextureView as View;
        let u = || uniforms.as_entire_binding();
        ConditionGroups {
            ramp_columns: bind_group_at(
                device,
                RAMP_COLUMNS.0,
                &self.ramp_columns_layout,
                [(0, u()), (1, View(depth)), (3, View(views.conditioned))],
            ),
            ramp_rows: bind_group_at(
                device,
                RAMP_ROWS.0,
                &self.ramp_rows_layout,
                [
                    (0, u()),
                    (1, View(depth)),
                    (4, View(views.conditioned)),
                    (5, View(views.ramped)),
                ],
            ),
            rows: bind_group(device, ROWS.0, &self.rows_layout, [u(), View(views.ramped)]),
            columns: bind_group(
                device,
                COLUMNS.0,
                &self.columns_layout,
                [u(), View(views.rows), View(depth)],
            ),
        }
    }

    /// Records the ramps' two dispatches, for a `width × height` depth: an invocation per
    /// segment of each line, the lines along a workgroup.
    pub(crate) fn record_ramps(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::ComputePass<'_>,
        groups: &ConditionGroups,
        (width, height): (u32, u32),
    ) {
        let lanes = WORKGROUP_SIZE * WORKGROUP_SIZE;
        let dispatches = [
            (&groups.ramp_columns, width, height),
            (&groups.ramp_rows, height, width),
        ];
        for (i, (group, lines, n)) in dispatches.into_iter().enumerate() {
            pass.set_pipeline(self.ramp_pipeline(ctx, i));
            pass.set_bind_group(0, group, &[]);
            pass.dispatch_workgroups(lines.div_ceil(lanes), n.div_ceil(RAMP_SEGMENT), 1);
        }
    }

    /// Records the row fit (into a render pass whose target is the row fit's result) or the
    /// column fit (whose target is the conditioned depth).
    pub(crate) fn record_fit(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        columns: bool,
        groups: &ConditionGroups,
    ) {
        pass.set_pipeline(self.fit_pipeline(ctx, columns));
        let group = if columns { &groups.columns } else { &groups.rows };
        pass.set_bind_group(0, group, &[]);
        pass.draw(0..3, 0..1);
    }
}
