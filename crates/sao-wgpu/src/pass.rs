//! [`SaoPass`], the pass an engine on wgpu drops into its frame; [`SaoPipelines`], what lives
//! as long as the device; [`SaoTargets`], what depends on the frame size.

use std::mem::size_of;
use std::sync::Arc;

use glam::{DMat4, Mat4};
use sao::constants::{MAX_MIP_LEVEL, WORKGROUP_SIZE};
use sao::obscurance::{spiral_taps, SpiralTap};
use sao::quantisation::{ConditionUniforms, DepthStep};
use sao::temporal::{frame_view, TemporalUniforms, TEMPORAL_FLAG_STILL};
use sao::upsample::{half_size, half_uniforms};
use sao::{DepthFormat, Projection, SaoUniforms, Settings};

use crate::error::{Error, Result};
use crate::passes::blur::{BlurPass, VISIBILITY_FORMAT};
use crate::passes::condition::{self, ConditionGroups, ConditionPass, ConditionViews};
use crate::passes::csz::{CszPass, DepthBinding};
use crate::passes::minify::MinifyPass;
use crate::passes::obscurance::{ObscurancePass, TAPS_BYTES};
use crate::passes::temporal::{TemporalPass, HISTORY_FORMAT};
use crate::passes::upsample::UpsamplePass;
use crate::passes::{attachment, Ctx};
use crate::timestamps::{TimedPass, Timestamps};

/// Format of the AO + key intermediates: R = visibility, G/B = key hi/lo bytes, A = 1.
pub const AO_KEY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Format of the z pyramid (camera-space z in metres, levels as mips).
pub const Z_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// Format of the visibility [`SaoPass::encode`] returns (1 = unoccluded), and of the 8-bit
/// intermediates of half resolution and temporal accumulation.
pub const OUTPUT_FORMAT: wgpu::TextureFormat = VISIBILITY_FORMAT;
/// Format of temporal accumulation's history: one [`sao::HistoryTexel`] per texel.
pub const HISTORY_TEXEL_FORMAT: wgpu::TextureFormat = HISTORY_FORMAT;

/// Checks that `device` has what SAO needs for a `width`×`height` frame; the error names the
/// first limit that falls short.
pub fn check_device(device: &wgpu::Device, width: u32, height: u32) -> Result<()> {
    let limits = device.limits();
    let need = |limit: &'static str, available: u32, required: u32| {
        if available < required {
            Err(Error::Unsupported {
                limit,
                required: format!(">= {required}"),
                available: available.to_string(),
            })
        } else {
            Ok(())
        }
    };
    need(
        "max_texture_dimension_2d",
        limits.max_texture_dimension_2d,
        width.max(height),
    )?;
    need(
        "max_compute_workgroup_size_x",
        limits.max_compute_workgroup_size_x,
        WORKGROUP_SIZE,
    )?;
    need(
        "max_compute_workgroup_size_y",
        limits.max_compute_workgroup_size_y,
        WORKGROUP_SIZE,
    )?;
    need(
        "max_compute_invocations_per_workgroup",
        limits.max_compute_invocations_per_workgroup,
        WORKGROUP_SIZE * WORKGROUP_SIZE,
    )?;
    need(
        "max_storage_textures_per_shader_stage",
        limits.max_storage_textures_per_shader_stage,
        1,
    )?;
    need(
        "max_sampled_textures_per_shader_stage",
        limits.max_sampled_textures_per_shader_stage,
        1,
    )?;
    need(
        "max_uniform_buffers_per_shader_stage",
        limits.max_uniform_buffers_per_shader_stage,
        2,
    )?;
    // Each view's uniforms are a dynamic offset; the temporal pass binds two.
    need(
        "max_dynamic_uniform_buffers_per_pipeline_layout",
        limits.max_dynamic_uniform_buffers_per_pipeline_layout,
        2,
    )?;
    // Temporal accumulation: bind group 1 holds the motion vectors, and the pass writes the
    // R8Unorm output and the rg32uint history at once.
    need("max_bind_groups", limits.max_bind_groups, 2)?;
    need("max_color_attachments", limits.max_color_attachments, 2)?;
    need(
        "max_color_attachment_bytes_per_sample",
        limits.max_color_attachment_bytes_per_sample,
        9,
    )?;
    need(
        "max_uniform_buffer_binding_size",
        limits
            .max_uniform_buffer_binding_size
            .try_into()
            .unwrap_or(u32::MAX),
        TAPS_BYTES as u32,
    )?;
    Ok(())
}

/// Everything SAO needs that lives as long as the device: bind-group layouts (made in
/// [`SaoPipelines::new`]) and the shader modules and pipelines of all the passes (two CSZ
/// variants, one obscurance pipeline per falloff kernel, half resolution's half depth and
/// upsample, temporal accumulation), each compiled the first time a setting needs it (or by
/// [`SaoPipelines::prepare`], to move that cost to a loading screen). Shared by every
/// [`SaoPass`] on the device through an `Arc`.
///
/// Nothing here waits on the device: a pipeline is compiled inside the `encode` that first
/// needs it, and a compile error (which would be a bug in this crate's WGSL) reaches the
/// device's error scopes or uncaptured-error handler, as any wgpu call would.
#[derive(Debug)]
pub struct SaoPipelines {
    pub(crate) ctx: Ctx,
    pub(crate) condition: ConditionPass,
    pub(crate) csz: CszPass,
    pub(crate) minify: MinifyPass,
    pub(crate) obscurance: ObscurancePass,
    pub(crate) blur: BlurPass,
    pub(crate) upsample: UpsamplePass,
    pub(crate) temporal: TemporalPass,
}

impl SaoPipelines {
    /// Makes the bind-group layouts; pipelines come on first use. Checks the device's limits
    /// first ([`check_device`] for a 1×1 frame); never waits on the device.
    pub fn new(device: &wgpu::Device) -> Result<Arc<SaoPipelines>> {
        SaoPipelines::with_cache(device, None)
    }

    /// [`SaoPipelines::new`] with a `wgpu::PipelineCache` that every pipeline is compiled
    /// through (`Features::PIPELINE_CACHE`; the caller loads and saves its data).
    pub fn with_cache(
        device: &wgpu::Device,
        cache: Option<wgpu::PipelineCache>,
    ) -> Result<Arc<SaoPipelines>> {
        check_device(device, 1, 1)?;
        Ok(Arc::new(SaoPipelines {
            ctx: Ctx {
                device: device.clone(),
                cache,
            },
            condition: ConditionPass::new(device),
            csz: CszPass::new(device),
            minify: MinifyPass::new(device),
            obscurance: ObscurancePass::new(device),
            blur: BlurPass::new(device),
            upsample: UpsamplePass::new(device),
            temporal: TemporalPass::new(device),
        }))
    }

    /// The pipeline cache the pipelines are compiled through, if any.
    pub fn cache(&self) -> Option<&wgpu::PipelineCache> {
        self.ctx.cache.as_ref()
    }

    /// Compiles now the pipelines that `settings` with a depth texture of `depth_format`
    /// need (those already compiled are kept), so that the first `encode` does not. An
    /// unreadable `depth_format` is [`Error::DepthTexture`].
    pub fn prepare(&self, settings: &Settings, depth_format: wgpu::TextureFormat) -> Result<()> {
        let binding = depth_binding_for(depth_format).ok_or_else(|| unreadable_format(depth_format))?;
        let ctx = &self.ctx;
        if settings.depth_step != DepthStep::None && binding == DepthBinding::Float {
            // Window depth (every depth format) is never conditioned.
            self.condition.prepare(ctx);
        }
        self.csz.pipeline(ctx, binding);
        self.minify.prepare(ctx, settings.half_resolution);
        self.obscurance
            .pipeline(ctx, settings.estimator, settings.falloff);
        self.blur.prepare(ctx, settings.blur_radius);
        if settings.half_resolution {
            self.upsample.prepare(ctx);
        }
        if settings.temporal {
            self.temporal.prepare(ctx);
        }
        Ok(())
    }

