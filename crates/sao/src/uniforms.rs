//! Derived per-frame values of SAO, computed once from settings, projection and size
//! (the reference shaders' uniforms). Both the CPU passes and the wgpu shaders read them.

use bytemuck::{Pod, Zeroable};

use crate::camera::{Projection, ProjectionKind};
use crate::constants::{BLUR_EDGE_SCALE, MAX_DISK_RADIUS, TWO_SIGMA};
use crate::depth::DepthFormat;
use crate::settings::{Estimator, Falloff, Settings};

/// Bit of [`SaoUniforms::flags`]: the 2×2 quad filter is on.
pub const FLAG_QUAD_FILTER: u32 = 1;
/// Bit of [`SaoUniforms::flags`]: far taps read the z pyramid.
pub const FLAG_USE_MIP: u32 = 2;
/// Bit of [`SaoUniforms::flags`]: the projection is orthographic.
pub const FLAG_ORTHOGRAPHIC: u32 = 4;

/// Everything a pass needs besides its images, as a `#[repr(C)]` block a GPU can take
/// verbatim (16-byte multiple, 128 bytes).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct SaoUniforms {
    /// Position-reconstruction constants `pi` (DESIGN §3.1).
    pub proj_info: [f32; 4],
    /// Clip constants (c0, c1, c2) and the clear depth (background) in w.
    pub clip_info: [f32; 4],
    /// Image width and height in pixels.
    pub size: [u32; 2],
    /// Guard band in pixels.
    pub guard_band: u32,
    /// `FLAG_*` bits.
    pub flags: u32,
    /// `projScale = H·P[1][1]/2`, pixels per metre at z = −1.
    pub proj_scale: f32,
    /// World-space radius of the tap disk, metres: r, or `horizon_reach·r` for the horizon
    /// estimator.
    pub radius: f32,
    /// r².
    pub radius_sq: f32,
    /// 1/r².
    pub inv_radius_sq: f32,
    /// Bias β, metres.
    pub bias: f32,
    /// Multiplier of the tap sum: `intensity·5/s`, and `/r⁶` for falloff B; the intensity
    /// alone for the horizon estimator.
    pub obscurance_scale: f32,
    /// Camera-space z of key 1 (metres, < 0).
    pub key_far_z: f32,
    /// Taps per pixel s.
    pub samples: u32,
    /// Falloff kernel index (A = 0 … D = 3).
    pub falloff: u32,
    /// Blur taps on each side.
    pub blur_radius: u32,
    /// Pixels between blur taps.
    pub blur_stride: u32,
    /// [`DepthFormat::index`] of the input.
    pub depth_format: u32,
    /// The blur's edge test per step of the 16-bit key: `2000·sharpness/65535`, so that
    /// `2000·sharpness·|Δkey|` is `blur_edge_per_key·|ΔK|` on the integer keys.
    pub blur_edge_per_key: f32,
    /// [`Estimator::index`]: 0 sums falloff terms, 1 integrates horizons.
    pub estimator: u32,
    /// Arms of the horizon estimator's tap star, `2·slices`.
    pub arms: u32,
    /// The horizon falloff `clamp(fade_add − v·v·fade_mul, 0, 1)`: `1/(1 − f²)` for the
    /// falloff start f.
    pub horizon_fade_add: f32,
    /// −fade_mul: `−1/(r²·(1 − f²))`.
    pub horizon_neg_fade_mul: f32,
    /// This frame's turn of the whole spiral as a 32-bit fraction of a turn, added to every
    /// pixel's hash rotation (wrapping): `frame·FRAME_ROTATION_TURNS` with temporal
    /// accumulation, 0 otherwise (the paper's fixed pattern).
    pub frame_turns: u32,
    /// Zero: rounds the struct up to WGSL's 16-byte uniform size. (The sharpness and the
    /// spiral turns are not here: the blur reads [`SaoUniforms::blur_edge_per_key`], and the
    /// turns reach the passes through the spiral taps.)
    pub _pad: [u32; 2],
}

const _: () = assert!(std::mem::size_of::<SaoUniforms>() == 128);
const _: () = assert!(std::mem::size_of::<SaoUniforms>().is_multiple_of(16));
const _: () = assert!(std::mem::align_of::<SaoUniforms>() == 4);

