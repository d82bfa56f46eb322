//! Scalable Ambient Obscurance (McGuire, Mara and Luebke, HPG 2012) on the CPU.
//!
//! A depth buffer, a [`Projection`] and a world-space radius go in; a visibility image
//! (1 = unoccluded) comes out, in about the same time whatever the radius. This crate is the
//! reference implementation of DESIGN.md: [`Settings`], camera math and constants live here
//! once, and the wgpu backend (`sao-wgpu`) feeds the same values to its shaders through
//! [`SaoUniforms`] and [`constants`]. Scenes, ray-traced truth and file formats are left to
//! `sao-scene`; the command line to `sao-cli`.
//!
//! Conventions: view space is right-handed with the camera looking down −Z (visible z < 0),
//! metres; window depth is in [0, 1]; images are row-major with row 0 at the top.
//!
//! The four passes of DESIGN §3, each usable alone: [`csz`] (camera-space z), [`pyramid`]
//! (rotated-grid z levels), [`obscurance`] (raw AO and key), [`blur`] (bilateral, run twice:
//! horizontal then vertical). Two options add passes: [`upsample`] (half resolution: the passes at half size,
//! then a depth-aware upsample) and [`temporal`] (accumulation over frames with
//! reprojection, [`Sao::compute_frame`]). [`Sao`] runs them with reusable storage.
//! [`quantisation`] conditions quantised sensor and stereo depth before them. Each pass has a `*_with(isa, …)`
//! form that picks the SIMD kernels: an [`Isa`] can only come from run-time detection, so
//! safe code never runs instructions the CPU lacks.
//!
//! ```
//! use sao::{DepthFormat, DepthImage, Projection, Settings};
//! let (w, h) = (32, 24);
//! let depth = vec![4.0f32; w * h]; // linear depth: a wall 4 m away
//! let projection = Projection::perspective(60f64.to_radians(), 4.0 / 3.0, 0.1, 100.0)?;
//! let image = DepthImage::new(&depth, w, h, DepthFormat::Linear)?;
//! let visibility = sao::compute(&image, &projection, &Settings::pc())?;
//! assert_eq!(visibility.len(), w * h);
//! # Ok::<(), sao::Error>(())
//! ```
#![warn(missing_docs)]
#![deny(unsafe_op_in_unsafe_fn)]

pub mod blur;
mod camera;
pub mod constants;
mod context;
pub mod csz;
pub mod depth;
mod error;
pub mod holes;
mod isa;
mod kernels;
pub mod key;
pub mod obscurance;
mod pixel;
pub mod pyramid;
pub mod quantisation;
mod settings;
pub mod temporal;
pub mod uniforms;
pub mod upsample;

pub use camera::{ClipConstants, ClipDepth, Intrinsics, Projection, ProjectionKind};
pub use context::{compute, PassTimings, Sao};
pub use depth::{DepthFormat, DepthImage};
pub use error::{DepthError, Error, FrameError, ProjectionError, SettingsError};
pub use isa::{Isa, IsaKind};
pub use settings::{Estimator, Falloff, Preset, Settings};
pub use temporal::{Frame, HistoryTexel};
pub use uniforms::SaoUniforms;

/// The README's library example, compiled and run as a doctest.
#[cfg(doctest)]
#[doc = include_str!("../../../README.md")]
struct ReadmeExample;
