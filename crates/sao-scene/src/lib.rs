//! Scenes, ray-cast depth, ray-traced ground-truth obscurance, image metrics and depth-file
//! formats for `sao`.
//!
//! This crate turns real geometry into what the `sao` crate consumes and says what the
//! obscurance truly is, so every quality claim is a number (DESIGN.md §5). It leaves the
//! algorithm to `sao` and the command line to `sao-cli`.
//!
//! - [`Scene`]: world-space triangles from glTF 2.0 / OBJ ([`Scene::load`]) or built in
//!   code ([`Scene::builtin`], see [`builtin`]); [`shared`] knows the project's test scenes.
//! - [`Camera`]: look-at, vertical fov, near/far, serde JSON; [`Camera::view`] gives the
//!   [`View`] (view matrix, `sao::Projection`, size) everything below takes.
//! - [`Tracer`]: the BVH (`obvhs`). [`render()`]: window depth and true normals by one
//!   primary ray per pixel centre, for any `sao::Projection`.
//! - [`ground_truth::obscurance`]: cosine-weighted hemisphere rays within radius r.
//! - [`metrics`]: MAE, RMSE, bias, SSIM, intensity fit, heat map; [`quality::evaluate`]:
//!   SAO against the truth in one call.
//!
//! Conventions are `sao`'s: metres, view space right-handed looking down −Z, window depth
//! in [0, 1], images row-major with row 0 at the top and pixel centres at +½.
//!
//! ```
//! use sao_scene::{ground_truth::TruthSettings, quality, Scene, Tracer};
//! let (scene, camera) = Scene::builtin();
//! let tracer = Tracer::new(&scene);
//! let view = camera.view(96, 54)?;
//! let truth = TruthSettings { rays: 16, stride: 4, ..TruthSettings::default() };
//! let e = quality::evaluate(&tracer, &view, &sao::Settings::pc(), &truth, None)?;
//! assert!(e.comparison.metrics.mae < 0.5);
//! # Ok::<(), sao_scene::SceneError>(())
//! ```
#![warn(missing_docs)]

pub mod builtin;
pub mod camera;
pub mod depth_input;
pub mod error;
pub mod formats;
pub mod ground_truth;
pub mod metrics;
pub mod quality;
pub mod render;
pub mod scene;
pub mod shared;
pub mod tracer;

pub use camera::{Camera, DepthConvention, View};
pub use error::SceneError;
pub use render::{render, Frame};
pub use scene::{LoadOptions, Scene};
pub use tracer::Tracer;
