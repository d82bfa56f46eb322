//! [`SaoPass`], the pass an engine on wgpu drops into its frame; [`SaoPipelines`], what lives
//! as long as the device; [`SaoTargets`], what depends on the frame size.

use std::mem::size_of;
use std::sync::Arc;

use glam::{DMat4, Mat4};
use sao::constants::{MAX_MIP_LEVEL, WORKGROUP_SIZE};
use sao::obscurance::{spiral_taps, SpiralTap};
use sao::temporal::{frame_view, TemporalUniforms};
use sao::upsample::{half_size, half_uniforms};
use sao::{DepthFormat, Projection, SaoUniforms, Settings};

use crate::error::{Error, ErrorScopes, Result};
use crate::passes::attachment;
use crate::passes::blur::{BlurPass, VISIBILITY_FORMAT};
use crate::passes::csz::{CszPass, DepthBinding};
use crate::passes::minify::MinifyPass;
use crate::passes::obscurance::{ObscurancePass, TAPS_BYTES};
use crate::passes::temporal::{TemporalPass, HISTORY_FORMAT};
use crate::passes::upsample::UpsamplePass;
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

/// Everything SAO needs that lives as long as the device: shader modules, bind-group
/// layouts and pipelines of all the passes (two CSZ variants, one obscurance pipeline per
/// falloff kernel, half resolution's half depth and upsample, temporal accumulation). Built
/// once, shared by every [`SaoPass`] on the device through an `Arc`.
#[derive(Debug)]
pub struct SaoPipelines {
    pub(crate) csz: CszPass,
    pub(crate) minify: MinifyPass,
    pub(crate) obscurance: ObscurancePass,
    pub(crate) blur: BlurPass,
    pub(crate) upsample: UpsamplePass,
    pub(crate) temporal: TemporalPass,
}

impl SaoPipelines {
    /// Compiles every pipeline. Shader or validation errors come back as [`Error`]s.
    pub fn new(device: &wgpu::Device) -> Result<Arc<SaoPipelines>> {
        check_device(device, 1, 1)?;
        let scopes = ErrorScopes::push(device);
        let pipelines = SaoPipelines {
            csz: CszPass::new(device),
            minify: MinifyPass::new(device),
            obscurance: ObscurancePass::new(device),
            blur: BlurPass::new(device),
            upsample: UpsamplePass::new(device),
            temporal: TemporalPass::new(device),
        };
        scopes.pop()?;
        Ok(Arc::new(pipelines))
    }
}

/// A texture and its default view.
#[derive(Debug)]
struct Image {
    texture: wgpu::Texture,
    view: wgpu::TextureView,
}

/// The uniform buffers of a [`SaoPass`], which every [`SaoTargets`] it builds binds.
#[derive(Debug)]
struct Buffers {
    /// The full-size [`SaoUniforms`].
    uniforms: wgpu::Buffer,
    /// Half resolution's [`half_uniforms`] (written only with half resolution).
    half_uniforms: wgpu::Buffer,
    taps: wgpu::Buffer,
    /// Temporal accumulation's [`TemporalUniforms`] (written only with it).
    temporal: wgpu::Buffer,
}

impl Buffers {
    fn new(device: &wgpu::Device) -> Buffers {
        let buffer = |label, size| {
            device.create_buffer(&wgpu::BufferDescriptor {
                label: Some(label),
                size,
                usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
                mapped_at_creation: false,
            })
        };
        let uniforms = size_of::<SaoUniforms>() as u64;
        Buffers {
            uniforms: buffer("sao.uniforms", uniforms),
            half_uniforms: buffer("sao.uniforms.half", uniforms),
            taps: buffer("sao.spiral_taps", TAPS_BYTES),
            temporal: buffer("sao.uniforms.temporal", size_of::<TemporalUniforms>() as u64),
        }
    }
}

/// What the targets are laid out for: the frame size and the two options that add passes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Layout {
    size: (u32, u32),
    half_resolution: bool,
    temporal: bool,
}

