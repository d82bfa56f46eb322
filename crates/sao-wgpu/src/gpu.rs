//! [`GpuSao`], the one-call API for tools (the `sao` command line's `--backend gpu`): it
//! owns an instance, adapter and device, uploads a CPU depth image, runs [`SaoPass`] and reads
//! the visibility back, with per-pass GPU times.

use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use sao::constants::Z_LEVELS;
use sao::{DepthImage, HistoryTexel, PassTimings, Projection, SaoUniforms, Settings};

use crate::error::{Error, ErrorScopes, Result};
use crate::pass::{SaoFrame, SaoPass, SaoPassDescriptor, SaoPipelines, Z_FORMAT};
use crate::readback::Readback;

/// Errors the device reported outside any error scope, and whether it was lost.
#[derive(Debug, Default)]
struct Health {
    uncaptured: Mutex<Option<Error>>,
    lost: Mutex<Option<String>>,
}

impl Health {
    fn check(&self) -> Result<()> {
        if let Some(reason) = self.lost.lock().unwrap_or_else(|e| e.into_inner()).clone() {
            return Err(Error::DeviceLost(reason));
        }
        if let Some(e) = self.uncaptured.lock().unwrap_or_else(|e| e.into_inner()).take() {
            return Err(e);
        }
        Ok(())
    }
}

#[derive(Debug)]
struct Frame {
    pass: SaoPass,
    upload: wgpu::Texture,
    /// Motion vectors of [`GpuSao::compute_frame`] (Rg32Float), made at the first frame of a
    /// size that has them.
    motion: Option<(wgpu::Texture, wgpu::TextureView)>,
}

/// One level of the z pyramid read back from the GPU.
#[derive(Debug, Clone, PartialEq)]
pub struct ZLevel {
    /// Width in texels.
    pub width: usize,
    /// Height in texels.
    pub height: usize,
    /// Camera-space z in metres, row-major (`sao::constants::BACKGROUND_Z` for background).
    pub z: Vec<f32>,
}

/// The intermediates of one GPU frame, laid out as `sao::Sao`'s accessors lay out the CPU's.
/// The pyramid, raw visibility, keys and horizontal blur have the working size (half the
/// frame, rounded up, with half resolution; `sao::Sao::working_size`).
#[derive(Debug, Clone, PartialEq)]
pub struct Intermediates {
    /// Levels 0..=MAX_MIP_LEVEL of the z pyramid (level 0 is the CSZ output, or with half
    /// resolution its half-size subsample); as `sao::Sao::pyramid().level(i)`.
    pub pyramid: Vec<ZLevel>,
    /// The full-size camera-space z of CSZ; as `sao::Sao::z()`.
    pub z: ZLevel,
    /// Raw obscurance, 8-bit visibility before the blurs; as `sao::Sao::raw_visibility()`.
    pub raw_visibility: Vec<u8>,
    /// Packed 16-bit keys (65535 for background and guard band); as `sao::Sao::keys()`.
    pub keys: Vec<u16>,
    /// 8-bit visibility after the horizontal blur; as `sao::Sao::blurred_h()`.
    pub blurred_h: Vec<u8>,
    /// Half resolution's 8-bit visibility after both blurs, before the upsample (empty at
    /// full resolution); as `sao::Sao::half_visibility_u8()`.
    pub half_visibility: Vec<u8>,
    /// Temporal accumulation's history after the frame (empty without it); as
    /// `sao::Sao::history()`.
    pub history: Vec<HistoryTexel>,
}

/// What [`GpuSao::compute`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct GpuFrame {
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// Final visibility as 8-bit unorm, `round(255·v)`, row-major (1 = 255 = unoccluded):
    /// the R8Unorm texture's bytes; as `sao::Sao::visibility_u8()`.
    pub visibility: Vec<u8>,
    /// GPU time per pass from timestamp queries; `None` where the adapter lacks
    /// `TIMESTAMP_QUERY`.
    pub timings: Option<PassTimings>,
    /// Intermediates, when asked for with [`GpuSao::compute_with_intermediates`].
    pub intermediates: Option<Intermediates>,
    /// Wall-clock time from submitting the frame to the device finishing it and its
    /// readback copies. On software adapters (lavapipe) this, not [`GpuFrame::timings`], is
    /// the time to quote: lavapipe's timestamps do not bracket its compute work.
    pub submit_to_done: Duration,
}

impl GpuFrame {
    /// The visibility as f32 in [0, 1] (`v / 255`).
    pub fn visibility_f32(&self) -> Vec<f32> {
        self.visibility
            .iter()
            .map(|&v| sao::key::unpack_visibility(v))
            .collect()
    }
}

