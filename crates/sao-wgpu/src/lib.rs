//! Scalable Ambient Obscurance (McGuire, Mara and Luebke, HPG 2012) as WGSL passes
//! on wgpu, for engines that render with wgpu, equal pixel for pixel (within 8-bit rounding)
//! to the CPU reference in the `sao` crate.
//!
//! Settings, constants, camera math and the per-frame [`sao::SaoUniforms`] come from `sao`;
//! the shaders get them through a generated WGSL prelude ([`prelude`]) and a verbatim
//! uniform upload, so nothing is declared twice. Scenes and file formats are left to
//! `sao-scene`, the command line to `sao-cli`.
//!
//! Two ways in:
//! - **Engines:** [`SaoPass`]. Create it once for a device, a size and [`sao::Settings`]
//!   ([`SaoPassDescriptor`]: how many views a submit holds, timestamps, a pipeline cache);
//!   each frame call [`SaoPass::encode`] (or [`SaoPass::encode_view`] per view) with your
//!   command encoder, your depth texture (any depth format's depth aspect, or `R32Float`
//!   holding window depth, linear depth or ray distance; a layer or mip through
//!   [`SaoDepth`]) and the [`sao::Projection`]; bind the returned R8Unorm view where you
//!   light, and multiply ambient light by it. Nothing blocks: pipelines compile on first use,
//!   errors are checked up front, [`SaoPass::read_timings`] polls. `examples/wgpu_frame.rs`
//!   is one headless frame; the viewer (`sao-view`) is the frame loop with resizes.
//! - **Tools** (`sao ao --backend gpu`, `sao bench`): [`GpuSao`]. `GpuSao::new()?` finds an
//!   adapter (honouring `WGPU_BACKEND`), and [`GpuSao::compute`] takes a
//!   [`sao::DepthImage`] and returns a [`GpuFrame`]: the 8-bit visibility, per-pass GPU
//!   times ([`sao::PassTimings`], as the CPU path reports) and optionally every
//!   intermediate.
//!
//! The four passes (DESIGN.md §3), each a module with its `.wgsl` beside it: CSZ
//! (camera-space z, a full-screen triangle into the pyramid's level 0), minify (pyramid
//! levels 1..=5, compute), obscurance (a full-screen triangle, one fragment per pixel: the
//! normal and the quad filter take the CPU's 2×2 quad differences from fine derivatives),
//! blur H and blur V (full-screen triangles, into the RGBA8 intermediate and the R8Unorm
//! target). The RGBA8 intermediates hold
//! R = visibility, G/B = key hi/lo bytes. Two settings add passes, as on the CPU:
//! [`sao::Settings::half_resolution`] (a half-size point subsample of the z before the
//! pyramid, which with the obscurance and blurs then runs at half size, and a depth-aware
//! upsample after) and [`sao::Settings::temporal`] (a last pass that blends each frame into a
//! reprojected rg32uint history: [`SaoPass::encode_frame`] with a [`SaoFrame`]). Conventions
//! are `sao`'s: view space looks down −Z, window depth in [0, 1], row 0 at the top.
//!
//! Device errors (validation, out of memory, device lost) and missing capabilities
//! ([`Error::Unsupported`], naming the limit) are typed [`Error`]s, never panics.
#![warn(missing_docs)]
#![deny(unsafe_code)]

mod error;
mod gpu;
mod pass;
mod passes;
pub mod prelude;
mod readback;
mod timestamps;

pub use error::{Error, Result};
pub use gpu::{describe_adapter, GpuFrame, GpuSao, Intermediates, ZLevel};
pub use pass::{
    check_device, SaoDepth, SaoFrame, SaoPass, SaoPassDescriptor, SaoPipelines, SaoTargets, AO_KEY_FORMAT,
    HISTORY_TEXEL_FORMAT, OUTPUT_FORMAT, Z_FORMAT,
};
pub use readback::{read_texture, Readback};