impl Layout {
    fn new(size: (u32, u32), settings: &Settings) -> Layout {
        Layout {
            size,
            half_resolution: settings.half_resolution,
            temporal: settings.temporal,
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

/// The size-dependent resources of a [`SaoPass`]: the z pyramid (one R32Float texture, the
/// levels as mips), the two RGBA8 AO + key intermediates, the R8Unorm visibility and the
/// bind groups that tie them together; with half resolution also the full-size z and the
/// half-size blurred visibility (the pyramid and the AO + key intermediates are then half
/// size), and with temporal accumulation the frame's R8Unorm visibility and the two rg32uint
/// history textures that alternate as read and written. Rebuilt only when the size changes,
/// or when new settings switch half resolution or temporal accumulation.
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
    visibility: wgpu::Texture,
    visibility_view: wgpu::TextureView,
    full_z: Option<Image>,
    half_visibility: Option<Image>,
    frame_visibility: Option<Image>,
    history: Option<[Image; 2]>,
    minify_groups: Vec<wgpu::BindGroup>,
    obscurance_group: wgpu::BindGroup,
    blur_h_group: wgpu::BindGroup,
    blur_v_group: wgpu::BindGroup,
    half_depth_group: Option<wgpu::BindGroup>,
    upsample_group: Option<wgpu::BindGroup>,
    /// Group i reads history i (and the pass writes history 1 − i).
    temporal_groups: Option<[wgpu::BindGroup; 2]>,
}

/// Mip levels of the pyramid texture: all of 0..=MAX_MIP_LEVEL that the size allows. A
/// smaller image's last mip is 1×1, which every higher level of the pyramid would equal.
fn pyramid_mips(width: u32, height: u32) -> u32 {
    let max_mips = 32 - width.max(height).leading_zeros();
    max_mips.min(MAX_MIP_LEVEL + 1)
}

impl SaoTargets {
    fn new(device: &wgpu::Device, pipelines: &SaoPipelines, buffers: &Buffers, layout: Layout) -> SaoTargets {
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
        let rendered = U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC;
        let size = layout.size;
        let working = layout.working_size();
        let mips = pyramid_mips(working.0, working.1);
        let pyramid = texture("sao.z_pyramid", working, Z_FORMAT, mips, intermediate);
        let raw = texture("sao.ao_key.raw", working, AO_KEY_FORMAT, 1, intermediate);
        let blurred = texture("sao.ao_key.blurred_h", working, AO_KEY_FORMAT, 1, intermediate);
        let visibility = texture("sao.visibility", size, VISIBILITY_FORMAT, 1, rendered);
        let half = layout.half_resolution;
        let full_z = half.then(|| image("sao.z_full", size, Z_FORMAT, intermediate));
        let half_visibility =
            half.then(|| image("sao.visibility.half", working, VISIBILITY_FORMAT, rendered));
        let frame_visibility = layout
            .temporal
            .then(|| image("sao.visibility.frame", size, VISIBILITY_FORMAT, rendered));
        let history = layout.temporal.then(|| {
            ["sao.history.0", "sao.history.1"].map(|label| image(label, size, HISTORY_FORMAT, rendered))
        });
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
        let visibility_view = visibility.create_view(&Default::default());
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
        let obscurance_group = pipelines.obscurance.bind_group(
            device,
            working_uniforms,
            &buffers.taps,
            &pyramid_view,
            &raw_view,
        );
        let blur_h_group = pipelines
            .blur
            .h_bind_group(device, working_uniforms, &raw_view, &blurred_view);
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
        let z_view = full_z.as_ref().map_or(&level_views[0], |z| &z.view);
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
            visibility,
            visibility_view,
            full_z,
            half_visibility,
            frame_visibility,
            history,
            minify_groups,
            obscurance_group,
            blur_h_group,
            blur_v_group,
            half_depth_group,
            upsample_group,
            temporal_groups,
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

    /// The final R8Unorm visibility.
    pub fn visibility(&self) -> &wgpu::Texture {
        &self.visibility
    }

    /// View of the final visibility.
    pub fn visibility_view(&self) -> &wgpu::TextureView {
        &self.visibility_view
    }

    /// Bytes of GPU memory the targets occupy: about 13.3 per pixel at full resolution, about
    /// 8.3 with half resolution; temporal accumulation adds 17.
    pub fn bytes(&self) -> u64 {
        let (w, h) = (self.layout.size.0 as u64, self.layout.size.1 as u64);
        let (ww, wh) = (self.working_size.0 as u64, self.working_size.1 as u64);
        let mut pyramid = 0;
        for level in 0..self.level_views.len() as u32 {
            pyramid += 4 * (ww >> level).max(1) * (wh >> level).max(1);
        }
        let mut bytes = pyramid + ww * wh * (4 + 4) + w * h;
        if self.layout.half_resolution {
            bytes += w * h * 4 + ww * wh;
        }
        if self.layout.temporal {
            bytes += w * h * (1 + 2 * 8);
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
    /// frame's visibility (temporal accumulation), or the output.
    fn blur_v_target(&self) -> &wgpu::TextureView {
        match (&self.half_visibility, &self.frame_visibility) {
            (Some(half), _) => &half.view,
            (None, Some(frame)) => &frame.view,
            (None, None) => &self.visibility_view,
        }
    }

    /// Where the upsample writes: the frame's visibility (temporal accumulation) or the
    /// output.
    fn upsample_target(&self) -> &wgpu::TextureView {
        self.frame_visibility
            .as_ref()
            .map_or(&self.visibility_view, |frame| &frame.view)
    }
}

/// What a [`SaoPass`] is created for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SaoPassDescriptor {
    /// Frame width in pixels.
    pub width: u32,
    /// Frame height in pixels.
    pub height: u32,
    /// SAO settings (validated by [`SaoPass::new`]).
    pub settings: Settings,
    /// What the depth texture's values mean: window depth (the default; `Depth32Float` or
    /// `R32Float`), linear depth or ray distance in metres (`R32Float`).
    pub depth_format: DepthFormat,
}

impl SaoPassDescriptor {
    /// A `width`×`height` pass with `settings`, reading window depth.
    pub fn new(width: u32, height: u32, settings: Settings) -> SaoPassDescriptor {
        SaoPassDescriptor {
            width,
            height,
            settings,
            depth_format: DepthFormat::Window,
        }
    }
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
    /// Temporal frames this pass has recorded: the still camera's frame number.
    frames: u32,
    /// Which of the two history textures the last frame wrote (the next one reads it).
    latest: usize,
}

/// The SAO pass for one device, frame size and settings.
///
/// Pipelines are made once ([`SaoPipelines`]), the size-dependent [`SaoTargets`] only in
/// [`SaoPass::new`], on a real [`SaoPass::resize`] and when [`SaoPass::set_settings`] switches
/// half resolution or temporal accumulation; [`SaoPass::encode`] allocates nothing (the CSZ
/// and motion bind groups are cached for the last views seen).
///
/// With [`Settings::half_resolution`] the obscurance and blurs run at `⌈w/2⌉ × ⌈h/2⌉` on a
/// point-subsampled z and a depth-aware upsample writes the output; with
/// [`Settings::temporal`] each frame is blended into a reprojected history
/// ([`SaoPass::encode_frame`] for a moving camera; [`SaoPass::encode`] is a still one), as
/// `sao::Sao` does. The history is dropped by a resize, new settings and
/// [`SaoPass::reset_history`].
///
/// ```no_run
/// # fn frame(device: &wgpu::Device, queue: &wgpu::Queue, depth: &wgpu::TextureView,
/// #          projection: &sao::Projection) -> sao_wgpu::Result<()> {
/// use sao_wgpu::{SaoPass, SaoPassDescriptor};
/// // Once, for the device and the swap-chain size:
/// let mut sao = SaoPass::new(device, queue, SaoPassDescriptor::new(1920, 1080, sao::Settings::pc()))?;
/// // Every frame, after the depth pre-pass:
/// let mut encoder = device.create_command_encoder(&Default::default());
/// let visibility = sao.encode(&mut encoder, depth, projection)?.clone(); // R8Unorm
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
    csz_group: Option<(wgpu::TextureView, DepthBinding, wgpu::BindGroup)>,
    motion_group: Option<(wgpu::TextureView, wgpu::BindGroup)>,
    timestamps: Option<Timestamps>,
    last_uniforms: Option<SaoUniforms>,
    last_half_uniforms: Option<SaoUniforms>,
    last_temporal: Option<TemporalUniforms>,
    history: History,
}

/// The guard band must leave an interior, at full size and (with half resolution, where it
/// is ⌈g/2⌉) at half size: the CPU reference's check and error.
fn check_guard_band(settings: &Settings, width: u32, height: u32) -> Result<()> {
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
    /// Builds the pipelines and the targets for `desc`. `queue` uploads the per-frame
    /// [`SaoUniforms`] and the spiral taps (`Queue::write_buffer`, applied at the next submit).
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue, desc: SaoPassDescriptor) -> Result<SaoPass> {
        let pipelines = SaoPipelines::new(device)?;
        SaoPass::with_pipelines(device, queue, pipelines, desc)
    }

    /// Like [`SaoPass::new`], sharing pipelines built before on the same device.
    pub fn with_pipelines(
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        pipelines: Arc<SaoPipelines>,
        desc: SaoPassDescriptor,
    ) -> Result<SaoPass> {
        desc.settings.validate()?;
        if desc.width == 0 || desc.height == 0 {
            return Err(sao::DepthError::ZeroSize {
                width: desc.width as usize,
                height: desc.height as usize,
            }
            .into());
        }
        check_guard_band(&desc.settings, desc.width, desc.height)?;
        check_device(device, desc.width, desc.height)?;
        let scopes = ErrorScopes::push(device);
        let buffers = Buffers::new(device);
        let layout = Layout::new((desc.width, desc.height), &desc.settings);
        let targets = SaoTargets::new(device, &pipelines, &buffers, layout);
        let timestamps = Timestamps::new(device);
        scopes.pop()?;
        let pass = SaoPass {
            device: device.clone(),
            queue: queue.clone(),
            pipelines,
            settings: desc.settings,
            depth_format: desc.depth_format,
            buffers,
            targets,
            csz_group: None,
            motion_group: None,
            timestamps,
            last_uniforms: None,
            last_half_uniforms: None,
            last_temporal: None,
            history: History::default(),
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
    /// rebuilt; new spiral taps are uploaded when the sample count or turns change, and the
    /// targets are rebuilt when half resolution or temporal accumulation is switched. Settings
    /// that differ from the current ones drop the history (as `sao::Sao::set_settings`).
    pub fn set_settings(&mut self, settings: Settings) -> Result<()> {
        settings.validate()?;
        let size = self.targets.size();
        check_guard_band(&settings, size.0, size.1)?;
        let layout = Layout::new(size, &settings);
        if layout != self.targets.layout {
            self.rebuild_targets(layout)?;
        }
        let taps_changed = settings.samples != self.settings.samples
            || settings.effective_spiral_turns() != self.settings.effective_spiral_turns();
        if settings != self.settings {
            self.history.previous = None;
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

    /// Rebuilds the targets for a new frame size and drops the history; does nothing if the
    /// size is unchanged. The old targets are dropped (wgpu frees them once no submitted work
    /// uses them).
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        if (width, height) == self.targets.size() {
            return Ok(());
        }
        if width == 0 || height == 0 {
            return Err(sao::DepthError::ZeroSize {
                width: width as usize,
                height: height as usize,
            }
            .into());
        }
        check_guard_band(&self.settings, width, height)?;
        check_device(&self.device, width, height)?;
        self.rebuild_targets(Layout::new((width, height), &self.settings))
    }

    fn rebuild_targets(&mut self, layout: Layout) -> Result<()> {
        let scopes = ErrorScopes::push(&self.device);
        let targets = SaoTargets::new(&self.device, &self.pipelines, &self.buffers, layout);
        scopes.pop()?;
        self.targets = targets;
        self.csz_group = None;
        self.history.previous = None;
        self.history.latest = 0;
        Ok(())
    }

    /// The size-dependent textures (for reading intermediates back).
    pub fn targets(&self) -> &SaoTargets {
        &self.targets
    }

    /// The R8Unorm visibility that [`SaoPass::encode`] writes.
    pub fn visibility_view(&self) -> &wgpu::TextureView {
        &self.targets.visibility_view
    }

    /// Temporal accumulation's history after the last recorded frame: an
    /// [`HISTORY_TEXEL_FORMAT`] texture of the frame's size, one [`sao::HistoryTexel`] per
    /// texel (`None` without temporal accumulation). Its contents mean nothing before the
    /// first frame or after a reset until a frame is recorded.
    pub fn history(&self) -> Option<&wgpu::Texture> {
        let history = self.targets.history.as_ref()?;
        Some(&history[self.history.latest].texture)
    }

    /// True when the next frame blends into a history (temporal accumulation is on and no
    /// resize, settings change or reset has dropped it since the last frame).
    pub fn has_history(&self) -> bool {
        self.settings.temporal && self.history.previous.is_some()
    }

    /// Drops temporal accumulation's history: the next frame starts afresh (a camera cut).
    pub fn reset_history(&mut self) {
        self.history.previous = None;
    }

    /// True when each pass records GPU timestamps (the device has `TIMESTAMP_QUERY`).
    pub fn has_timestamps(&self) -> bool {
        self.timestamps.is_some()
    }

    /// The full-size uniforms the last [`SaoPass::encode`] uploaded.
    pub fn last_uniforms(&self) -> Option<&SaoUniforms> {
        self.last_uniforms.as_ref()
    }

    /// The temporal uniforms the last temporal frame uploaded.
    pub fn last_temporal_uniforms(&self) -> Option<&TemporalUniforms> {
        self.last_temporal.as_ref()
    }

    fn depth_binding(&self, depth: &wgpu::TextureView) -> Result<DepthBinding> {
        let texture = depth.texture();
        let binding = match texture.format() {
            wgpu::TextureFormat::Depth32Float => DepthBinding::Depth,
            wgpu::TextureFormat::R32Float => DepthBinding::Float,
            other => {
                return Err(Error::DepthTexture(format!(
                    "format {other:?} is not supported (use Depth32Float or R32Float)"
                )))
            }
        };
        if binding == DepthBinding::Depth && self.depth_format != DepthFormat::Window {
            return Err(Error::DepthTexture(format!(
                "a Depth32Float texture holds window depth, but the pass expects {} depth",
                self.depth_format.name()
            )));
        }
        let (w, h) = self.targets.size();
        if (texture.width(), texture.height()) != (w, h) {
            return Err(Error::DepthTexture(format!(
                "size {}x{} differs from the pass's {w}x{h} (call resize first)",
                texture.width(),
                texture.height()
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

    /// Records CSZ → pyramid (levels 1..=5) → raw obscurance → blur H → blur V into
    /// `encoder`, inside `push_debug_group("sao")` with `sao.<pass>` labels, and returns the
    /// R8Unorm visibility (1 = unoccluded) that the recorded work writes. Half resolution
    /// adds `sao.half_depth` before the pyramid and `sao.upsample` after blur V, temporal
    /// accumulation `sao.temporal` last; with it, each call is one more frame of a still
    /// camera ([`SaoPass::encode_frame`] for a moving one).
    ///
    /// `depth` must be a single-sampled `Depth32Float` or `R32Float` view of the pass's size
    /// with `TEXTURE_BINDING` usage. The [`SaoUniforms`] for `projection` are uploaded with
    /// `Queue::write_buffer`, which takes effect at the next submit: record one SAO frame per
    /// submission. Depth values the CPU reference rejects (window depth outside [0, 1],
    /// negative or infinite linear depth) are treated as background.
    pub fn encode(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        depth: &wgpu::TextureView,
        projection: &Projection,
    ) -> Result<&wgpu::TextureView> {
        self.record(encoder, depth, projection, None)
    }

    /// [`SaoPass::encode`] for one frame of a sequence: with [`Settings::temporal`], the
    /// frame's view matrix reprojects the history of the frames before it (its motion
    /// vectors, if given, replace the reprojected position), its index turns the spiral and
    /// [`SaoFrame::reset`] drops the history first, as `sao::Sao::compute_frame`. Without
    /// temporal accumulation the frame is not used. A non-finite or singular view matrix is
    /// the CPU's [`sao::FrameError`]; an unusable motion texture [`Error::MotionTexture`].
    pub fn encode_frame(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        depth: &wgpu::TextureView,
        projection: &Projection,
        frame: &SaoFrame<'_>,
    ) -> Result<&wgpu::TextureView> {
        self.record(encoder, depth, projection, Some(frame))
    }

    fn record(
        &mut self,
        encoder: &mut wgpu::CommandEncoder,
        depth: &wgpu::TextureView,
        projection: &Projection,
        frame: Option<&SaoFrame<'_>>,
    ) -> Result<&wgpu::TextureView> {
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
        let mut uniforms = SaoUniforms::new(&self.settings, projection, w, h, self.depth_format);
        // Temporal accumulation: this frame's view and number (a still camera without a frame).
        let view = if temporal {
            if frame.is_some_and(|f| f.reset) {
                self.history.previous = None;
            }
            let previous = self.history.previous.map(|(v, _)| v);
            // The CPU's rule for the view and the turn (its motion vectors do not enter it).
            let cpu = frame.map(|f| sao::Frame {
                reset: f.reset,
                ..sao::Frame::new(f.view, f.index)
            });
            let (view, turns) = frame_view(cpu.as_ref(), previous, self.history.frames);
            uniforms.frame_turns = turns;
            Some(view)
        } else {
            None
        };
        if self.last_uniforms != Some(uniforms) {
            self.queue
                .write_buffer(&self.buffers.uniforms, 0, bytemuck::bytes_of(&uniforms));
            self.last_uniforms = Some(uniforms);
        }
        if half {
            let half_u = half_uniforms(&uniforms);
            if self.last_half_uniforms != Some(half_u) {
                self.queue
                    .write_buffer(&self.buffers.half_uniforms, 0, bytemuck::bytes_of(&half_u));
                self.last_half_uniforms = Some(half_u);
            }
        }
        if let Some(view) = view {
            let (previous_view, previous_projection) = self.history.previous.unwrap_or((view, *projection));
            let t = TemporalUniforms::new(
                &self.settings,
                view,
                previous_view,
                &previous_projection,
                w,
                h,
                self.history.previous.is_some(),
                motion.is_some(),
            );
            if self.last_temporal != Some(t) {
                self.queue
                    .write_buffer(&self.buffers.temporal, 0, bytemuck::bytes_of(&t));
                self.last_temporal = Some(t);
            }
        }
        let cached = matches!(&self.csz_group, Some((view, b, _)) if view == depth && *b == binding);
        if !cached {
            let group = self.pipelines.csz.bind_group(
                &self.device,
                binding,
                &self.buffers.uniforms,
                self.targets.csz_target(),
                depth,
            );
            self.csz_group = Some((depth.clone(), binding, group));
        }
        if let Some(m) = motion {
            if !matches!(&self.motion_group, Some((view, _)) if view == m) {
                let group = self.pipelines.temporal.motion_bind_group(&self.device, m);
                self.motion_group = Some((m.clone(), group));
            }
        }
        if let Some(ts) = self.timestamps.as_mut() {
            let mut passes = vec![TimedPass::Csz];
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
        let csz_group = &self.csz_group.as_ref().expect("set above").2;
        let p = &*self.pipelines;
        let t = &self.targets;
        let ts = self.timestamps.as_ref();
        let working = t.working_size;
        let compute = |encoder: &'_ mut wgpu::CommandEncoder, label, pass| {
            encoder
                .begin_compute_pass(&wgpu::ComputePassDescriptor {
                    label: Some(label),
                    timestamp_writes: ts.map(|ts| ts.compute(pass)),
                })
                .forget_lifetime()
        };

        encoder.push_debug_group("sao");
        {
            let mut pass = compute(encoder, "sao.csz", TimedPass::Csz);
            p.csz.record(&mut pass, binding, csz_group, (w, h));
        }
        if let Some(group) = &t.half_depth_group {
            let mut pass = compute(encoder, "sao.half_depth", TimedPass::HalfDepth);
            p.minify.record_half_depth(&mut pass, group, working);
        }
        {
            let mut pass = compute(encoder, "sao.pyramid", TimedPass::Pyramid);
            for (i, group) in t.minify_groups.iter().enumerate() {
                let level = i as u32 + 1;
                let size = ((working.0 >> level).max(1), (working.1 >> level).max(1));
                p.minify.record(&mut pass, group, size);
            }
        }
        {
            let mut pass = compute(encoder, "sao.obscurance", TimedPass::Obscurance);
            p.obscurance.record(
                &mut pass,
                (self.settings.estimator, self.settings.falloff),
                &t.obscurance_group,
                working,
            );
        }
        {
            let mut pass = compute(encoder, "sao.blur_h", TimedPass::BlurH);
            p.blur.record_h(&mut pass, &t.blur_h_group, working);
        }
        let render = |encoder: &'_ mut wgpu::CommandEncoder,
                      label,
                      pass,
                      targets: &[Option<wgpu::RenderPassColorAttachment<'_>>]| {
            encoder
                .begin_render_pass(&wgpu::RenderPassDescriptor {
                    label: Some(label),
                    color_attachments: targets,
                    depth_stencil_attachment: None,
                    timestamp_writes: ts.map(|ts| ts.render(pass)),
                    occlusion_query_set: None,
                    multiview_mask: None,
                })
                .forget_lifetime()
        };
        {
            let mut pass = render(
                encoder,
                "sao.blur_v",
                TimedPass::BlurV,
                &[attachment(t.blur_v_target(), wgpu::Color::WHITE)],
            );
            p.blur.record_v(&mut pass, &t.blur_v_group);
        }
        if let Some(group) = &t.upsample_group {
            let mut pass = render(
                encoder,
                "sao.upsample",
                TimedPass::Upsample,
                &[attachment(t.upsample_target(), wgpu::Color::WHITE)],
            );
            p.upsample.record(&mut pass, group);
        }
        if let (Some(view), Some(groups), Some(history)) = (view, &t.temporal_groups, &t.history) {
            let read = self.history.latest;
            let write = 1 - read;
            let motion_group = match (motion, &self.motion_group) {
                (Some(_), Some((_, group))) => group,
                _ => p.temporal.no_motion(),
            };
            {
                let mut pass = render(
                    encoder,
                    "sao.temporal",
                    TimedPass::Temporal,
                    &[
                        attachment(&t.visibility_view, wgpu::Color::WHITE),
                        attachment(&history[write].view, wgpu::Color::TRANSPARENT),
                    ],
                );
                p.temporal.record(&mut pass, &groups[read], motion_group);
            }
            self.history.latest = write;
            self.history.previous = Some((view, *projection));
            self.history.frames = self.history.frames.wrapping_add(1);
        }
        if let Some(ts) = self.timestamps.as_mut() {
            ts.resolve(encoder);
        }
        encoder.pop_debug_group();
        Ok(&self.targets.visibility_view)
    }

    /// Waits for the last submitted frame and returns its GPU time per pass; `None` without
    /// `TIMESTAMP_QUERY` or before the first frame. Call it after `Queue::submit` and before
    /// recording the next frame (it maps a buffer that the next frame writes).
    pub fn read_timings(&mut self) -> Result<Option<sao::PassTimings>> {
        match self.timestamps.as_mut() {
            Some(ts) => ts.read(&self.device, &self.queue),
            None => Ok(None),
        }
    }
}
