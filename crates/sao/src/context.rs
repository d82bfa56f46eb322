//! The reusable SAO context: owns the scratch images for one frame size and runs the five
//! passes of DESIGN.md §3 in order.

use std::time::{Duration, Instant};

use glam::DMat4;

use crate::blur::{blur_f32_with, blur_u8_with, Axis};
use crate::camera::Projection;
use crate::csz;
use crate::depth::{DepthFormat, DepthImage};
use crate::error::{DepthError, Error, SettingsError};
use crate::isa::Isa;
use crate::obscurance::{raw_obscurance_with, spiral_taps, SpiralTap};
use crate::pyramid::ZPyramid;
use crate::quantisation::{condition_checked, ConditionScratch, DepthStep};
use crate::settings::Settings;
use crate::temporal::{accumulate_with, frame_view, Frame, HistoryTexel, TemporalUniforms};
use crate::uniforms::SaoUniforms;
use crate::upsample::{half_depth, half_size, half_uniforms, upsample_with};

/// Wall-clock time of each pass of the last [`Sao::compute`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PassTimings {
    /// Pass 1, camera-space z.
    pub csz: Duration,
    /// Pass 2, levels 1..=5 of the pyramid.
    pub pyramid: Duration,
    /// Pass 3, raw obscurance.
    pub obscurance: Duration,
    /// Pass 4, horizontal blur.
    pub blur_h: Duration,
    /// Pass 5, vertical blur (and the 8-bit copy).
    pub blur_v: Duration,
    /// Half resolution's half-size depth and upsample (zero at full resolution).
    pub upsample: Duration,
    /// Temporal accumulation (zero without it).
    pub temporal: Duration,
    /// Conditioning of quantised depth before pass 1 ([`Settings::depth_step`]; zero
    /// without it).
    pub condition: Duration,
}

impl PassTimings {
    /// Sum of the passes.
    pub fn total(&self) -> Duration {
        self.csz
            + self.pyramid
            + self.obscurance
            + self.blur_h
            + self.blur_v
            + self.upsample
            + self.temporal
            + self.condition
    }
}

/// Temporal accumulation's state between frames.
#[derive(Debug, Clone, Default)]
struct History {
    texels: Vec<HistoryTexel>,
    next: Vec<HistoryTexel>,
    /// The view and projection of the frame in `texels`; `None` before the first frame and
    /// after a reset.
    previous: Option<(DMat4, Projection)>,
    /// Frames since the context was made: the still camera's frame number.
    frames: u32,
}

/// A reusable SAO context.
///
/// The first [`Sao::compute`] at a size allocates the scratch images (about 14.3 bytes per
/// pixel, 15.7 for the rare sizes where a pyramid level is one texel wide and the pyramid
/// also keeps its source pixels; half resolution needs about 12.6, temporal accumulation 16
/// more); later frames of the same size allocate nothing. Results are bit-identical for any
/// rayon thread count.
///
/// With [`Settings::temporal`] the context keeps a history: [`Sao::compute_frame`] takes each
/// frame's view matrix to reproject it, and [`Sao::compute`] treats the frames as a still
/// camera. A resize, a change of settings or [`Frame::reset`] drops the history.
///
/// ```
/// use sao::{DepthFormat, DepthImage, Projection, Sao, Settings};
/// let depth = vec![0.5f32; 64 * 48]; // a plane facing the camera
/// let projection = Projection::perspective(1.0, 64.0 / 48.0, 0.1, 100.0)?;
/// let mut sao = Sao::new(Settings::pc())?;
/// let visibility = sao.compute(&DepthImage::new(&depth, 64, 48, DepthFormat::Window)?, &projection)?;
/// assert!(visibility.iter().all(|&v| v > 0.99));
/// # Ok::<(), sao::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Sao {
    settings: Settings,
    taps: Vec<SpiralTap>,
    uniforms: SaoUniforms,
    size: (usize, usize),
    pyramid: ZPyramid,
    raw_visibility: Vec<u8>,
    keys: Vec<u16>,
    blurred_h: Vec<u8>,
    visibility: Vec<f32>,
    visibility_u8: Vec<u8>,
    /// Half resolution: the full-size z, and the half-size blur's f32 and 8-bit output.
    full_z: Vec<f32>,
    /// The conditioned depth of [`Settings::depth_step`], and its passes' images.
    conditioned: Vec<f32>,
    condition_scratch: ConditionScratch,
    half_visibility: Vec<f32>,
    half_visibility_u8: Vec<u8>,
    history: History,
    temporal_uniforms: TemporalUniforms,
    /// (width, height, half resolution, temporal) the storage was made for.
    layout: (usize, usize, bool, bool),
    timings: PassTimings,
    isa: Isa,
}

