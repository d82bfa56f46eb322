//! The frame loop of `sao view`: a [`sao_scene::Scene`] rasterised on the GPU (a depth
//! pre-pass into `Depth32Float`, standard or reversed-Z, with the camera-facing normals beside
//! it), [`sao_wgpu::SaoPass`] on that depth, and a shading pass that composes the result in one
//! of the [`ViewMode`]s: ambient × visibility plus a directional sun, the visibility, the raw
//! visibility before the blur, depth or normals.
//!
//! [`Viewer`] owns all of it: the device-lifetime parts (the mesh, the pipelines, SAO's
//! pipelines) are built once, the size-dependent targets only on [`Viewer::resize`], as
//! wgpu's examples do. It renders into its own texture, which a window blits or a headless
//! run reads back ([`Viewer::read_view`]): the same code path either way.
//!
//! - [`controls`]: orbit and fly camera controls, as plain state.
//! - [`mesh`]: the scene's triangles as a vertex buffer.
//! - [`raster`]: the depth and normal pre-pass (`raster.wgsl`).
//! - [`shade`]: the composing pass and its view modes (`shade.wgsl`).
//! - [`viewer`]: [`Viewer`], the targets and one frame.
//! - [`window`]: the winit window, the blit to its surface and the egui settings panel.

pub mod controls;
pub mod error;
pub mod mesh;
pub mod raster;
pub mod shade;
pub mod viewer;
pub mod window;

pub use controls::{CameraControls, ControlMode};
pub use error::{Error, Result};
pub use shade::ViewMode;
pub use viewer::{FrameTimes, Viewer, VIEW_FORMAT};
pub use window::{run_window, WindowError, WindowOptions, WindowReport};