    /// Labels (`sao.<pass>[.<variant>]`) of the pipelines compiled so far, in pass order.
    pub fn compiled(&self) -> Vec<&'static str> {
        let mut out = Vec::new();
        self.condition.compiled(&mut out);
        self.csz.compiled(&mut out);
        self.minify.compiled(&mut out);
        self.obscurance.compiled(&mut out);
        self.blur.compiled(&mut out);
        self.upsample.compiled(&mut out);
        self.temporal.compiled(&mut out);
        out
    }
}

/// How a depth texture of `format` is bound, or `None` when SAO cannot read it: every depth
/// format's depth aspect loads as `texture_depth_2d`, and `R32Float` as `texture_2d<f32>`.
pub(crate) fn depth_binding_for(format: wgpu::TextureFormat) -> Option<DepthBinding> {
    use wgpu::TextureFormat as F;
    match format {
        F::Depth32Float
        | F::Depth24Plus
        | F::Depth24PlusStencil8
        | F::Depth32FloatStencil8
        | F::Depth16Unorm => Some(DepthBinding::Depth),
        F::R32Float => Some(DepthBinding::Float),
        _ => None,
    }
}

fn unreadable_format(format: wgpu::TextureFormat) -> Error {
    Error::DepthTexture(format!(
        "format {format:?} is not supported (use Depth32Float, Depth24Plus, Depth24PlusStencil8, \
         Depth32FloatStencil8, Depth16Unorm or R32Float)"
    ))
}

/// A texture and its default view.
#[derive(Debug)]
struct Image {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

/// The uniform buffers of a [`SaoPass`], which every [`SaoTargets`] it builds binds. The
/// per-encode uniforms hold one slot per view, `*_stride` bytes apart (the device's
/// `min_uniform_buffer_offset_alignment`), bound with dynamic offsets.
#[derive(Debug)]
struct Buffers {
    /// The full-size [`SaoUniforms`], one slot per view.
    uniforms: wgpu::Buffer,
    /// Half resolution's [`half_uniforms`] (written only with half resolution).
    half_uniforms: wgpu::Buffer,
    taps: wgpu::Buffer,
    /// Temporal accumulation's [`TemporalUniforms`] (written only with it).
    temporal: wgpu::Buffer,
    /// The depth step's [`ConditionUniforms`] (written only with one).
    condition: wgpu::Buffer,
    uniform_stride: u64,
    temporal_stride: u64,
}

/// `size` rounded up to a multiple of `align`.
fn aligned(size: u64, align: u64) -> u64 {
    size.div_ceil(align) * align
}

impl Buffers {
    /// Slot strides and buffer sizes for `views` views: (uniform stride, temporal stride,
    /// uniform bytes, temporal bytes).
    fn sizes(device: &wgpu::Device, views: u32) -> (u64, u64, u64, u64) {
        let align = device.limits().min_uniform_buffer_offset_alignment.max(1) as u64;
        let uniform_stride = aligned(size_of::<SaoUniforms>() as u64, align);
        let temporal_stride = aligned(size_of::<TemporalUniforms>() as u64, align);
        let views = views as u64;
        (
            uniform_stride,
            temporal_stride,
            uniform_stride * views,
            temporal_stride * views,
        )
    }

    fn new(device: &wgpu::Device, views: u32) -> Buffers {
        let buffer = |label, size| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let (uniform_stride, temporal_stride, uniforms, temporal) = Buffers::sizes(device, views);
        Buffers {
            uniforms: buffer("sao.uniforms", uniforms),
            half_uniforms: buffer("sao.uniforms.half", uniforms),
            taps: buffer("sao.spiral_taps", TAPS_BYTES),
            temporal: buffer("sao.uniforms.temporal", temporal),
            condition: buffer("sao.uniforms.condition", size_of::<ConditionUniforms>() as u64),
            uniform_stride,
            temporal_stride,
        }
    }

    /// Dynamic offsets of `view`'s slots: (uniforms, temporal).
    fn offsets(&self, view: u32) -> (u32, u32) {
        let view = view as u64;
        (
            (view * self.uniform_stride) as u32,
            (view * self.temporal_stride) as u32,
        )
    }
}

/// What the targets are laid out for: the frame size and the two options that add passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    size: (u32, u32),
    half_resolution: bool,
    temporal: bool,
    /// A depth step is set: the conditioning's two targets exist.
    condition: bool,
}

impl Layout {
    fn new(size: (u32, u32), settings: &Settings) -> Layout {
        Layout {
            size,
            half_resolution: settings.half_resolution,
            temporal: settings.temporal,
            condition: settings.depth_step != DepthStep::None,
        }
    }

    /// The size the pyramid, obscurance and blurs run at.
    fn working_size(&self) -> (u32, u32) {
        if self.half_resolution {
            let (w, h) = half_size(self.size.0 as usize, self.size.1 as usize);
            (w as u32, h as u32)
        } else {
            self.size
        }
    }
}

/// What [`SaoTargets`] holds for each view of a pass: the R8Unorm output and, with temporal
/// accumulation, the view's two history textures and the bind groups that read them.
#[derive(Debug)]
struct ViewTargets {
    visibility: Image,
    history: Option<[Image; 2]>,
    /// Group i reads history i (and the pass writes history 1 − i).
    temporal_groups: Option<[wgpu::BindGroup; 2]>,
}

/// The size-dependent resources of a [`SaoPass`]: the z pyramid (one R32Float texture, the
/// levels as mips), the two RGBA8 AO + key intermediates, per view the R8Unorm visibility,
/// and the bind groups that tie them together; with half resolution also the full-size z and
/// the half-size blurred visibility (the pyramid and the AO + key intermediates are then half
/// size), and with temporal accumulation the frame's R8Unorm visibility and per view the two
/// rg32uint history textures that alternate as read and written. The intermediates are shared
/// by the views: the encodes of one submit run in order, each reading what it wrote. With a
/// depth step ([`Settings::depth_step`]) also the conditioning's two full-size R32Float
/// targets, which CSZ then reads in place of a non-window depth texture. Rebuilt only when
/// the size changes, or when new settings switch the depth step, half resolution or
/// temporal accumulation.
#[derive(Debug)]
pub struct SaoTargets {
    layout: Layout,
    working_size: (u32, u32),
    pyramid: wgpu::Texture,
    pyramid_view: wgpu::TextureView,
    level_views: Vec<wgpu::TextureView>,
    raw: wgpu::Texture,
    raw_view: wgpu::TextureView,
    blurred: wgpu::Texture,
    blurred_view: wgpu::TextureView,
    full_z: Option<Image>,
    half_visibility: Option<Image>,
    frame_visibility: Option<Image>,
    views: Vec<ViewTargets>,
    minify_groups: Vec<wgpu::BindGroup>,
    obscurance_group: wgpu::BindGroup,
    blur_h_group: wgpu::BindGroup,
    blur_v_group: wgpu::BindGroup,
    half_depth_group: Option<wgpu::BindGroup>,
    upsample_group: Option<wgpu::BindGroup>,
    condition: Option<ConditionTargets>,
}

/// The conditioning's targets (with a depth step): the ramps' result, the row fit's and the
/// conditioned depth (the column estimates before it), full size, R32Float, and the CSZ bind
/// group that reads the last.
#[derive(Debug)]
struct ConditionTargets {
    ramped: Image,
    rows: Image,
    conditioned: Image,
    csz_group: wgpu::BindGroup,
}

/// Mip levels of the pyramid texture: all of 0..=MAX_MIP_LEVEL that the size allows. A
/// smaller image's last mip is 1×1, which every higher level of the pyramid would equal.
fn pyramid_mips(width: u32, height: u32) -> u32 {
    let max_mips = 32 - width.max(height).leading_zeros();
    max_mips.min(MAX_MIP_LEVEL + 1)
}