impl Sao {
    /// A context with validated `settings`; storage comes with the first frame.
    pub fn new(settings: Settings) -> Result<Sao, SettingsError> {
        settings.validate()?;
        Ok(Sao {
            settings,
            taps: spiral_taps(settings.samples, settings.effective_spiral_turns()),
            uniforms: bytemuck::Zeroable::zeroed(),
            size: (0, 0),
            pyramid: ZPyramid::new(),
            raw_visibility: Vec::new(),
            keys: Vec::new(),
            blurred_h: Vec::new(),
            visibility: Vec::new(),
            visibility_u8: Vec::new(),
            full_z: Vec::new(),
            conditioned: Vec::new(),
            condition_scratch: ConditionScratch::default(),
            half_visibility: Vec::new(),
            half_visibility_u8: Vec::new(),
            history: History::default(),
            temporal_uniforms: bytemuck::Zeroable::zeroed(),
            layout: (0, 0, false, false),
            timings: PassTimings::default(),
            isa: Isa::best(),
        })
    }

    /// The settings in force.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Replaces the settings (validated first; on error nothing changes). New settings drop
    /// temporal accumulation's history.
    pub fn set_settings(&mut self, settings: Settings) -> Result<(), SettingsError> {
        settings.validate()?;
        if settings.samples != self.settings.samples
            || settings.effective_spiral_turns() != self.settings.effective_spiral_turns()
        {
            self.taps = spiral_taps(settings.samples, settings.effective_spiral_turns());
        }
        if settings != self.settings {
            self.history.previous = None;
        }
        self.settings = settings;
        Ok(())
    }

    /// Makes the storage for a `width`×`height` frame with the current settings (nothing when
    /// it is already there); a new size drops the history.
    fn resize(&mut self, width: usize, height: usize) {
        let (half, temporal) = (self.settings.half_resolution, self.settings.temporal);
        let layout = (width, height, half, temporal);
        if self.layout == layout {
            return;
        }
        if self.size != (width, height) {
            self.history.previous = None;
        }
        let n = width * height;
        let (ww, wh) = if half {
            half_size(width, height)
        } else {
            (width, height)
        };
        let wn = ww * wh;
        self.layout = layout;
        self.size = (width, height);
        self.pyramid.resize(ww, wh);
        self.raw_visibility.resize(wn, 0);
        self.keys.resize(wn, 0);
        self.blurred_h.resize(wn, 0);
        self.visibility.resize(n, 0.0);
        self.visibility_u8.resize(n, 0);
        let (hn, fz) = if half { (wn, n) } else { (0, 0) };
        self.full_z.resize(fz, 0.0);
        self.half_visibility.resize(hn, 0.0);
        self.half_visibility_u8.resize(hn, 0);
        let tn = if temporal { n } else { 0 };
        if self.history.texels.len() != tn {
            self.history.texels = vec![HistoryTexel::default(); tn];
            self.history.next = vec![HistoryTexel::default(); tn];
            self.history.previous = None;
        }
    }

