//! Temporal accumulation (`sao::temporal`), driving `temporal.wgsl`: a full-screen triangle
//! with two colour targets, the R8Unorm output and the rg32uint history of the next frame,
//! reading this frame's z and 8-bit visibility, the previous history and, optionally, the
//! caller's motion vectors (bind group 1; a 1×1 dummy that the shader never reads without).

use std::mem::size_of;
use std::sync::OnceLock;

use sao::temporal::TemporalUniforms;
use sao::SaoUniforms;

use super::blur::VISIBILITY_FORMAT;
use super::{
    bind_group, color_target, fullscreen_pipeline, fullscreen_shader, texture_entry, uniform_entry,
    uniform_slot, Ctx,
};

/// Format of the history textures: [`sao::HistoryTexel`] as (packed, z bits).
pub(crate) const HISTORY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rg32Uint;

/// Labels of the pipelines: the reprojecting one, then the still camera's (the `STILL`
/// override constant of `temporal.wgsl`).
const LABELS: [&str; 2] = ["sao.temporal.reproject", "sao.temporal.still"];

/// Layouts, pipelines (compiled on first use, i.e. only with temporal accumulation; one for a
/// still camera, one that reprojects) and the dummy motion binding of the temporal pass.
#[derive(Debug)]
pub(crate) struct TemporalPass {
    layout: wgpu::BindGroupLayout,
    motion_layout: wgpu::BindGroupLayout,
    /// By [`LABELS`]' order: reprojecting, still.
    pipelines: [OnceLock<wgpu::RenderPipeline>; 2],
    /// Bound as the motion vectors when the caller has none (the shader reads them only with
    /// `TEMPORAL_FLAG_MOTION`).
    no_motion: wgpu::BindGroup,
}

impl TemporalPass {
    pub(crate) fn new(device: &wgpu::Device) -> TemporalPass {
        let fragment = wgpu::ShaderStages::FRAGMENT;
        let unfilterable = wgpu::TextureSampleType::Float { filterable: false };
        let layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.temporal"),
            entries: &[
                uniform_entry(0, fragment, size_of::<SaoUniforms>() as u64, true),
                uniform_entry(1, fragment, size_of::<TemporalUniforms>() as u64, true),
                texture_entry(2, fragment, unfilterable),
                texture_entry(3, fragment, unfilterable),
                texture_entry(4, fragment, wgpu::TextureSampleType::Uint),
            ],
        });
        let motion_layout = device.create_bind_group_layout(&wgpu::BindGroupLayoutDescriptor {
            label: Some("sao.temporal.motion"),
            entries: &[texture_entry(0, fragment, unfilterable)],
        });
        let dummy = device.create_texture(&wgpu::TextureDescriptor {
            label: Some("sao.temporal.no_motion"),
            size: wgpu::Extent3d {
                width: 1,
                height: 1,
                depth_or_array_layers: 1,
            },
            mip_level_count: 1,
            sample_count: 1,
            dimension: wgpu::TextureDimension::D2,
            format: wgpu::TextureFormat::Rg32Float,
            usage: wgpu::TextureUsages::TEXTURE_BINDING,
            view_formats: &[],
        });
        let no_motion =
            TemporalPass::motion_group(&motion_layout, device, &dummy.create_view(&Default::default()));
        TemporalPass {
            layout,
            motion_layout,
            pipelines: Default::default(),
            no_motion,
        }
    }

    /// The pipeline for a still camera (`TEMPORAL_FLAG_STILL`) or the reprojecting one,
    /// compiled on first use.
    pub(crate) fn pipeline(&self, ctx: &Ctx, still: bool) -> &wgpu::RenderPipeline {
        let i = usize::from(still);
        self.pipelines[i].get_or_init(|| {
            let module = fullscreen_shader(&ctx.device, "sao.temporal", include_str!("temporal.wgsl"));
            fullscreen_pipeline(
                ctx,
                LABELS[i],
                &[&self.layout, &self.motion_layout],
                &module,
                "temporal",
                &[("STILL", f64::from(u8::from(still)))],
                &[
                    color_target(VISIBILITY_FORMAT, wgpu::ColorWrites::RED),
                    color_target(HISTORY_FORMAT, wgpu::ColorWrites::ALL),
                ],
            )
        })
    }

    /// Compiles both pipelines (a sequence may hold a still camera's frames and moving ones).
    pub(crate) fn prepare(&self, ctx: &Ctx) {
        for still in [false, true] {
            self.pipeline(ctx, still);
        }
    }

    /// Labels of the pipelines compiled so far.
    pub(crate) fn compiled(&self, out: &mut Vec<&'static str>) {
        for (slot, label) in self.pipelines.iter().zip(LABELS) {
            if slot.get().is_some() {
                out.push(label);
            }
        }
    }

    fn motion_group(
        layout: &wgpu::BindGroupLayout,
        device: &wgpu::Device,
        motion: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.temporal.motion",
            layout,
            [wgpu::BindingResource::TextureView(motion)],
        )
    }

    /// The group-1 bind group for the caller's motion vectors.
    pub(crate) fn motion_bind_group(
        &self,
        device: &wgpu::Device,
        motion: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        TemporalPass::motion_group(&self.motion_layout, device, motion)
    }

    /// The group-1 bind group for no motion vectors.
    pub(crate) fn no_motion(&self) -> &wgpu::BindGroup {
        &self.no_motion
    }

    /// The group-0 bind group that reads `history` (the views in `temporal.wgsl`'s order).
    pub(crate) fn bind_group(
        &self,
        device: &wgpu::Device,
        uniforms: &wgpu::Buffer,
        temporal: &wgpu::Buffer,
        full_z: &wgpu::TextureView,
        current: &wgpu::TextureView,
        history: &wgpu::TextureView,
    ) -> wgpu::BindGroup {
        bind_group(
            device,
            "sao.temporal",
            &self.layout,
            [
                uniform_slot(uniforms, size_of::<SaoUniforms>() as u64),
                uniform_slot(temporal, size_of::<TemporalUniforms>() as u64),
                wgpu::BindingResource::TextureView(full_z),
                wgpu::BindingResource::TextureView(current),
                wgpu::BindingResource::TextureView(history),
            ],
        )
    }

    /// Records the pass; `offsets` pick the view's full-size and temporal uniforms, `still`
    /// whether they have `TEMPORAL_FLAG_STILL`.
    pub(crate) fn record(
        &self,
        ctx: &Ctx,
        pass: &mut wgpu::RenderPass<'_>,
        (group, offsets): (&wgpu::BindGroup, [u32; 2]),
        motion: &wgpu::BindGroup,
        still: bool,
    ) {
        pass.set_pipeline(self.pipeline(ctx, still));
        pass.set_bind_group(0, group, &offsets);
        pass.set_bind_group(1, motion, &[]);
        pass.draw(0..3, 0..1);
    }
}