impl SaoTargets {
    fn new(
        device: &wgpu::Device,
        pipelines: &SaoPipelines,
        buffers: &Buffers,
        layout: Layout,
        views: u32,
    ) -> SaoTargets {
        let texture = |label, (width, height): (u32, u32), format, mips, usage| {
            device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width,
                    height,
                    depth_or_array_layers: 1,
                },
                mip_level_count: mips,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage,
                view_formats: &[],
            })
        };
        let image = |label, size, format, usage| {
            let texture = texture(label, size, format, 1, usage);
            let view = texture.create_view(&Default::default());
            Image { texture, view }
        };
        use wgpu::TextureUsages as U;
        let intermediate = U::STORAGE_BINDING | U::TEXTURE_BINDING | U::COPY_SRC;
        // CSZ renders level 0 of the pyramid (or the full-size z); minify stores the levels.
        let z_usage = intermediate | U::RENDER_ATTACHMENT;
        let rendered = U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC;
        let size = layout.size;
        let working = layout.working_size();
        let mips = pyramid_mips(working.0, working.1);
        let pyramid = texture("sao.z_pyramid", working, Z_FORMAT, mips, z_usage);
        // The obscurance pass and blur H render the AO + key intermediates.
        let raw = texture("sao.ao_key.raw", working, AO_KEY_FORMAT, 1, rendered);
        let blurred = texture("sao.ao_key.blurred_h", working, AO_KEY_FORMAT, 1, rendered);
        let half = layout.half_resolution;
        let full_z = half.then(|| image("sao.z_full", size, Z_FORMAT, z_usage));
        let half_visibility =
            half.then(|| image("sao.visibility.half", working, VISIBILITY_FORMAT, rendered));
        let frame_visibility = layout
            .temporal
            .then(|| image("sao.visibility.frame", size, VISIBILITY_FORMAT, rendered));
        let pyramid_view = pyramid.create_view(&Default::default());
        let level_views: Vec<_> = (0..mips)
            .map(|level| {
                pyramid.create_view(&wgpu::TextureViewDescriptor {
                    label: Some("sao.z_pyramid.level"),
                    base_mip_level: level,
                    mip_level_count: Some(1),
                    ..Default::default()
                })
            })
            .collect();
        let raw_view = raw.create_view(&Default::default());
        let blurred_view = blurred.create_view(&Default::default());
        // The passes at the working size read its uniforms.
        let working_uniforms = if half {
            &buffers.half_uniforms
        } else {
            &buffers.uniforms
        };
        let minify_groups = level_views
            .windows(2)
            .map(|pair| pipelines.minify.bind_group(device, &pair[0], &pair[1]))
            .collect();
        let obscurance_group =
            pipelines
                .obscurance
                .bind_group(device, working_uniforms, &buffers.taps, &pyramid_view);
        let blur_h_group = pipelines.blur.h_bind_group(device, working_uniforms, &raw_view);
        let blur_v_group = pipelines
            .blur
            .v_bind_group(device, working_uniforms, &blurred_view);
        let half_depth_group = full_z
            .as_ref()
            .map(|z| pipelines.minify.bind_group(device, &z.view, &level_views[0]));
        let upsample_group = match (&half_visibility, &full_z) {
            (Some(v), Some(z)) => {
                Some(
                    pipelines
                        .upsample
                        .bind_group(device, &buffers.uniforms, &v.view, &raw_view, &z.view),
                )
            }
            _ => None,
        };
        let condition = layout.condition.then(|| {
            let ramped = image("sao.condition.ramped", size, Z_FORMAT, intermediate);
            let rows = image("sao.condition.rows", size, Z_FORMAT, rendered);
            // The ramps store the column estimates in it before the column fit renders it.
            let conditioned = image("sao.condition.depth", size, Z_FORMAT, z_usage);
            let csz_group =
                pipelines
                    .csz
                    .bind_group(device, DepthBinding::Float, &buffers.uniforms, &conditioned.view);
            ConditionTargets {
                ramped,
                rows,
                conditioned,
                csz_group,
            }
        });
        let z_view = full_z.as_ref().map_or(&level_views[0], |z| &z.view);
        let views = (0..views)
            .map(|_| {
                let visibility = image("sao.visibility", size, VISIBILITY_FORMAT, rendered);
                let history = layout.temporal.then(|| {
                    ["sao.history.0", "sao.history.1"]
                        .map(|label| image(label, size, HISTORY_FORMAT, rendered))
                });
                let temporal_groups = match (&frame_visibility, &history) {
                    (Some(current), Some(history)) => Some([0, 1].map(|i| {
                        pipelines.temporal.bind_group(
                            device,
                            &buffers.uniforms,
                            &buffers.temporal,
                            z_view,
                            &current.view,
                            &history[i].view,
                        )
                    })),
                    _ => None,
                };
                ViewTargets {
                    visibility,
                    history,
                    temporal_groups,
                }
            })
            .collect();
        SaoTargets {
            layout,
            working_size: working,
            pyramid,
            pyramid_view,
            level_views,
            raw,
            raw_view,
            blurred,
            blurred_view,
            full_z,
            half_visibility,
            frame_visibility,
            views,
            minify_groups,
            obscurance_group,
            blur_h_group,
            blur_v_group,
            half_depth_group,
            upsample_group,
            condition,
        }
    }

    /// `(width, height)` of the frame in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.layout.size
    }

    /// `(width, height)` the pyramid, obscurance and blurs run at: the frame's, or
    /// `(⌈w/2⌉, ⌈h/2⌉)` with half resolution (`sao::upsample::half_size`).
    pub fn working_size(&self) -> (u32, u32) {
        self.working_size
    }

    /// True when the targets are laid out for half resolution.
    pub fn half_resolution(&self) -> bool {
        self.layout.half_resolution
    }

    /// True when the targets hold temporal accumulation's history.
    pub fn temporal(&self) -> bool {
        self.layout.temporal
    }

    /// The z pyramid at the working size: R32Float, level i of DESIGN §3.2 in mip i. It has
    /// `min(MAX_MIP_LEVEL + 1, 1 + ⌊log2(max(w, h))⌋)` mips; missing higher levels equal the
    /// last (1×1) one.
    pub fn pyramid(&self) -> &wgpu::Texture {
        &self.pyramid
    }

    /// View of all pyramid levels (what the obscurance pass reads).
    pub fn pyramid_view(&self) -> &wgpu::TextureView {
        &self.pyramid_view
    }

    /// The full-size camera-space z (R32Float) that CSZ writes: its own texture with half
    /// resolution, else the pyramid (mip 0 of [`SaoTargets::pyramid`]).
    pub fn z(&self) -> &wgpu::Texture {
        self.full_z.as_ref().map_or(&self.pyramid, |z| &z.texture)
    }

    /// Half resolution's R8Unorm visibility after both blurs, before the upsample (`None` at
    /// full resolution).
    pub fn half_visibility(&self) -> Option<&wgpu::Texture> {
        self.half_visibility.as_ref().map(|i| &i.texture)
    }

    /// Temporal accumulation's input: this frame's R8Unorm visibility before the
    /// accumulation (`None` without it).
    pub fn frame_visibility(&self) -> Option<&wgpu::Texture> {
        self.frame_visibility.as_ref().map(|i| &i.texture)
    }

    /// Raw obscurance output at the working size (RGBA8: R = visibility, G/B = key hi/lo,
    /// A = 1).
    pub fn raw_ao_key(&self) -> &wgpu::Texture {
        &self.raw
    }

    /// After the horizontal blur (same layout as [`SaoTargets::raw_ao_key`]).
    pub fn blurred_ao_key(&self) -> &wgpu::Texture {
        &self.blurred
    }

    /// The final R8Unorm visibility of view 0.
    pub fn visibility(&self) -> &wgpu::Texture {
        &self.views[0].visibility.texture
    }

    /// View of the final visibility of view 0.
    pub fn visibility_view(&self) -> &wgpu::TextureView {
        &self.views[0].visibility.view
    }

    /// The final R8Unorm visibility of `view` (`None` past [`SaoPassDescriptor::views`]).
    pub fn view_visibility(&self, view: u32) -> Option<&wgpu::Texture> {
        Some(&self.views.get(view as usize)?.visibility.texture)
    }

    /// Bytes of GPU memory the targets occupy. At full resolution with one view: the
    /// pyramid (4 B at level 0, 4/3 of that over all levels, ≈ 5.3), the two RGBA8
    /// intermediates (8) and the output (1), about 14.3 per pixel; with half resolution a
    /// quarter of the pyramid and intermediates (3.3), the half-size visibility (0.25), the
    /// full-size z and the output (5), about 8.6; temporal
    /// accumulation adds 17 (the frame's visibility and two 8-byte histories), a depth step
    /// 12 (the conditioning's three R32Float targets), and each further view 1 (17 more with
    /// temporal accumulation).
    pub fn bytes(&self) -> u64 {
        let (w, h) = (self.layout.size.0 as u64, self.layout.size.1 as u64);
        let (ww, wh) = (self.working_size.0 as u64, self.working_size.1 as u64);
        let mut pyramid = 0;
        for level in 0..self.level_views.len() as u32 {
            pyramid += 4 * (ww >> level).max(1) * (wh >> level).max(1);
        }
        let views = self.views.len() as u64;
        let mut bytes = pyramid + ww * wh * (4 + 4) + w * h * views;
        if self.layout.half_resolution {
            bytes += w * h * 4 + ww * wh;
        }
        if self.layout.temporal {
            bytes += w * h * (1 + 2 * 8 * views);
        }
        if self.layout.condition {
            bytes += w * h * (4 + 4 + 4);
        }
        bytes
    }

    /// View of the raw obscurance output.
    pub fn raw_ao_key_view(&self) -> &wgpu::TextureView {
        &self.raw_view
    }

    /// View of the horizontally blurred AO + key.
    pub fn blurred_ao_key_view(&self) -> &wgpu::TextureView {
        &self.blurred_view
    }

    /// Where CSZ writes: the full-size z (half resolution) or the pyramid's level 0.
    fn csz_target(&self) -> &wgpu::TextureView {
        self.full_z.as_ref().map_or(&self.level_views[0], |z| &z.view)
    }

    /// Where the vertical blur writes: the half-size visibility (half resolution), the
    /// frame's visibility (temporal accumulation), or `view`'s output.
    fn blur_v_target(&self, view: usize) -> &wgpu::TextureView {
        match (&self.half_visibility, &self.frame_visibility) {
            (Some(half), _) => &half.view,
            (None, Some(frame)) => &frame.view,
            (None, None) => &self.views[view].visibility.view,
        }
    }

    /// Where the upsample writes: the frame's visibility (temporal accumulation) or `view`'s
    /// output.
    fn upsample_target(&self, view: usize) -> &wgpu::TextureView {
        self.frame_visibility
            .as_ref()
            .map_or(&self.views[view].visibility.view, |frame| &frame.view)
    }
}