    /// Zeroes every scratch image (no allocation): after a failed frame none of them holds a
    /// partial result that could pass for one.
    fn clear(&mut self) {
        self.pyramid.clear();
        self.raw_visibility.fill(0);
        self.keys.fill(0);
        self.blurred_h.fill(0);
        self.visibility.fill(0.0);
        self.visibility_u8.fill(0);
        self.full_z.fill(0.0);
        self.half_visibility.fill(0.0);
        self.half_visibility_u8.fill(0);
    }

    /// Runs all five passes on `depth` seen through `projection`; returns the visibility
    /// (1 = unoccluded), row-major. Invalid input is an error and leaves no partial result
    /// that the accessors would present as valid.
    ///
    /// With [`Settings::temporal`] each call is one more frame of a still camera
    /// ([`Sao::compute_frame`] for a moving one).
    pub fn compute(&mut self, depth: &DepthImage<'_>, projection: &Projection) -> Result<&[f32], Error> {
        self.run(depth, projection, None)
    }

    /// [`Sao::compute`] for one frame of a sequence: with [`Settings::temporal`], the frame's
    /// view matrix reprojects the history of the frames before it (see [`crate::temporal`]),
    /// its index turns the spiral and [`Frame::reset`] drops the history first. Without
    /// temporal accumulation the frame is not used.
    pub fn compute_frame(
        &mut self,
        depth: &DepthImage<'_>,
        projection: &Projection,
        frame: &Frame<'_>,
    ) -> Result<&[f32], Error> {
        self.run(depth, projection, Some(frame))
    }

    /// Conditions quantised depth first ([`Settings::depth_step`]), then the passes.
    fn run(
        &mut self,
        depth: &DepthImage<'_>,
        projection: &Projection,
        frame: Option<&Frame<'_>>,
    ) -> Result<&[f32], Error> {
        let step = self.settings.depth_step;
        if step == DepthStep::None || depth.format == DepthFormat::Window {
            return self.run_passes(depth, projection, frame);
        }
        depth.check_size()?;
        let t = Instant::now();
        let mut conditioned = std::mem::take(&mut self.conditioned);
        conditioned.resize(depth.data.len(), 0.0);
        condition_checked(
            self.isa,
            depth.data,
            depth.width,
            &step,
            &mut self.condition_scratch,
            &mut conditioned,
        );
        let condition = t.elapsed();
        let image = DepthImage {
            data: &conditioned,
            ..*depth
        };
        let result = self.run_passes(&image, projection, frame).map(|_| ());
        self.conditioned = conditioned;
        result?;
        self.timings.condition = condition;
        Ok(&self.visibility)
    }

