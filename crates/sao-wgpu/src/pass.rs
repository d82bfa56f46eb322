//! [`SaoPass`], the pass an engine on wgpu drops into its frame; [`SaoPipelines`], what lives
//! as long as the device; [`SaoTargets`], what depends on the frame size.

use std::mem::size_of;
use std::sync::Arc;

use sao::constants::{MAX_MIP_LEVEL, WORKGROUP_SIZE};
use sao::obscurance::{spiral_taps, SpiralTap};
use sao::{DepthFormat, Projection, SaoUniforms, Settings};

use crate::error::{Error, ErrorScopes, Result};
use crate::passes::blur::{BlurPass, VISIBILITY_FORMAT};
use crate::passes::csz::{CszPass, DepthBinding};
use crate::passes::minify::MinifyPass;
use crate::passes::obscurance::{ObscurancePass, TAPS_BYTES};
use crate::timestamps::Timestamps;

/// Format of the AO + key intermediates: R = visibility, G/B = key hi/lo bytes, A = 1.
pub const AO_KEY_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::Rgba8Unorm;
/// Format of the z pyramid (camera-space z in metres, levels as mips).
pub const Z_FORMAT: wgpu::TextureFormat = wgpu::TextureFormat::R32Float;
/// Format of the visibility [`SaoPass::encode`] returns (1 = unoccluded).
pub const OUTPUT_FORMAT: wgpu::TextureFormat = VISIBILITY_FORMAT;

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
/// layouts and pipelines of all five passes (two CSZ variants, one obscurance pipeline per
/// falloff kernel). Built once, shared by every [`SaoPass`] on the device through an `Arc`.
#[derive(Debug)]
pub struct SaoPipelines {
    pub(crate) csz: CszPass,
    pub(crate) minify: MinifyPass,
    pub(crate) obscurance: ObscurancePass,
    pub(crate) blur: BlurPass,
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
        };
        scopes.pop()?;
        Ok(Arc::new(pipelines))
    }
}