/// What a [`SaoPass`] is created for.
#[derive(Debug, Clone, PartialEq)]
pub struct SaoPassDescriptor {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// SAO settings (validated by [`SaoPass::new`]).
    pub settings: Settings,
    /// What the depth texture's values mean: window depth (the default; any depth format or
    /// `R32Float`), linear depth or ray distance in metres (`R32Float`).
    pub depth_format: DepthFormat,
    /// How many views one submit may hold (split screen, VR eyes, probes): each view has its
    /// own uniforms slot (bound with dynamic offsets), output texture and temporal history,
    /// and [`SaoPass::encode_view`] picks one. At least 1; default 1. Each further view costs
    /// one byte per pixel (17 more with temporal accumulation) and three uniform slots of
    /// the device's `min_uniform_buffer_offset_alignment` (typically 256 bytes) each.
    pub views: u32,
    /// Record GPU timestamps for each pass ([`SaoPass::read_timings`]): a resolve and a copy
    /// per timed encode. Needs `Features::TIMESTAMP_QUERY`. Default off.
    pub timestamps: bool,
    /// The pipeline cache [`SaoPass::new`] compiles its pipelines through
    /// ([`SaoPipelines::with_cache`]); [`SaoPass::with_pipelines`] uses the pipelines' own.
    pub pipeline_cache: Option<wgpu::PipelineCache>,
}

impl SaoPassDescriptor {
    /// A `width`×`height` pass with `settings`, reading window depth, one view, no
    /// timestamps and no pipeline cache.
    pub fn new(width: u32, height: u32, settings: Settings) -> SaoPassDescriptor {
        SaoPassDescriptor {
            width,
            height,
            settings,
            depth_format: DepthFormat::Window,
            views: 1,
            timestamps: false,
            pipeline_cache: None,
        }
    }
}

/// The depth a [`SaoPass`] reads: one mip level of one array layer of a 2D texture. The pass
/// makes its own single-layer, single-mip view of it (the depth aspect for depth-stencil
/// formats), so it can check format, aspect and size itself; wgpu's `TextureView` does not
/// say which subresource it shows.
///
/// Readable formats: `Depth32Float`, `Depth24Plus`, `Depth24PlusStencil8`,
/// `Depth32FloatStencil8` and `Depth16Unorm` (window depth, their depth aspect as
/// `texture_depth_2d`), and `R32Float` (any [`DepthFormat`]). The texture must be
/// single-sampled with `TEXTURE_BINDING` usage, and the chosen mip level must have the pass's
/// size. `From<&Texture>` takes mip 0 of layer 0.
#[derive(Debug, Clone, Copy)]
pub struct SaoDepth<'a> {
    /// The texture (2D, possibly an array, possibly larger than the frame at mip 0).
    pub texture: &'a wgpu::Texture,
    /// The mip level holding the frame's depth.
    pub mip_level: u32,
    /// The array layer holding it.
    pub array_layer: u32,
}

impl<'a> SaoDepth<'a> {
    /// Mip 0 of layer 0 of `texture`.
    pub fn new(texture: &'a wgpu::Texture) -> SaoDepth<'a> {
        SaoDepth {
            texture,
            mip_level: 0,
            array_layer: 0,
        }
    }

    /// Mip 0 of layer `array_layer` (a texture array: one eye, one cascade, one probe face).
    pub fn layer(texture: &'a wgpu::Texture, array_layer: u32) -> SaoDepth<'a> {
        SaoDepth {
            array_layer,
            ..SaoDepth::new(texture)
        }
    }
}

impl<'a> From<&'a wgpu::Texture> for SaoDepth<'a> {
    fn from(texture: &'a wgpu::Texture) -> SaoDepth<'a> {
        SaoDepth::new(texture)
    }
}

/// The CSZ bind group for the last depth a view read, with the view the pass made of it.
#[derive(Debug)]
struct DepthCache {
    texture: wgpu::Texture,
    mip_level: u32,
    array_layer: u32,
    binding: DepthBinding,
    /// Kept alive with the bind group that binds it.
    _view: wgpu::TextureView,
    group: wgpu::BindGroup,
    /// The conditioning's (rows, columns) bind groups for this depth, where the targets have
    /// the conditioning and the depth is `R32Float`.
    condition_groups: Option<ConditionGroups>,
}

/// One frame of a sequence for temporal accumulation ([`SaoPass::encode_frame`]): the GPU
/// form of [`sao::Frame`], with the motion vectors as a texture.
#[derive(Debug, Clone, Copy)]
pub struct SaoFrame<'a> {
    /// This frame's view matrix (world → camera space, glam's right-handed convention). The
    /// pass keeps it, with the projection, to reproject the next frame.
    pub view: Mat4,
    /// The frame number: it picks the spiral's turn (`sao::temporal::frame_turns`).
    /// Consecutive numbers spread the turns best.
    pub index: u32,
    /// Optional screen-space motion: an `Rg32Float` or `Rg16Float` view of the frame's size
    /// with `TEXTURE_BINDING`, per pixel this frame's position of its surface point minus its
    /// position in the previous frame, in pixels (x right, y down), as [`sao::Frame::motion`].
    pub motion: Option<&'a wgpu::TextureView>,
    /// Drop the history before this frame (a camera cut).
    pub reset: bool,
}

impl SaoFrame<'_> {
    /// A frame seen through `view`, numbered `index`, with no motion vectors and no reset.
    pub fn new(view: Mat4, index: u32) -> SaoFrame<'static> {
        SaoFrame {
            view,
            index,
            motion: None,
            reset: false,
        }
    }
}