    fn run_passes(
        &mut self,
        depth: &DepthImage<'_>,
        projection: &Projection,
        frame: Option<&Frame<'_>>,
    ) -> Result<&[f32], Error> {
        depth.check_size()?;
        let (w, h) = (depth.width, depth.height);
        let g = self.settings.guard_band as usize;
        let (half, temporal) = (self.settings.half_resolution, self.settings.temporal);
        let (ww, wh) = if half { half_size(w, h) } else { (w, h) };
        let gw = if half { g.div_ceil(2) } else { g };
        if 2 * g >= w || 2 * g >= h || 2 * gw >= ww || 2 * gw >= wh {
            return Err(DepthError::GuardBandTooLarge {
                guard_band: self.settings.guard_band,
                width: w,
                height: h,
            }
            .into());
        }
        if temporal {
            if let Some(f) = frame {
                f.validate(w, h)?;
            }
        }
        self.resize(w, h);
        let mut u = SaoUniforms::new(&self.settings, projection, w as u32, h as u32, depth.format);
        // Temporal accumulation: this frame's view and number (a still camera without a frame).
        let view = if temporal {
            if frame.is_some_and(|f| f.reset) {
                self.history.previous = None;
            }
            let previous = self.history.previous.map(|(v, _)| v);
            let (view, turns) = frame_view(frame, previous, self.history.frames);
            u.frame_turns = turns;
            Some(view)
        } else {
            None
        };
        self.uniforms = u;
        let uw = if half { half_uniforms(&u) } else { u };

        let t0 = Instant::now();
        let z_out = if half {
            &mut self.full_z[..]
        } else {
            self.pyramid.level0_mut()
        };
        if let Err(e) = csz::reconstruct_with(self.isa, depth, &u, z_out) {
            self.clear();
            return Err(e.into());
        }
        let t1 = Instant::now();
        if half {
            half_depth(&self.full_z, w, self.pyramid.level0_mut());
        }
        let t_half = Instant::now();
        self.pyramid.build_with(self.isa);
        let t2 = Instant::now();
        raw_obscurance_with(
            self.isa,
            &uw,
            &self.taps,
            &self.pyramid,
            &mut self.raw_visibility,
            &mut self.keys,
        );
        let t3 = Instant::now();
        blur_u8_with(
            self.isa,
            &uw,
            &self.raw_visibility,
            &self.keys,
            Axis::Horizontal,
            &mut self.blurred_h,
        );
        let t4 = Instant::now();
        let (out, out_u8) = if half {
            (&mut self.half_visibility, &mut self.half_visibility_u8)
        } else {
            (&mut self.visibility, &mut self.visibility_u8)
        };
        if temporal && !half {
            // The accumulation reads the 8-bit result and writes the f32 one itself.
            blur_u8_with(self.isa, &uw, &self.blurred_h, &self.keys, Axis::Vertical, out_u8);
        } else {
            blur_f32_with(
                self.isa,
                &uw,
                &self.blurred_h,
                &self.keys,
                Axis::Vertical,
                out,
                Some(out_u8),
            );
        }
        let t5 = Instant::now();
        if half {
            upsample_with(
                self.isa,
                &u,
                &self.half_visibility_u8,
                &self.keys,
                &self.full_z,
                &mut self.visibility,
                &mut self.visibility_u8,
            );
        }
        let t6 = Instant::now();
        if let Some(view) = view {
            let history = &mut self.history;
            let (previous_view, previous_projection) = history.previous.unwrap_or((view, *projection));
            let motion = frame.and_then(|f| f.motion);
            let t = TemporalUniforms::new(
                &self.settings,
                (view, projection),
                previous_view,
                &previous_projection,
                w as u32,
                h as u32,
                history.previous.is_some(),
                motion.is_some(),
            );
            let z = if half {
                &self.full_z[..]
            } else {
                self.pyramid.level(0)
            };
            accumulate_with(
                self.isa,
                &u,
                &t,
                z,
                motion,
                &history.texels,
                &mut self.visibility,
                &mut self.visibility_u8,
                &mut history.next,
            );
            std::mem::swap(&mut history.texels, &mut history.next);
            history.previous = Some((view, *projection));
            history.frames = history.frames.wrapping_add(1);
            self.temporal_uniforms = t;
        }
        let t7 = Instant::now();
        self.timings = PassTimings {
            csz: t1 - t0,
            pyramid: t2 - t_half,
            obscurance: t3 - t2,
            blur_h: t4 - t3,
            blur_v: t5 - t4,
            upsample: if half {
                (t_half - t1) + (t6 - t5)
            } else {
                Duration::ZERO
            },
            temporal: if temporal { t7 - t6 } else { Duration::ZERO },
            condition: Duration::ZERO,
        };
        Ok(&self.visibility)
    }

    /// The instruction set the passes run with ([`Isa::best`] unless set).
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Chooses the instruction set; every choice gives the same bits. An [`Isa`] exists only
    /// for kernels this CPU runs, so there is nothing to refuse here: [`Isa::new`] is where
    /// an unavailable kind is turned away.
    pub fn set_isa(&mut self, isa: Isa) {
        self.isa = isa;
    }

