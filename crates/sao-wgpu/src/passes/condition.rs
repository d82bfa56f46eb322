//! The conditioning of quantised depth before pass 1 ([`sao::Settings::depth_step`], issue
//! 19), driving `condition.wgsl`: two full-screen triangles, the row fit into one R32Float
//! target, then the column fit (clamped to the measurements) into another, which CSZ reads
//! in place of the depth texture. Window depth is never conditioned (as on the CPU), so the
//! input is always an `R32Float` texture.

use std::mem::size_of;
use std::sync::OnceLock;

use sao::quantisation::ConditionUniforms;

use super::{
    bind_group, color_target, fullscreen_pipeline, fullscreen_shader, texture_entry, uniform_entry, Ctx,
};
use crate::pass::Z_FORMAT;

/// The row pass's label (its pipeline's and its render pass's) and entry point.
pub(crate) const ROWS: (&str, &str) = ("sao.condition_rows", "condition_rows");
/// The column pass's label and entry point.
pub(crate) const COLUMNS: (&str, &str) = ("sao.condition_columns", "condition_columns");

/// Layouts and pipelines of the two conditioning passes (module and pipelines compiled on
/// first use).
#[derive(Debug)]
pub(crate) struct ConditionPass {
    rows_layout: wgpu::BindGroupLayout,
    columns_layout: wgpu::BindGroupLayout,
    module: OnceLock<wgpu::ShaderModule>,
    rows_pipeline: OnceLock<wgpu::RenderPipeline>,
    columns_pipeline: OnceLock<wgpu::RenderPipeline>,
}

impl ConditionPass {
    pub(crate) fn new(device: &wgpu::Device) -> ConditionPass {
        let float = wgpu::TextureSampleType::Float { filterable: false };
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let uniforms = uniform_entry(0, fragment, size_of::<ConditionUniforms>() as u64, false);
        let rows_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(ROWS.0),
            entries: &[uniforms, texture_entry(1, fragment, float)],
        });
        let columns_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some(COLUMNS.0),
            entries: &[
                uniforms,
                texture_entry(1, fragment, float),
                texture_entry(2, fragment, float),
            ],
        });
        ConditionPass {
            rows_layout,
            columns_layout,
            module: OnceLock::new(),
            rows_pipeline: OnceLock::new(),
            columns_pipeline: OnceLock::new(),
        }
    }

    fn pipeline<'a>(&'a self, ctx: &Ctx, columns: bool) -> &'a wgpu::RenderPipeline {
        let (slot, (label, entry_point), layout) = if columns {
            (&self.columns_pipeline, COLUMNS, &self.columns_layout)
        } else {
            (&self.rows_pipeline, ROWS, &self.rows_layout)
        };
        slot.get_or_init(|| {
            let module = self.module.get_or_init(|| {
                fullscreen_shader(&ctx.device, "sao.condition", include_str!("condition.wgsl"))
            });
            fullscreen_pipeline(
                ctx,
                label,
                &[layout],
                module,
                entry_point,
                &[],
                &[color_target(Z_FORMAT, wgpu::ColorWrites::RED)],
            )
        })
    }

    /// Compiles both pipelines.
    pub(crate) fn prepare(&self, ctx: &Ctx) {
        self.pipeline(ctx, false);
        self.pipeline(ctx, true);
    }

    /// Labels of the pipelines compiled so far.
    pub(crate) fn compiled(&self, out: &mut Vec<&'static str>) {
        for (pipeline, (label, _)) in [(&self.rows_pipeline, ROWS), (&self.columns_pipeline, COLUMNS)] {
            if pipeline.get().is_some() {
                out.push(label);
            }
        }
    }

    /// The row pass's bind group: the step and the depth as given.
    pub(crate) fn rows_bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        depth: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            ROWS.0,
            &self.rows_layout,
            [
                uniforms.as_entire_binding(),
                wgpu::BindingResource::TextureView(depth),
            ],
        )
    }

    /// The column pass's bind group: the step, the row pass's result and the depth as given.
    pub(crate) fn columns_bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        rows: &wgpu::TextureView,
        depth: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            COLUMNS.0,
            &self.columns_layout,
            [
                uniforms.as_entire_binding(),
                wgpu::BindingResource::TextureView(rows),
                wgpu::BindingResource::TextureView(depth),
            ],
        )
    }

    /// Records the row pass (into a render pass whose target is the row result) or the
    /// column pass (whose target is the conditioned depth).
    pub(crate) fn record(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        columns: bool,
        bind_group: &wgpu::BindGroup,
    ) {
        pass.set_pipeline(self.pipeline(ctx, columns));
        pass.set_bind_group(0, bind_group, &[]);
        pass.draw(0..3, 0..1);
    }
}