/// Temporal accumulation's state between frames, as `sao::Sao` keeps it.
#[derive(Debug, Default)]
struct History {
    /// The view and projection of the frame in the latest history texture; `None` before the
    /// first frame and after a reset.
    previous: Option<(DMat4, Projection)>,
    /// Temporal frames this view has recorded: the still camera's frame number.
    frames: u32,
    /// Which of the two history textures the last frame wrote (the next one reads it).
    latest: usize,
}

/// What a [`SaoPass`] keeps per view between encodes.
#[derive(Debug, Default)]
struct ViewState {
    depth: Option<DepthCache>,
    motion_group: Option<(wgpu::TextureView, wgpu::BindGroup)>,
    /// What the view's uniform slots hold (uploads are skipped when nothing changed).
    last_uniforms: Option<SaoUniforms>,
    last_half_uniforms: Option<SaoUniforms>,
    last_temporal: Option<TemporalUniforms>,
    history: History,
}

/// The SAO pass for one device, frame size and settings.
///
/// Pipelines are shared ([`SaoPipelines`]) and compiled on first use; the size-dependent
/// [`SaoTargets`] are made in [`SaoPass::new`], on a real [`SaoPass::resize`] and when
/// [`SaoPass::set_settings`] switches half resolution or temporal accumulation;
/// [`SaoPass::encode`] allocates nothing once a depth texture has been seen (the CSZ and
/// motion bind groups are cached per view for the last textures seen). Nothing waits on the
/// device: `new`, `resize` and `set_settings` check first what wgpu would reject (sizes
/// against the device's limits, the descriptor, the settings) and return it as an [`Error`].
///
/// Each encode writes its own uniforms slot, so several views ([`SaoPassDescriptor::views`],
/// [`SaoPass::encode_view`]) can be recorded into one submit; the intermediates are shared
/// and reused in recording order. With [`Settings::half_resolution`] the obscurance and
/// blurs run at `⌈w/2⌉ × ⌈h/2⌉` on a point-subsampled z and a depth-aware upsample writes the
/// output; with [`Settings::temporal`] each frame is blended into the view's reprojected
/// history ([`SaoPass::encode_frame`] for a moving camera; [`SaoPass::encode`] is a still
/// one), as `sao::Sao` does. The history is dropped by a resize, new settings and
/// [`SaoPass::reset_history`]. The viewer (`sao-view`, `Viewer::render`) is the worked
/// example of a frame loop with resizes.
///
/// ```no_run
/// # fn frame(device: &wgpu::Device, queue: &wgpu::Queue, depth: &wgpu::Texture,
/// #          projection: &sao::Projection) -> sao_wgpu::Result<()> {
/// use sao_wgpu::{SaoPass, SaoPassDescriptor};
/// // Once, for the device and the swap-chain size:
/// let mut sao = SaoPass::new(device, queue, SaoPassDescriptor::new(1920, 1080, sao::Settings::pc()))?;
/// // Every frame, after the depth pre-pass:
/// let mut encoder = device.create_command_encoder(&Default::default());
/// let visibility = sao.encode(&mut encoder, depth, projection)?; // R8Unorm, yours to keep
/// // ... bind `visibility` in the lighting pass and multiply ambient light by it ...
/// queue.submit([encoder.finish()]);
/// # Ok(()) }
/// ```
#[derive(Debug)]
pub struct SaoPass {
    device: wgpu::Device,
    queue: wgpu::Queue,
    pipelines: Arc<SaoPipelines>,
    settings: Settings,
    depth_format: DepthFormat,
    buffers: Buffers,
    targets: SaoTargets,
    views: Vec<ViewState>,
    timestamps: Option<Timestamps>,
    /// What the conditioning's uniform buffer holds.
    last_condition: Option<ConditionUniforms>,
}

/// The frame must not be empty, each side must be below `sao::depth::MAX_SIDE`, and the
/// guard band must leave an interior, at full size and (with half resolution, where it is
/// ⌈g/2⌉) at half size: the CPU reference's checks and errors, in its order.
fn check_size(settings: &Settings, width: u32, height: u32) -> Result<()> {
    if width == 0 || height == 0 {
        return Err(sao::DepthError::ZeroSize {
            width: width as usize,
            height: height as usize,
        }
        .into());
    }
    if width as usize >= sao::depth::MAX_SIDE || height as usize >= sao::depth::MAX_SIDE {
        return Err(sao::DepthError::TooLarge {
            width: width as usize,
            height: height as usize,
        }
        .into());
    }
    let g = settings.guard_band as u64;
    let (w, h) = (width as u64, height as u64);
    let (hw, hh, hg) = if settings.half_resolution {
        (w.div_ceil(2), h.div_ceil(2), g.div_ceil(2))
    } else {
        (w, h, g)
    };
    if 2 * g >= w || 2 * g >= h || 2 * hg >= hw || 2 * hg >= hh {
        return Err(sao::DepthError::GuardBandTooLarge {
            guard_band: settings.guard_band,
            width: width as usize,
            height: height as usize,
        }
        .into());
    }
    Ok(())
}