    /// `(width, height)` of the last frame.
    pub fn size(&self) -> (usize, usize) {
        self.size
    }

    /// `(width, height)` the obscurance and blur passes ran at: the frame's, or half of it
    /// (rounded up) with [`Settings::half_resolution`]. [`Sao::raw_visibility`],
    /// [`Sao::keys`], [`Sao::blurred_h`] and [`Sao::pyramid`] have this size.
    pub fn working_size(&self) -> (usize, usize) {
        if self.layout.2 {
            half_size(self.size.0, self.size.1)
        } else {
            self.size
        }
    }

    /// Full-size camera-space z of the last frame (the pyramid's level 0, or its own image
    /// with half resolution).
    pub fn z(&self) -> &[f32] {
        if self.layout.2 {
            &self.full_z
        } else {
            self.pyramid.level(0)
        }
    }

    /// Half resolution's 8-bit visibility after both blurs, before the upsample (empty at full
    /// resolution).
    pub fn half_visibility_u8(&self) -> &[u8] {
        &self.half_visibility_u8
    }

    /// Temporal accumulation's history after the last frame (empty without it).
    pub fn history(&self) -> &[HistoryTexel] {
        &self.history.texels
    }

    /// Temporal accumulation's uniforms of the last frame.
    pub fn temporal_uniforms(&self) -> &TemporalUniforms {
        &self.temporal_uniforms
    }

    /// Drops temporal accumulation's history: the next frame starts afresh (a camera cut).
    pub fn reset_history(&mut self) {
        self.history.previous = None;
    }

    /// Final visibility in [0, 1] (after both blurs, the upsample and the accumulation),
    /// row-major.
    pub fn visibility(&self) -> &[f32] {
        &self.visibility
    }

    /// Final visibility as 8-bit unorm, `round(255·v)`: what an R8Unorm target holds.
    pub fn visibility_u8(&self) -> &[u8] {
        &self.visibility_u8
    }

    /// Raw obscurance pass output: 8-bit visibility before the blurs ([`Sao::working_size`]).
    pub fn raw_visibility(&self) -> &[u8] {
        &self.raw_visibility
    }

    /// Packed 16-bit keys (65535 for background and guard band).
    pub fn keys(&self) -> &[u16] {
        &self.keys
    }

    /// 8-bit visibility after the horizontal blur.
    pub fn blurred_h(&self) -> &[u8] {
        &self.blurred_h
    }

    /// The z pyramid (level 0 is the CSZ output).
    pub fn pyramid(&self) -> &ZPyramid {
        &self.pyramid
    }

    /// The derived constants of the last frame.
    pub fn uniforms(&self) -> &SaoUniforms {
        &self.uniforms
    }

    /// The spiral taps in use.
    pub fn taps(&self) -> &[SpiralTap] {
        &self.taps
    }

    /// Per-pass wall-clock times of the last frame.
    pub fn timings(&self) -> PassTimings {
        self.timings
    }

    /// Bytes of scratch storage held.
    pub fn scratch_bytes(&self) -> usize {
        self.pyramid.bytes()
            + self.raw_visibility.capacity()
            + self.keys.capacity() * 2
            + self.blurred_h.capacity()
            + self.visibility.capacity() * 4
            + self.visibility_u8.capacity()
            + self.full_z.capacity() * 4
            + self.conditioned.capacity() * 4
            + self.condition_scratch.bytes()
            + self.half_visibility.capacity() * 4
            + self.half_visibility_u8.capacity()
            + (self.history.texels.capacity() + self.history.next.capacity()) * 8
    }
}

/// One-shot convenience: a fresh context, one frame, the visibility image.
pub fn compute(
    depth: &DepthImage<'_>,
    projection: &Projection,
    settings: &Settings,
) -> Result<Vec<f32>, Error> {
    let mut sao = Sao::new(*settings)?;
    Ok(sao.compute(depth, projection)?.to_vec())
}