/// SAO on a GPU in one call per frame, for tools and tests.
///
/// ```no_run
/// use sao::{DepthFormat, DepthImage, Projection, Settings};
/// let mut gpu = sao_wgpu::GpuSao::new()?; // logs the adapter at info level
/// let depth = vec![0.5f32; 640 * 360];
/// let image = DepthImage::new(&depth, 640, 360, DepthFormat::Window)?;
/// let projection = Projection::perspective(1.0, 640.0 / 360.0, 0.1, 100.0)?;
/// let frame = gpu.compute(&image, &projection, &Settings::pc())?;
/// assert_eq!(frame.visibility.len(), 640 * 360); // u8, 255 = unoccluded
/// if let Some(t) = frame.timings {
///     println!("GPU: {:?} total, obscurance {:?}", t.total(), t.obscurance);
/// }
/// # Ok::<(), sao_wgpu::Error>(())
/// ```
///
/// The context keeps the [`SaoPass`] and the upload texture of the last size, so frames of
/// the same size allocate only their readback buffers. Errors are the CPU reference's for bad
/// input (same messages, same first pixel), and typed [`Error`]s for the device.
#[derive(Debug)]
pub struct GpuSao {
    device: wgpu::Device,
    queue: wgpu::Queue,
    info: wgpu::AdapterInfo,
    pipelines: Arc<SaoPipelines>,
    health: Arc<Health>,
    frame: Option<Frame>,
}