impl SaoUniforms {
    /// Derives the block for validated `settings`, `projection`, a `width`×`height` image and
    /// its depth format. Derived values are computed in f64 and rounded once.
    pub fn new(
        settings: &Settings,
        projection: &Projection,
        width: u32,
        height: u32,
        format: DepthFormat,
    ) -> SaoUniforms {
        let clip = projection.clip_constants();
        let r = settings.radius as f64;
        let horizon = settings.estimator == Estimator::Horizon;
        let mut scale = settings.intensity as f64 * TWO_SIGMA as f64 / settings.samples as f64;
        if settings.falloff == Falloff::B {
            scale /= r.powi(6);
        }
        if horizon {
            scale = settings.intensity as f64;
        }
        let f = settings.horizon_falloff as f64;
        let fade = 1.0 / (1.0 - f * f);
        let mut flags = 0;
        if settings.quad_filter {
            flags |= FLAG_QUAD_FILTER;
        }
        if settings.use_mip {
            flags |= FLAG_USE_MIP;
        }
        if projection.kind() == ProjectionKind::Orthographic {
            flags |= FLAG_ORTHOGRAPHIC;
        }
        SaoUniforms {
            proj_info: projection.position_constants(width, height).to_array(),
            clip_info: [
                clip.c0 as f32,
                clip.c1 as f32,
                clip.c2 as f32,
                projection.clear_depth(),
            ],
            size: [width, height],
            guard_band: settings.guard_band,
            flags,
            proj_scale: projection.proj_scale(height) as f32,
            radius: if horizon {
                (r * settings.horizon_reach as f64) as f32
            } else {
                settings.radius
            },
            radius_sq: (r * r) as f32,
            inv_radius_sq: (1.0 / (r * r)) as f32,
            bias: settings.bias,
            obscurance_scale: scale as f32,
            key_far_z: settings.key_far_z,
            samples: settings.samples,
            falloff: settings.falloff.index(),
            blur_radius: settings.blur_radius,
            blur_stride: settings.blur_stride,
            depth_format: format.index(),
            blur_edge_per_key: (BLUR_EDGE_SCALE as f64 * settings.sharpness as f64 / 65535.0) as f32,
            estimator: settings.estimator.index(),
            arms: if horizon { 2 * settings.slices } else { 0 },
            horizon_fade_add: fade as f32,
            horizon_neg_fade_mul: (-fade / (r * r)) as f32,
            frame_turns: 0,
            _pad: [0; 2],
        }
    }

    /// Width in pixels.
    pub fn width(&self) -> usize {
        self.size[0] as usize
    }

    /// Height in pixels.
    pub fn height(&self) -> usize {
        self.size[1] as usize
    }

    /// True for the horizon estimator.
    pub fn is_horizon(&self) -> bool {
        self.estimator == Estimator::Horizon.index()
    }

    /// True for an orthographic projection.
    pub fn is_orthographic(&self) -> bool {
        self.flags & FLAG_ORTHOGRAPHIC != 0
    }

    /// View-space position of screen point (sx, sy) at camera-space z: a pixel's C.
    ///
    /// Not fused: C's fine derivatives give the normal, and where they are nearly parallel
    /// (a pixel between much nearer neighbours) the normal is rounding noise; a GPU that
    /// does not fuse (Mesa's lavapipe) then still sees the same bits.
    #[inline(always)]
    pub fn position(&self, sx: f32, sy: f32, z: f32) -> [f32; 3] {
        let pi = self.proj_info;
        let x = sx * pi[0] + pi[2];
        let y = sy * pi[1] + pi[3];
        if self.is_orthographic() {
            [x, y, z]
        } else {
            [z * x, z * y, z]
        }
    }

    /// `v = Q − C` for the tap Q at screen point (sx, sy) and camera-space z, in fused
    /// multiply-adds: `(sx·projInfo.x + projInfo.z)·z − C.x` as two (orthographic: one and
    /// an exact subtraction), likewise y. v feeds only continuous terms of the estimator,
    /// so a GPU that rounds differently moves a visibility by at most a step.
    #[inline(always)]
    pub fn tap_vector(&self, sx: f32, sy: f32, z: f32, c: [f32; 3]) -> [f32; 3] {
        let pi = self.proj_info;
        let (x, y) = (sx.mul_add(pi[0], pi[2]), sy.mul_add(pi[1], pi[3]));
        let scale = if self.is_orthographic() { 1.0 } else { z };
        [x.mul_add(scale, -c[0]), y.mul_add(scale, -c[1]), z - c[2]]
    }

    /// Screen radius in pixels of the world radius at camera-space z (`ssDiskRadius`), at most
    /// [`MAX_DISK_RADIUS`] (a point closer than that to the eye reads clamped texels with
    /// any larger disk, and the bound keeps tap offsets finite and exact in i32).
    #[inline(always)]
    pub fn disk_radius(&self, z: f32) -> f32 {
        let disk = if self.is_orthographic() {
            self.proj_scale * self.radius
        } else {
            -self.proj_scale * self.radius / z
        };
        disk.min(MAX_DISK_RADIUS)
    }
}
