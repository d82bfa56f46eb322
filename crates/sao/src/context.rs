//! The reusable SAO context: owns the scratch images for one frame size and runs the five
//! passes of DESIGN.md §3 in order.

use std::time::{Duration, Instant};

use crate::blur::{blur_f32_with, blur_u8_with, Axis};
use crate::camera::Projection;
use crate::csz;
use crate::depth::DepthImage;
use crate::error::{DepthError, Error, SettingsError};
use crate::isa::Isa;
use crate::obscurance::{raw_obscurance_with, spiral_taps, SpiralTap};
use crate::pyramid::ZPyramid;
use crate::settings::Settings;
use crate::uniforms::SaoUniforms;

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
}

impl PassTimings {
    /// Sum of the passes.
    pub fn total(&self) -> Duration {
        self.csz + self.pyramid + self.obscurance + self.blur_h + self.blur_v
    }
}

/// A reusable SAO context.
///
/// The first [`Sao::compute`] at a size allocates the scratch images (about 14.3 bytes per
/// pixel, 15.7 for the rare sizes where a pyramid level is one texel wide and the pyramid
/// also keeps its source pixels); later frames of the same size allocate nothing. Results are bit-identical for any
/// rayon thread count.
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
            timings: PassTimings::default(),
            isa: Isa::best(),
        })
    }

    /// The settings in force.
    pub fn settings(&self) -> &Settings {
        &self.settings
    }

    /// Replaces the settings (validated first; on error nothing changes).
    pub fn set_settings(&mut self, settings: Settings) -> Result<(), SettingsError> {
        settings.validate()?;
        if settings.samples != self.settings.samples
            || settings.effective_spiral_turns() != self.settings.effective_spiral_turns()
        {
            self.taps = spiral_taps(settings.samples, settings.effective_spiral_turns());
        }
        self.settings = settings;
        Ok(())
    }

    fn resize(&mut self, width: usize, height: usize) {
        if self.size == (width, height) {
            return;
        }
        let n = width * height;
        self.size = (width, height);
        self.pyramid.resize(width, height);
        self.raw_visibility = vec![0; n];
        self.keys = vec![0; n];
        self.blurred_h = vec![0; n];
        self.visibility = vec![0.0; n];
        self.visibility_u8 = vec![0; n];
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
    }

    /// Runs all five passes on `depth` seen through `projection`; returns the visibility
    /// (1 = unoccluded), row-major. Invalid input is an error and leaves no partial result
    /// that the accessors would present as valid.
    pub fn compute(&mut self, depth: &DepthImage<'_>, projection: &Projection) -> Result<&[f32], Error> {
        depth.check_size()?;
        let (w, h) = (depth.width, depth.height);
        let g = self.settings.guard_band as usize;
        if 2 * g >= w || 2 * g >= h {
            return Err(DepthError::GuardBandTooLarge {
                guard_band: self.settings.guard_band,
                width: w,
                height: h,
            }
            .into());
        }
        self.resize(w, h);
        let u = SaoUniforms::new(&self.settings, projection, w as u32, h as u32, depth.format);
        self.uniforms = u;

        let t0 = Instant::now();
        if let Err(e) = csz::reconstruct_with(self.isa, depth, &u, self.pyramid.level0_mut()) {
            self.clear();
            return Err(e.into());
        }
        let t1 = Instant::now();
        self.pyramid.build_with(self.isa);
        let t2 = Instant::now();
        raw_obscurance_with(
            self.isa,
            &u,
            &self.taps,
            &self.pyramid,
            &mut self.raw_visibility,
            &mut self.keys,
        );
        let t3 = Instant::now();
        blur_u8_with(
            self.isa,
            &u,
            &self.raw_visibility,
            &self.keys,
            Axis::Horizontal,
            &mut self.blurred_h,
        );
        let t4 = Instant::now();
        blur_f32_with(
            self.isa,
            &u,
            &self.blurred_h,
            &self.keys,
            Axis::Vertical,
            &mut self.visibility,
            Some(&mut self.visibility_u8),
        );
        let t5 = Instant::now();
        self.timings = PassTimings {
            csz: t1 - t0,
            pyramid: t2 - t1,
            obscurance: t3 - t2,
            blur_h: t4 - t3,
            blur_v: t5 - t4,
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

    /// Final visibility in [0, 1] (after both blurs), row-major.
    pub fn visibility(&self) -> &[f32] {
        &self.visibility
    }

    /// Final visibility as 8-bit unorm, `round(255·v)`: what an R8Unorm target holds.
    pub fn visibility_u8(&self) -> &[u8] {
        &self.visibility_u8
    }

    /// Raw obscurance pass output: 8-bit visibility before the blurs.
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