/// The size-dependent resources of a [`SaoPass`]: the z pyramid (one R32Float texture, the
/// levels as mips), the two RGBA8 AO + key intermediates, the R8Unorm visibility and the
/// bind groups that tie them together. Rebuilt only when the size changes.
#[derive(Debug)]
pub struct SaoTargets {
    size: (u32, u32),
    pyramid: wgpu::Texture,
    pyramid_view: wgpu::TextureView,
    level_views: Vec<wgpu::TextureView>,
    raw: wgpu::Texture,
    raw_view: wgpu::TextureView,
    blurred: wgpu::Texture,
    blurred_view: wgpu::TextureView,
    visibility: wgpu::Texture,
    visibility_view: wgpu::TextureView,
    minify_groups: Vec<wgpu::BindGroup>,
    obscurance_group: wgpu::BindGroup,
    blur_h_group: wgpu::BindGroup,
    blur_v_group: wgpu::BindGroup,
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
        uniforms: &wgpu::Buffer,
        taps: &wgpu::Buffer,
        (width, height): (u32, u32),
    ) -> SaoTargets {
        let texture = |label, format, mips, usage| {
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
        use wgpu::TextureUsages as U;
        let intermediate = U::STORAGE_BINDING | U::TEXTURE_BINDING | U::COPY_SRC;
        let mips = pyramid_mips(width, height);
        let pyramid = texture("sao.z_pyramid", Z_FORMAT, mips, intermediate);
        let raw = texture("sao.ao_key.raw", AO_KEY_FORMAT, 1, intermediate);
        let blurred = texture("sao.ao_key.blurred_h", AO_KEY_FORMAT, 1, intermediate);
        let visibility = texture(
            "sao.visibility",
            VISIBILITY_FORMAT,
            1,
            U::RENDER_ATTACHMENT | U::TEXTURE_BINDING | U::COPY_SRC,
        );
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
        let minify_groups = level_views
            .windows(2)
            .map(|pair| pipelines.minify.bind_group(device, &pair[0], &pair[1]))
            .collect();
        let obscurance_group =
            pipelines
                .obscurance
                .bind_group(device, uniforms, taps, &pyramid_view, &raw_view);
        let blur_h_group = pipelines
            .blur
            .h_bind_group(device, uniforms, &raw_view, &blurred_view);
        let blur_v_group = pipelines.blur.v_bind_group(device, uniforms, &blurred_view);
        SaoTargets {
            size: (width, height),
            pyramid,
            pyramid_view,
            level_views,
            raw,
            raw_view,
            blurred,
            blurred_view,
            visibility,
            visibility_view,
            minify_groups,
            obscurance_group,
            blur_h_group,
            blur_v_group,
        }
    }

    /// `(width, height)` in pixels.
    pub fn size(&self) -> (u32, u32) {
        self.size
    }

    /// The z pyramid: R32Float, level i of DESIGN §3.2 in mip i. It has
    /// `min(MAX_MIP_LEVEL + 1, 1 + ⌊log2(max(w, h))⌋)` mips; missing higher levels equal the
    /// last (1×1) one.
    pub fn pyramid(&self) -> &wgpu::Texture {
        &self.pyramid
    }

    /// View of all pyramid levels (what the obscurance pass reads).
    pub fn pyramid_view(&self) -> &wgpu::TextureView {
        &self.pyramid_view
    }

    /// Raw obscurance output (RGBA8: R = visibility, G/B = key hi/lo, A = 1).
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

    /// Bytes of GPU memory the targets occupy (about 13.3 per pixel).
    pub fn bytes(&self) -> u64 {
        let (w, h) = (self.size.0 as u64, self.size.1 as u64);
        let mut pyramid = 0;
        for level in 0..self.level_views.len() as u32 {
            pyramid += 4 * (w >> level).max(1) * (h >> level).max(1);
        }
        pyramid + w * h * (4 + 4 + 1)
    }

    /// View of the raw obscurance output.
    pub fn raw_ao_key_view(&self) -> &wgpu::TextureView {
        &self.raw_view
    }

    /// View of the horizontally blurred AO + key.
    pub fn blurred_ao_key_view(&self) -> &wgpu::TextureView {
        &self.blurred_view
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

/// The SAO pass for one device, frame size and settings.
///
/// Pipelines are made once ([`SaoPipelines`]), the size-dependent [`SaoTargets`] only in
/// [`SaoPass::new`] and on a real [`SaoPass::resize`]; [`SaoPass::encode`] allocates nothing
/// (the CSZ bind group is cached for the last depth view seen).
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
    uniforms: wgpu::Buffer,
    taps: wgpu::Buffer,
    targets: SaoTargets,
    csz_group: Option<(wgpu::TextureView, DepthBinding, wgpu::BindGroup)>,
    timestamps: Option<Timestamps>,
    last_uniforms: Option<SaoUniforms>,
}

fn check_guard_band(settings: &Settings, width: u32, height: u32) -> Result<()> {
    let g = settings.guard_band as u64;
    if 2 * g >= width as u64 || 2 * g >= height as u64 {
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
        check_guard_band(&desc.settings, desc.width, desc.height)?;
        check_device(device, desc.width, desc.height)?;
        if desc.width == 0 || desc.height == 0 {
            return Err(sao::DepthError::ZeroSize {
                width: desc.width as usize,
                height: desc.height as usize,
            }
            .into());
        }
        let scopes = ErrorScopes::push(device);
        let uniforms = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sao.uniforms"),
            size: size_of::<SaoUniforms>() as u64,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let taps = device.create_buffer(&wgpu::BufferDescriptor {
            label: Some("sao.spiral_taps"),
            size: TAPS_BYTES,
            usage: wgpu::BufferUsages::UNIFORM | wgpu::BufferUsages::COPY_DST,
            mapped_at_creation: false,
        });
        let targets = SaoTargets::new(device, &pipelines, &uniforms, &taps, (desc.width, desc.height));
        let timestamps = Timestamps::new(device);
        scopes.pop()?;
        let pass = SaoPass {
            device: device.clone(),
            queue: queue.clone(),
            pipelines,
            settings: desc.settings,
            depth_format: desc.depth_format,
            uniforms,
            taps,
            targets,
            csz_group: None,
            timestamps,
            last_uniforms: None,
        };
        pass.write_taps();
        Ok(pass)
    }

    fn write_taps(&self) {
        let s = &self.settings;
        let taps: Vec<SpiralTap> = spiral_taps(s.samples, s.effective_spiral_turns());
        self.queue
            .write_buffer(&self.taps, 0, bytemuck::cast_slice(&taps));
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
    /// rebuilt and nothing is allocated; new spiral taps are uploaded when the sample count or
    /// turns change.
    pub fn set_settings(&mut self, settings: Settings) -> Result<()> {
        settings.validate()?;
        let (w, h) = self.targets.size;
        check_guard_band(&settings, w, h)?;
        let taps_changed = settings.samples != self.settings.samples
            || settings.effective_spiral_turns() != self.settings.effective_spiral_turns();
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
        self.targets.size
    }

    /// Rebuilds the targets for a new frame size; does nothing if the size is unchanged. The
    /// old targets are dropped (wgpu frees them once no submitted work uses them).
    pub fn resize(&mut self, width: u32, height: u32) -> Result<()> {
        if (width, height) == self.targets.size {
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
        let scopes = ErrorScopes::push(&self.device);
        let targets = SaoTargets::new(
            &self.device,
            &self.pipelines,
            &self.uniforms,
            &self.taps,
            (width, height),
        );
        scopes.pop()?;
        self.targets = targets;
        self.csz_group = None;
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

    /// True when each pass records GPU timestamps (the device has `TIMESTAMP_QUERY`).
    pub fn has_timestamps(&self) -> bool {
        self.timestamps.is_some()
    }

    /// The uniforms the last [`SaoPass::encode`] uploaded.
    pub fn last_uniforms(&self) -> Option<&SaoUniforms> {
        self.last_uniforms.as_ref()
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
        let (w, h) = self.targets.size;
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

    /// Records CSZ → pyramid (levels 1..=5) → raw obscurance → blur H → blur V into
    /// `encoder`, inside `push_debug_group("sao")` with `sao.<pass>` labels, and returns the
    /// R8Unorm visibility (1 = unoccluded) that the recorded work writes.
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
        let binding = self.depth_binding(depth)?;
        let (w, h) = self.targets.size;
        let uniforms = SaoUniforms::new(&self.settings, projection, w, h, self.depth_format);
        if self.last_uniforms != Some(uniforms) {
            self.queue
                .write_buffer(&self.uniforms, 0, bytemuck::bytes_of(&uniforms));
            self.last_uniforms = Some(uniforms);
        }
        let cached = matches!(&self.csz_group, Some((view, b, _)) if view == depth && *b == binding);
        if !cached {
            let group = self.pipelines.csz.bind_group(
                &self.device,
                binding,
                &self.uniforms,
                &self.targets.level_views[0],
                depth,
            );
            self.csz_group = Some((depth.clone(), binding, group));
        }
        let csz_group = &self.csz_group.as_ref().expect("set above").2;
        let p = &*self.pipelines;
        let t = &self.targets;
        let ts = self.timestamps.as_ref();

        encoder.push_debug_group("sao");
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("sao.csz"),
                timestamp_writes: ts.map(|ts| ts.compute(0)),
            });
            p.csz.record(&mut pass, binding, csz_group, t.size);
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("sao.pyramid"),
                timestamp_writes: ts.map(|ts| ts.compute(1)),
            });
            for (i, group) in t.minify_groups.iter().enumerate() {
                let level = i as u32 + 1;
                p.minify
                    .record(&mut pass, group, ((w >> level).max(1), (h >> level).max(1)));
            }
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("sao.obscurance"),
                timestamp_writes: ts.map(|ts| ts.compute(2)),
            });
            p.obscurance.record(
                &mut pass,
                (self.settings.estimator, self.settings.falloff),
                &t.obscurance_group,
                t.size,
            );
        }
        {
            let mut pass = encoder.begin_compute_pass(&wgpu::ComputePassDescriptor {
                label: Some("sao.blur_h"),
                timestamp_writes: ts.map(|ts| ts.compute(3)),
            });
            p.blur.record_h(&mut pass, &t.blur_h_group, t.size);
        }
        {
            let mut pass = encoder.begin_render_pass(&wgpu::RenderPassDescriptor {
                label: Some("sao.blur_v"),
                color_attachments: &[Some(wgpu::RenderPassColorAttachment {
                    view: &t.visibility_view,
                    depth_slice: None,
                    resolve_target: None,
                    ops: wgpu::Operations {
                        load: wgpu::LoadOp::Clear(wgpu::Color::WHITE),
                        store: wgpu::StoreOp::Store,
                    },
                })],
                depth_stencil_attachment: None,
                timestamp_writes: ts.map(|ts| ts.render(4)),
                occlusion_query_set: None,
                multiview_mask: None,
            });
            p.blur.record_v(&mut pass, &t.blur_v_group);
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