impl SaoPass {
    /// Makes the pipelines ([`SaoPipelines::with_cache`] with the descriptor's cache) and
    /// the targets for `desc`. `queue` uploads the per-encode [`SaoUniforms`] and the spiral
    /// taps (`Queue::write_buffer`). Never waits on the device; see [`SaoPass::with_pipelines`]
    /// for what is checked.
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, desc: SaoPassDescriptor) -> Result<SaoPass> {
        let pipelines = SaoPipelines::with_cache(device, desc.pipeline_cache.clone())?;
        SaoPass::with_pipelines(device, queue, pipelines, desc)
    }

    /// Like [`SaoPass::new`], sharing pipelines made before on the same device. Checked
    /// first, so that wgpu itself rejects nothing: the settings ([`sao::SettingsError`]), a
    /// zero size or a guard band without an interior ([`sao::DepthError`]), the device's
    /// limits for the size ([`check_device`]), `views` ≥ 1 and the uniform buffers within
    /// `max_buffer_size`, and `TIMESTAMP_QUERY` when timestamps are asked for
    /// ([`Error::Unsupported`]); a bad descriptor field is [`Error::Descriptor`].
    pub fn with_pipelines(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: Arc<SaoPipelines>,
        desc: SaoPassDescriptor,
    ) -> Result<SaoPass> {
        desc.settings.validate()?;
        check_size(&desc.settings, desc.width, desc.height)?;
        check_device(device, desc.width, desc.height)?;
        if desc.views == 0 {
            return Err(Error::Descriptor {
                field: "views",
                message: "must be >= 1, got 0".into(),
            });
        }
        let (_, _, uniform_bytes, temporal_bytes) = Buffers::sizes(device, desc.views);
        let max_buffer = device.limits().max_buffer_size;
        if uniform_bytes.max(temporal_bytes) > max_buffer {
            return Err(Error::Unsupported {
                limit: "max_buffer_size",
                required: format!(
                    ">= {} (uniforms for {} views)",
                    uniform_bytes.max(temporal_bytes),
                    desc.views
                ),
                available: max_buffer.to_string(),
            });
        }
        let timestamps = if desc.timestamps {
            if !device.features().contains(wgpu::Features::TIMESTAMP_QUERY) {
                return Err(Error::Unsupported {
                    limit: "Features::TIMESTAMP_QUERY",
                    required: "enabled (SaoPassDescriptor::timestamps)".into(),
                    available: "not enabled on this device".into(),
                });
            }
            Some(Timestamps::new(device))
        } else {
            None
        };
        let buffers = Buffers::new(device, desc.views);
        let layout = Layout::new((desc.width, desc.height), &desc.settings);
        let targets = SaoTargets::new(device, &pipelines, &buffers, layout, desc.views);
        let pass = SaoPass {
            device: device.clone(),
            queue: queue.clone(),
            pipelines,
            settings: desc.settings,
            depth_format: desc.depth_format,
            buffers,
            targets,
            views: (0..desc.views).map(|_| ViewState::default()).collect(),
            timestamps,
            last_condition: None,
        };
        pass.write_taps();
        Ok(pass)
    }

    fn write_taps(&self) {
        let s = &self.settings;
        let taps: Vec<SpiralTap> = spiral_taps(s.samples, s.effective_spiral_turns());
        self.queue
            .write_buffer(&self.buffers.taps, 0, bytemuck::cast_slice(&taps));
    }

    /// The pipelines, to share with another pass on the same device.
    pub fn pipelines(&self) -> &Arc<SaoPipelines> {
        &self.pipelines
    }

    /// The settings in force.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Replaces the settings: validated first (on error nothing changes). No pipeline is
    /// rebuilt (one the new settings need is compiled at the next encode); new spiral taps
    /// are uploaded when the sample count or turns change, and the targets are rebuilt when
    /// the depth step, half resolution or temporal accumulation is switched on or off. Settings that differ from the
    /// current ones drop every view's history (as `sao::Sao::set_settings`).
    pub fn set_settings(&mut self, settings: Settings) -> Result<()> {
        settings.validate()?;
        let size = self.targets.size();
        check_size(&settings, size.0, size.1)?;
        let layout = Layout::new(size, &settings);
        if layout != self.targets.layout {
            self.rebuild_targets(layout);
        }
        let taps_changed = settings.samples != self.settings.samples
            || settings.effective_spiral_turns() != self.settings.effective_spiral_turns();
        if settings != self.settings {
            self.reset_history();
        }
        self.settings = settings;
        if taps_changed {
            self.write_taps();
        }
        Ok(())
    }

    /// What the depth values mean.
    pub fn depth_format(&self) -> DepthFormat {
        self.depth_format
    }

    /// Sets what the depth values mean (window depth, linear depth, ray distance).
    pub fn set_depth_format(&mut self, depth_format: DepthFormat) {
        self.depth_format = depth_format;
    }

    /// `(width, height)` of the frame.
    pub fn size(&self) -> (u32, u32) {
        self.targets.size()
    }

    /// How many views the pass holds ([`SaoPassDescriptor::views`]).
    pub fn views(&self) -> u32 {
        self.views.len() as u32
    }

    /// Rebuilds the targets for a new frame size and drops every view's history; does
    /// nothing if the size is unchanged. Checks the size first (zero, guard band, the
    /// device's `max_texture_dimension_2d`) and never waits on the device. The old targets
    /// are dropped (wgpu frees them once no submitted work uses them), so views returned by
    /// earlier encodes keep the last image written into them.
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        if (width, height) == self.targets.size() {
            return Ok(());
        }
        check_size(&self.settings, width, height)?;
        check_device(&self.device, width, height)?;
        self.rebuild_targets(Layout::new((width, height), &self.settings));
        Ok(())
    }

    fn rebuild_targets(&mut self, layout: Layout) {
        self.targets = SaoTargets::new(
            &self.device,
            &self.pipelines,
            &self.buffers,
            layout,
            self.views.len() as u32,
        );
        for view in &mut self.views {
            view.depth = None;
            view.history.previous = None;
            view.history.latest = 0;
        }
    }

    /// The size-dependent textures (for reading intermediates back).
    pub fn targets(&self) -> &SaoTargets {
        &self.targets
    }

    /// The R8Unorm visibility that [`SaoPass::encode`] (view 0) writes.
    pub fn visibility_view(&self) -> &wgpu::TextureView {
        self.targets.visibility_view()
    }

    /// Temporal accumulation's history of view 0 after the last recorded frame: an
    /// [`HISTORY_TEXEL_FORMAT`] texture of the frame's size, one [`sao::HistoryTexel`] per
    /// texel (`None` without temporal accumulation). Its contents mean nothing before the
    /// first frame or after a reset until a frame is recorded.
    pub fn history(&self) -> Option<&wgpu::Texture> {
        let history = self.targets.views[0].history.as_ref()?;
        Some(&history[self.views[0].history.latest].texture)
    }

    /// True when view 0's next frame blends into a history (temporal accumulation is on and
    /// no resize, settings change or reset has dropped it since the last frame).
    pub fn has_history(&self) -> bool {
        self.settings.temporal && self.views[0].history.previous.is_some()
    }

    /// Drops temporal accumulation's history of every view: the next frames start afresh (a
    /// camera cut).
    pub fn reset_history(&mut self) {
        for view in &mut self.views {
            view.history.previous = None;
        }
    }

    /// True when each encode records GPU timestamps ([`SaoPassDescriptor::timestamps`]).
    pub fn has_timestamps(&self) -> bool {
        self.timestamps.is_some()
    }

    /// The full-size uniforms the last encode of view 0 uploaded.
    pub fn last_uniforms(&self) -> Option<&SaoUniforms> {
        self.views[0].last_uniforms.as_ref()
    }

    /// The temporal uniforms the last temporal frame of view 0 uploaded.
    pub fn last_temporal_uniforms(&self) -> Option<&TemporalUniforms> {
        self.views[0].last_temporal.as_ref()
    }

    /// Checks `depth` (format, subresource, size, usage, samples; see [`SaoDepth`]) and
    /// returns how it is bound and the D2 view of its one subresource to bind.
    fn depth_binding(&self, depth: &SaoDepth<'_>) -> Result<DepthBinding> {
        let texture = depth.texture;
        let format = texture.format();
        let binding = depth_binding_for(format).ok_or_else(|| unreadable_format(format))?;
        if binding == DepthBinding::Depth && self.depth_format != DepthFormat::Window {
            return Err(Error::DepthTexture(format!(
                "a {format:?} texture holds window depth, but the pass expects {} depth",
                self.depth_format.name()
            )));
        }
        if texture.dimension() != wgpu::TextureDimension::D2 {
            return Err(Error::DepthTexture(format!(
                "dimension is {:?} (use a 2D texture or 2D array)",
                texture.dimension()
            )));
        }
        if depth.mip_level >= texture.mip_level_count() {
            return Err(Error::DepthTexture(format!(
                "mip level {} does not exist (the texture has {})",
                depth.mip_level,
                texture.mip_level_count()
            )));
        }
        if depth.array_layer >= texture.depth_or_array_layers() {
            return Err(Error::DepthTexture(format!(
                "array layer {} does not exist (the texture has {})",
                depth.array_layer,
                texture.depth_or_array_layers()
            )));
        }
        let size = (
            (texture.width() >> depth.mip_level).max(1),
            (texture.height() >> depth.mip_level).max(1),
        );
        let (w, h) = self.targets.size();
        if size != (w, h) {
            return Err(Error::DepthTexture(format!(
                "size {}x{} (mip {}) differs from the pass's {w}x{h} (call resize first)",
                size.0, size.1, depth.mip_level
            )));
        }
        if !texture.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING) {
            return Err(Error::DepthTexture("usage lacks TEXTURE_BINDING".into()));
        }
        if texture.sample_count() != 1 {
            return Err(Error::DepthTexture(format!(
                "sample count is {} (resolve multisampled depth first)",
                texture.sample_count()
            )));
        }
        Ok(binding)
    }

    /// The CSZ bind group of `view` for `depth`, made (with its view of the texture) when the
    /// view last read another texture or subresource.
    fn depth_group(&mut self, view: usize, depth: &SaoDepth<'_>, binding: DepthBinding) -> &wgpu::BindGroup {
        let state = &mut self.views[view];
        let cached = state.depth.as_ref().is_some_and(|c| {
            &c.texture == depth.texture
                && c.mip_level == depth.mip_level
                && c.array_layer == depth.array_layer
                && c.binding == binding
        });
        if !cached {
            // Depth-stencil formats bind their depth aspect alone.
            let aspect = match binding {
                DepthBinding::Depth => wgpu::TextureAspect::DepthOnly,
                DepthBinding::Float => wgpu::TextureAspect::All,
            };
            let texture_view = depth.texture.create_view(&wgpu::TextureViewDescriptor {
                label: Some("sao.depth"),
                dimension: Some(wgpu::TextureViewDimension::D2),
                aspect,
                base_mip_level: depth.mip_level,
                mip_level_count: Some(1),
                base_array_layer: depth.array_layer,
                array_layer_count: Some(1),
                ..Default::default()
            });
            let group =
                self.pipelines
                    .csz
                    .bind_group(&self.device, binding, &self.buffers.uniforms, &texture_view);
            let condition_groups = self
                .targets
                .condition
                .as_ref()
                .filter(|_| binding == DepthBinding::Float)
                .map(|c| {
                    let views = ConditionViews {
                        ramped: &c.ramped.view,
                        rows: &c.rows.view,
                        conditioned: &c.conditioned.view,
                    };
                    self.pipelines.condition.bind_groups(
                        &self.device,
                        &self.buffers.condition,
                        &texture_view,
                        views,
                    )
                });
            state.depth = Some(DepthCache {
                texture: depth.texture.clone(),
                mip_level: depth.mip_level,
                array_layer: depth.array_layer,
                binding,
                _view: texture_view,
                group,
                condition_groups,
            });
        }
        &state.depth.as_ref().expect("set above").group
    }

    fn check_motion(&self, motion: &wgpu::TextureView) -> Result<()> {
        let texture = motion.texture();
        let format = texture.format();
        if !matches!(
            format,
            wgpu::TextureFormat::Rg32Float | wgpu::TextureFormat::Rg16Float
        ) {
            return Err(Error::MotionTexture(format!(
                "format {format:?} is not supported (use Rg32Float or Rg16Float)"
            )));
        }
        let (w, h) = self.targets.size();
        if (texture.width(), texture.height()) != (w, h) {
            return Err(Error::MotionTexture(format!(
                "size {}x{} differs from the pass's {w}x{h}",
                texture.width(),
                texture.height()
            )));
        }
        if !texture.usage().contains(wgpu::TextureUsages::TEXTURE_BINDING) {
            return Err(Error::MotionTexture("usage lacks TEXTURE_BINDING".into()));
        }
        if texture.sample_count() != 1 {
            return Err(Error::MotionTexture(format!(
                "sample count is {}",
                texture.sample_count()
            )));
        }
        Ok(())
    }

    /// Records CSZ → pyramid (levels 1..=5) → raw obscurance → blur H → blur V for view 0
    /// into `encoder`, inside `push_debug_group("sao")` with `sao.<pass>` labels, and returns
    /// the R8Unorm visibility (1 = unoccluded) that the recorded work writes: a view the
    /// caller may keep (wgpu views are reference counted); the next encode of view 0, or a
    /// resize, writes it again or replaces it. Half resolution adds `sao.half_depth` before
    /// the pyramid and `sao.upsample` after blur V, temporal accumulation `sao.temporal`
    /// last; with it, each call is one more frame of a still camera
    /// ([`SaoPass::encode_frame`] for a moving one).
    ///
    /// `depth` is a texture (mip 0 of layer 0) or a [`SaoDepth`]: see there for what it
    /// accepts. The [`SaoUniforms`] for `projection` go to view 0's slot with
    /// `Queue::write_buffer`, which takes effect at the next submit: encode each view at most
    /// once per submit ([`SaoPass::encode_view`] for several views). Depth values the CPU
    /// reference rejects (window depth outside [0, 1], NaN, negative or infinite linear depth)
    /// are background here: an engine's depth buffer is not validated pixel by pixel
    /// (`sao::csz` states the policy).
    pub fn encode<'a>(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        depth: impl Into<SaoDepth<'a>>,
        projection: &Projection,
    ) -> Result<wgpu::TextureView> {
        self.record(0, encoder, &depth.into(), projection, None)
    }

    /// [`SaoPass::encode`] for one frame of a sequence: with [`Settings::temporal`], the
    /// frame's view matrix reprojects the history of the frames before it (its motion
    /// vectors, if given, replace the reprojected position), its index turns the spiral and
    /// [`SaoFrame::reset`] drops the history first, as `sao::Sao::compute_frame`. Without
    /// temporal accumulation the frame is not used. A non-finite or singular view matrix is
    /// the CPU's [`sao::FrameError`]; an unusable motion texture [`Error::MotionTexture`].
    pub fn encode_frame<'a>(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        depth: impl Into<SaoDepth<'a>>,
        projection: &Projection,
        frame: &SaoFrame<'_>,
    ) -> Result<wgpu::TextureView> {
        self.record(0, encoder, &depth.into(), projection, Some(frame))
    }

    /// [`SaoPass::encode`] or [`SaoPass::encode_frame`] (with `frame`) for view `view` of
    /// [`SaoPassDescriptor::views`]: its own uniforms slot, output and history, so the views
    /// of one submit do not overwrite each other. A view past the descriptor's count is
    /// [`Error::View`].
    pub fn encode_view<'a>(
        &mut self,
        view: u32,
        encoder: &mut wgpu::CommandEncoder,
        depth: impl Into<SaoDepth<'a>>,
        projection: &Projection,
        frame: Option<&SaoFrame<'_>>,
    ) -> Result<wgpu::TextureView> {
        if view >= self.views() {
            return Err(Error::View {
                view,
                views: self.views(),
            });
        }
        self.record(view, encoder, &depth.into(), projection, frame)
    }

    fn record(
        &mut self,
        view_index: u32,
        encoder: &mut wgpu::CommandEncoder,
        depth: &SaoDepth<'_>,
        projection: &Projection,
        frame: Option<&SaoFrame<'_>>,
    ) -> Result<wgpu::TextureView> {
        let vi = view_index as usize;
        let binding = self.depth_binding(depth)?;
        let (w, h) = self.targets.size();
        let (half, temporal) = (self.settings.half_resolution, self.settings.temporal);
        let motion = if temporal {
            frame.and_then(|f| f.motion)
        } else {
            None
        };
        if temporal {
            if let Some(f) = frame {
                sao::Frame::new(f.view, f.index).validate(w as usize, h as usize)?;
            }
            if let Some(m) = motion {
                self.check_motion(m)?;
            }
        }
        let (u_offset, t_offset) = self.buffers.offsets(view_index);
        let mut uniforms = SaoUniforms::new(&self.settings, projection, w, h, self.depth_format);
        let state = &mut self.views[vi];
        // Temporal accumulation: this frame's view and number (a still camera without a frame).
        let view = if temporal {
            if frame.is_some_and(|f| f.reset) {
                state.history.previous = None;
            }
            let previous = state.history.previous.map(|(v, _)| v);
            // The CPU's rule for the view and the turn (its motion vectors do not enter it).
            let cpu = frame.map(|f| sao::Frame {
                reset: f.reset,
                ..sao::Frame::new(f.view, f.index)
            });
            let (view, turns) = frame_view(cpu.as_ref(), previous, state.history.frames);
            uniforms.frame_turns = turns;
            Some(view)
        } else {
            None
        };
        if state.last_uniforms != Some(uniforms) {
            self.queue.write_buffer(
                &self.buffers.uniforms,
                u_offset as u64,
                bytemuck::bytes_of(&uniforms),
            );
            state.last_uniforms = Some(uniforms);
        }
        if half {
            let half_u = half_uniforms(&uniforms);
            if state.last_half_uniforms != Some(half_u) {
                self.queue.write_buffer(
                    &self.buffers.half_uniforms,
                    u_offset as u64,
                    bytemuck::bytes_of(&half_u),
                );
                state.last_half_uniforms = Some(half_u);
            }
        }
        if let Some(view) = view {
            let (previous_view, previous_projection) = state.history.previous.unwrap_or((view, *projection));
            let t = TemporalUniforms::new(
                &self.settings,
                (view, projection),
                previous_view,
                &previous_projection,
                w,
                h,
                state.history.previous.is_some(),
                motion.is_some(),
            );
            if state.last_temporal != Some(t) {
                self.queue
                    .write_buffer(&self.buffers.temporal, t_offset as u64, bytemuck::bytes_of(&t));
                state.last_temporal = Some(t);
            }
        }
        if let Some(m) = motion {
            if !matches!(&state.motion_group, Some((view, _)) if view == m) {
                let group = self.pipelines.temporal.motion_bind_group(&self.device, m);
                state.motion_group = Some((m.clone(), group));
            }
        }
        self.depth_group(vi, depth, binding);
        // Quantised depth is conditioned first, except window depth (as sao::Sao does).
        let conditioning = self.targets.condition.is_some() && self.depth_format != DepthFormat::Window;
        if conditioning {
            let c = ConditionUniforms::new(&self.settings.depth_step);
            if self.last_condition != Some(c) {
                self.queue
                    .write_buffer(&self.buffers.condition, 0, bytemuck::bytes_of(&c));
                self.last_condition = Some(c);
            }
        }
        if let Some(ts) = self.timestamps.as_mut() {
            let mut passes = Vec::new();
            if conditioning {
                passes.extend([TimedPass::Condition; 3]);
            }
            passes.push(TimedPass::Csz);
            if half {
                passes.push(TimedPass::HalfDepth);
            }
            passes.extend([
                TimedPass::Pyramid,
                TimedPass::Obscurance,
                TimedPass::BlurH,
                TimedPass::BlurV,
            ]);
            if half {
                passes.push(TimedPass::Upsample);
            }
            if temporal {
                passes.push(TimedPass::Temporal);
            }
            ts.begin(&passes);
        }
        let state = &self.views[vi];
        let depth_cache = state.depth.as_ref().expect("set above");
        let condition = if conditioning {
            let targets = self.targets.condition.as_ref().expect("conditioning has targets");
            let groups = depth_cache
                .condition_groups
                .as_ref()
                .expect("non-window depth is R32Float, which gets the groups");
            Some((targets, groups))
        } else {
            None
        };
        // CSZ reads the conditioned depth, or the depth as given.
        let (csz_group, binding) = match condition {
            Some((targets, _)) => (&targets.csz_group, DepthBinding::Float),
            None => (&depth_cache.group, binding),
        };
        let p = &*self.pipelines;
        let ctx = &p.ctx;
        let t = &self.targets;
        let ts = self.timestamps.as_ref();
        let working = t.working_size;
        let compute = |encoder: &'_ mut wgpu::CommandEncoder, label, pass| {
            encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(label),
                    timestamp_writes: ts.and_then(|ts| ts.compute(pass)),
                })
                .forget_lifetime()
        };

        let render = |encoder: &'_ mut wgpu::CommandEncoder,
                      label,
                      pass,
                      targets: &[Option<wgpu::RenderPassColorAttachment<'_>>]| {
            encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some(label),
                    color_attachments: targets,
                    depth_stencil_attachment: None,
                    timestamp_writes: ts.and_then(|ts| ts.render(pass)),
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime()
        };

        encoder.push_debug_group("sao");
        if let Some((targets, groups)) = condition {
            {
                let mut pass = compute(encoder, condition::RAMPS, TimedPass::Condition);
                p.condition.record_ramps(ctx, &mut pass, groups, t.layout.size);
            }
            for ((label, _), columns, target) in [
                (condition::ROWS, false, &targets.rows.view),
                (condition::COLUMNS, true, &targets.conditioned.view),
            ] {
                let mut pass = render(
                    encoder,
                    label,
                    TimedPass::Condition,
                    &[attachment(target, wgpu::Color::BLACK)],
                );
                p.condition.record_fit(ctx, &mut pass, columns, groups);
            }
        }
        {
            let mut pass = render(
                encoder,
                "sao.csz",
                TimedPass::Csz,
                &[attachment(t.csz_target(), wgpu::Color::BLACK)],
            );
            p.csz.record(ctx, &mut pass, binding, (csz_group, u_offset));
        }
        if let Some(group) = &t.half_depth_group {
            let mut pass = compute(encoder, "sao.half_depth", TimedPass::HalfDepth);
            p.minify.record_half_depth(ctx, &mut pass, group, working);
        }
        {
            let mut pass = compute(encoder, "sao.pyramid", TimedPass::Pyramid);
            for (i, group) in t.minify_groups.iter().enumerate() {
                let level = i as u32 + 1;
                let size = ((working.0 >> level).max(1), (working.1 >> level).max(1));
                p.minify.record(ctx, &mut pass, group, size);
            }
        }
        {
            let mut pass = render(
                encoder,
                "sao.obscurance",
                TimedPass::Obscurance,
                &[attachment(&t.raw_view, wgpu::Color::WHITE)],
            );
            p.obscurance.record(
                ctx,
                &mut pass,
                (self.settings.estimator, self.settings.falloff),
                (&t.obscurance_group, u_offset),
            );
        }
        {
            let mut pass = render(
                encoder,
                "sao.blur_h",
                TimedPass::BlurH,
                &[attachment(&t.blurred_view, wgpu::Color::WHITE)],
            );
            p.blur.record_h(
                ctx,
                &mut pass,
                self.settings.blur_radius,
                (&t.blur_h_group, u_offset),
            );
        }
        {
            let mut pass = render(
                encoder,
                "sao.blur_v",
                TimedPass::BlurV,
                &[attachment(t.blur_v_target(vi), wgpu::Color::WHITE)],
            );
            p.blur.record_v(
                ctx,
                &mut pass,
                self.settings.blur_radius,
                (&t.blur_v_group, u_offset),
            );
        }
        if let Some(group) = &t.upsample_group {
            let mut pass = render(
                encoder,
                "sao.upsample",
                TimedPass::Upsample,
                &[attachment(t.upsample_target(vi), wgpu::Color::WHITE)],
            );
            p.upsample.record(ctx, &mut pass, (group, u_offset));
        }
        let targets = &t.views[vi];
        let mut recorded = None;
        if let (Some(view), Some(groups), Some(history)) = (view, &targets.temporal_groups, &targets.history)
        {
            let read = state.history.latest;
            let write = 1 - read;
            let motion_group = match (motion, &state.motion_group) {
                (Some(_), Some((_, group))) => group,
                _ => p.temporal.no_motion(),
            };
            {
                let mut pass = render(
                    encoder,
                    "sao.temporal",
                    TimedPass::Temporal,
                    &[
                        attachment(&targets.visibility.view, wgpu::Color::WHITE),
                        attachment(&history[write].view, wgpu::Color::TRANSPARENT),
                    ],
                );
                let still = state
                    .last_temporal
                    .is_some_and(|t| t.flags & TEMPORAL_FLAG_STILL != 0);
                p.temporal.record(
                    ctx,
                    &mut pass,
                    (&groups[read], [u_offset, t_offset]),
                    motion_group,
                    still,
                );
            }
            recorded = Some((view, write));
        }
        let output = targets.visibility.view.clone();
        if let Some(ts) = self.timestamps.as_mut() {
            ts.resolve(encoder);
        }
        encoder.pop_debug_group();
        if let Some((view, write)) = recorded {
            let history = &mut self.views[vi].history;
            history.latest = write;
            history.previous = Some((view, *projection));
            history.frames = history.frames.wrapping_add(1);
        }
        Ok(output)
    }

    /// The GPU time per pass of the last timed encode ([`SaoPassDescriptor::timestamps`]), once
    /// its submission has finished: `None` without timestamps, before any timed encode, and
    /// while the GPU has not finished it (or it is not submitted yet). Never blocks: it polls
    /// the device once (`PollType::Poll`) and returns. The timings wait until read; while
    /// they do, later encodes are not timed, so read them each frame (after `Queue::submit`)
    /// to time every frame.
    pub fn read_timings(&mut self) -> Result<Option<sao::PassTimings>> {
        match self.timestamps.as_mut() {
            Some(ts) => ts.read(&self.device, &self.queue),
            None => Ok(None),
        }
    }
}