impl GpuSao {
    /// Creates an instance (backends from `WGPU_BACKEND`, e.g. `vulkan`, through
    /// `InstanceDescriptor::with_env`), takes the high-performance adapter, logs
    /// `adapter.get_info()` at info level, and creates a device with the adapter's limits and
    /// `TIMESTAMP_QUERY` where it has it. [`Error::NoAdapter`] when there is no adapter.
    pub fn new() -> Result<GpuSao> {
        let instance = wgpu::Instance::new(wgpu::InstanceDescriptor::new_without_display_handle_from_env());
        let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
            power_preference: wgpu::PowerPreference::HighPerformance,
            ..Default::default()
        }))?;
        let info = adapter.get_info();
        log::info!("{}", describe_adapter(&info));
        let downlevel = adapter.get_downlevel_capabilities();
        if !downlevel.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS) {
            return Err(Error::Unsupported {
                limit: "DownlevelFlags::COMPUTE_SHADERS",
                required: "compute shaders".into(),
                available: format!("{:?} without compute shaders", info.backend),
            });
        }
        // Timestamps for `sao bench`; Depth32FloatStencil8 and the pipeline cache so that
        // SaoPass's depth-stencil input and cached compiles can be tested where the adapter
        // has them.
        let wanted = wgpu::Features::TIMESTAMP_QUERY
            | wgpu::Features::DEPTH32FLOAT_STENCIL8
            | wgpu::Features::PIPELINE_CACHE;
        let features = adapter.features() & wanted;
        let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
            label: Some("sao"),
            required_features: features,
            required_limits: adapter.limits(),
            ..Default::default()
        }))?;
        GpuSao::from_device(device, queue, info)
    }

    /// Wraps an existing device (e.g. an engine's). Builds the pipelines, and installs an
    /// uncaptured-error handler and a device-lost callback that turn those events into
    /// [`Error`]s returned by the next call.
    pub fn from_device(device: wgpu::Device, queue: wgpu::Queue, info: wgpu::AdapterInfo) -> Result<GpuSao> {
        let health = Arc::new(Health::default());
        let h = Arc::clone(&health);
        device.on_uncaptured_error(Arc::new(move |e: wgpu::Error| {
            log::error!("sao-wgpu: uncaptured device error: {e}");
            let mut slot = h.uncaptured.lock().unwrap_or_else(|e| e.into_inner());
            slot.get_or_insert(Error::from(e));
        }));
        let h = Arc::clone(&health);
        device.set_device_lost_callback(move |reason, message| {
            if reason != wgpu::DeviceLostReason::Destroyed {
                log::error!("sao-wgpu: device lost ({reason:?}): {message}");
            }
            *h.lost.lock().unwrap_or_else(|e| e.into_inner()) = Some(format!("{reason:?}: {message}"));
        });
        let pipelines = SaoPipelines::new(&device)?;
        Ok(GpuSao {
            device,
            queue,
            info,
            pipelines,
            health,
            frame: None,
        })
    }

    /// The GPU for a test, shared by the tests of one binary: a [`GpuSao::share`] of one
    /// context made once, or `None` (after printing that the test is skipped) when there is
    /// no adapter. With `SAO_REQUIRE_GPU=1` a missing adapter panics instead, and so, always,
    /// does an adapter that SAO cannot start on: only a missing GPU is a skip.
    pub fn for_test() -> Option<GpuSao> {
        static BASE: OnceLock<Option<GpuSao>> = OnceLock::new();
        let base = BASE.get_or_init(|| match GpuSao::new() {
            Ok(g) => {
                eprintln!("{}", g.describe_adapter());
                Some(g)
            }
            Err(e @ Error::NoAdapter(_)) => {
                if std::env::var("SAO_REQUIRE_GPU").as_deref() == Ok("1") {
                    panic!("SAO_REQUIRE_GPU=1 but no GPU adapter: {e}");
                }
                None
            }
            Err(e) => panic!("a GPU adapter exists but SAO could not start on it: {e}"),
        });
        match base {
            Some(g) => Some(g.share()),
            None => {
                eprintln!("skipped: no GPU adapter (set SAO_REQUIRE_GPU=1 to fail instead)");
                None
            }
        }
    }

    /// A second context on the same device and pipelines, with its own frame storage (for
    /// one context per thread; building pipelines again would be slow).
    pub fn share(&self) -> GpuSao {
        GpuSao {
            device: self.device.clone(),
            queue: self.queue.clone(),
            info: self.info.clone(),
            pipelines: Arc::clone(&self.pipelines),
            health: Arc::clone(&self.health),
            frame: None,
        }
    }

    /// The adapter in use (name, backend, driver).
    pub fn adapter_info(&self) -> &wgpu::AdapterInfo {
        &self.info
    }

    /// One line naming the adapter, backend and driver, as [`GpuSao::new`] logs it.
    pub fn describe_adapter(&self) -> String {
        describe_adapter(&self.info)
    }

    /// The device.
    pub fn device(&self) -> &wgpu::Device {
        &self.device
    }

    /// The queue.
    pub fn queue(&self) -> &wgpu::Queue {
        &self.queue
    }

    /// The shared pipelines.
    pub fn pipelines(&self) -> &Arc<SaoPipelines> {
        &self.pipelines
    }

    /// True when frames report per-pass GPU times.
    pub fn has_timestamps(&self) -> bool {
        self.device.features().contains(wgpu::Features::TIMESTAMP_QUERY)
    }

    /// Runs SAO on `depth` seen through `projection`: uploads the depth as R32Float, records
    /// the passes, reads the 8-bit visibility back, and the per-pass GPU times where the
    /// adapter has timestamps. Input is validated as the CPU reference validates it
    /// (settings, size, guard band, every depth value), with the same errors.
    ///
    /// With [`Settings::temporal`] each call is one more frame of a still camera, blended
    /// into the history of the calls before it, as `sao::Sao::compute`
    /// ([`GpuSao::compute_frame`] for a moving one). A new size or new settings drop the
    /// history.
    pub fn compute(
        &mut self,
        depth: &DepthImage<'_>,
        projection: &Projection,
        settings: &Settings,
    ) -> Result<GpuFrame> {
        self.run(depth, projection, settings, None, false)
    }

    /// [`GpuSao::compute`] for one frame of a sequence, as `sao::Sao::compute_frame`: with
    /// temporal accumulation, the frame's view matrix (and motion vectors, uploaded as
    /// Rg32Float) reprojects the history, its index turns the spiral, and `reset` drops the
    /// history first. Bad frames are the CPU's [`sao::FrameError`]s.
    pub fn compute_frame(
        &mut self,
        depth: &DepthImage<'_>,
        projection: &Projection,
        settings: &Settings,
        frame: &sao::Frame<'_>,
    ) -> Result<GpuFrame> {
        self.run(depth, projection, settings, Some(frame), false)
    }

    /// [`GpuSao::compute`], also reading back every intermediate (for parity tests and
    /// debugging; slower).
    pub fn compute_with_intermediates(
        &mut self,
        depth: &DepthImage<'_>,
        projection: &Projection,
        settings: &Settings,
    ) -> Result<GpuFrame> {
        self.run(depth, projection, settings, None, true)
    }

    /// [`GpuSao::compute_frame`], also reading back every intermediate.
    pub fn compute_frame_with_intermediates(
        &mut self,
        depth: &DepthImage<'_>,
        projection: &Projection,
        settings: &Settings,
        frame: &sao::Frame<'_>,
    ) -> Result<GpuFrame> {
        self.run(depth, projection, settings, Some(frame), true)
    }

    fn run(
        &mut self,
        depth: &DepthImage<'_>,
        projection: &Projection,
        settings: &Settings,
        frame: Option<&sao::Frame<'_>>,
        intermediates: bool,
    ) -> Result<GpuFrame> {
        self.health.check()?;
        settings.validate()?;
        depth.check_size()?;
        let (w, h) = (depth.width, depth.height);
        validate_depth(depth, projection, settings)?;
        if settings.temporal {
            if let Some(f) = frame {
                f.validate(w, h)?;
            }
        }
        let scopes = ErrorScopes::push(&self.device);
        let result = self.run_scoped(depth, projection, settings, frame, intermediates);
        let scoped = scopes.pop();
        self.health.check()?;
        scoped?;
        let (visibility, timings, inter, submit_to_done) = result?;
        debug_assert_eq!(visibility.len(), w * h);
        Ok(GpuFrame {
            width: w,
            height: h,
            visibility,
            timings,
            intermediates: inter,
            submit_to_done,
        })
    }

    /// The pass and upload texture for `depth`'s size and `settings`. The pass lives on
    /// across sizes (resized, which drops the history, as `sao::Sao` does), so a still
    /// camera's frame count continues as the CPU's.
    fn ensure_frame(
        &mut self,
        depth: &DepthImage<'_>,
        settings: &Settings,
        motion: bool,
    ) -> Result<&mut Frame> {
        let size = (depth.width as u32, depth.height as u32);
        let texture = |device: &wgpu::Device, label, format| {
            let t = device.create_texture(&wgpu::TextureDescriptor {
                label: Some(label),
                size: wgpu::Extent3d {
                    width: size.0,
                    height: size.1,
                    depth_or_array_layers: 1,
                },
                mip_level_count: 1,
                sample_count: 1,
                dimension: wgpu::TextureDimension::D2,
                format,
                usage: wgpu::TextureUsages::TEXTURE_BINDING | wgpu::TextureUsages::COPY_DST,
                view_formats: &[],
            });
            let view = t.create_view(&Default::default());
            (t, view)
        };
        match self.frame.as_mut() {
            Some(frame) => {
                if frame.pass.size() != size {
                    // Settings first: the guard band must suit the new size.
                    frame.upload = texture(&self.device, "sao.depth_upload", Z_FORMAT).0;
                    frame.motion = None;
                    let mut fits = *frame.pass.settings();
                    fits.guard_band = 0;
                    frame.pass.set_settings(fits)?;
                    frame.pass.resize(size.0, size.1)?;
                }
                frame.pass.set_settings(*settings)?;
                frame.pass.set_depth_format(depth.format);
            }
            None => {
                let mut desc = SaoPassDescriptor::new(size.0, size.1, *settings);
                desc.depth_format = depth.format;
                desc.timestamps = self.has_timestamps();
                let pass =
                    SaoPass::with_pipelines(&self.device, &self.queue, Arc::clone(&self.pipelines), desc)?;
                let (upload, _) = texture(&self.device, "sao.depth_upload", Z_FORMAT);
                self.frame = Some(Frame {
                    pass,
                    upload,
                    motion: None,
                });
            }
        }
        let frame = self.frame.as_mut().expect("set above");
        if motion && frame.motion.is_none() {
            frame.motion = Some(texture(
                &self.device,
                "sao.motion_upload",
                wgpu::TextureFormat::Rg32Float,
            ));
        }
        Ok(frame)
    }

    #[allow(clippy::type_complexity)]
    fn run_scoped(
        &mut self,
        depth: &DepthImage<'_>,
        projection: &Projection,
        settings: &Settings,
        frame: Option<&sao::Frame<'_>>,
        intermediates: bool,
    ) -> Result<(Vec<u8>, Option<PassTimings>, Option<Intermediates>, Duration)> {
        let device = self.device.clone();
        let queue = self.queue.clone();
        let motion = frame.and_then(|f| f.motion).filter(|_| settings.temporal);
        let gpu_frame = self.ensure_frame(depth, settings, motion.is_some())?;
        let (w, h) = (depth.width as u32, depth.height as u32);
        let upload = |texture: &wgpu::Texture, bytes: &[u8], texel: u32| {
            queue.write_texture(
                texture.as_image_copy(),
                bytes,
                wgpu::TexelCopyBufferLayout {
                    offset: 0,
                    bytes_per_row: Some(texel * w),
                    rows_per_image: Some(h),
                },
                texture.size(),
            );
        };
        upload(&gpu_frame.upload, bytemuck::cast_slice(depth.data), 4);
        let mut encoder =
            device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("sao") });
        match frame {
            Some(f) => {
                let motion_view = match (motion, &gpu_frame.motion) {
                    (Some(m), Some((texture, view))) => {
                        upload(texture, bytemuck::cast_slice(m), 8);
                        Some(view)
                    }
                    _ => None,
                };
                let f = SaoFrame {
                    view: f.view,
                    index: f.index,
                    motion: motion_view,
                    reset: f.reset,
                };
                gpu_frame
                    .pass
                    .encode_frame(&mut encoder, &gpu_frame.upload, projection, &f)?;
            }
            None => {
                gpu_frame
                    .pass
                    .encode(&mut encoder, &gpu_frame.upload, projection)?;
            }
        }
        let mut readback = Readback::new();
        let pass = &gpu_frame.pass;
        let targets = pass.targets();
        let vis = readback.copy(&device, &mut encoder, targets.visibility(), 0)?;
        let mut extra = None;
        if intermediates {
            let mips = targets.pyramid().mip_level_count();
            let levels: Vec<usize> = (0..Z_LEVELS as u32)
                .map(|i| readback.copy(&device, &mut encoder, targets.pyramid(), i.min(mips - 1)))
                .collect::<Result<_>>()?;
            let z = readback.copy(&device, &mut encoder, targets.z(), 0)?;
            let raw = readback.copy(&device, &mut encoder, targets.raw_ao_key(), 0)?;
            let blurred = readback.copy(&device, &mut encoder, targets.blurred_ao_key(), 0)?;
            let half = targets
                .half_visibility()
                .map(|t| readback.copy(&device, &mut encoder, t, 0))
                .transpose()?;
            let history = pass
                .history()
                .map(|t| readback.copy(&device, &mut encoder, t, 0))
                .transpose()?;
            extra = Some((levels, z, raw, blurred, half, history));
        }
        let (ww, wh) = targets.working_size();
        let submitted = Instant::now();
        queue.submit([encoder.finish()]);
        let mut bytes = readback.finish(&device)?;
        let submit_to_done = submitted.elapsed();
        let timings = gpu_frame.pass.read_timings()?;
        let visibility = std::mem::take(&mut bytes[vis]);
        let inter = extra.map(|(levels, z, raw, blurred, half, history)| {
            let pyramid = levels
                .iter()
                .enumerate()
                .map(|(i, &index)| ZLevel {
                    width: (ww >> i).max(1) as usize,
                    height: (wh >> i).max(1) as usize,
                    z: bytemuck::pod_collect_to_vec(&bytes[index]),
                })
                .collect();
            let raw = &bytes[raw];
            Intermediates {
                pyramid,
                z: ZLevel {
                    width: w as usize,
                    height: h as usize,
                    z: bytemuck::pod_collect_to_vec(&bytes[z]),
                },
                raw_visibility: raw.chunks_exact(4).map(|t| t[0]).collect(),
                keys: raw
                    .chunks_exact(4)
                    .map(|t| u16::from_be_bytes([t[1], t[2]]))
                    .collect(),
                blurred_h: bytes[blurred].chunks_exact(4).map(|t| t[0]).collect(),
                half_visibility: half.map_or_else(Vec::new, |i| std::mem::take(&mut bytes[i])),
                history: history.map_or_else(Vec::new, |i| bytemuck::pod_collect_to_vec(&bytes[i])),
            }
        });
        Ok((visibility, timings, inter, submit_to_done))
    }
}

/// Checks every depth value as the CPU's CSZ pass does, returning its error for the first bad
/// pixel in row-major order.
fn validate_depth(depth: &DepthImage<'_>, projection: &Projection, settings: &Settings) -> Result<()> {
    let u = SaoUniforms::new(
        settings,
        projection,
        depth.width as u32,
        depth.height as u32,
        depth.format,
    );
    for (y, row) in depth.data.chunks_exact(depth.width).enumerate() {
        for (x, &v) in row.iter().enumerate() {
            sao::csz::csz_value(&u, depth.format, v, x, y)?;
        }
    }
    Ok(())
}

/// "adapter NAME (BACKEND, DEVICE_TYPE, driver DRIVER INFO)".
pub fn describe_adapter(info: &wgpu::AdapterInfo) -> String {
    format!(
        "sao-wgpu adapter: {} ({:?}, {:?}, driver {} {})",
        info.name, info.backend, info.device_type, info.driver, info.driver_info
    )
}
