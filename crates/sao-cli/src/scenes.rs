//! Scenes for `demo`, `render`, `compare` and `bench`, from `sao-scene`.

use crate::args::Size;

/// A ray-cast frame of window depth and its projection.
#[derive(Debug, Clone)]
pub struct SceneFrame {
    /// Window depth, row-major.
    pub depth: Vec<f32>,
    /// Width, pixels.
    pub width: usize,
    /// Height, pixels.
    pub height: usize,
    /// The projection the depth was rendered with.
    pub projection: sao::Projection,
}

impl SceneFrame {
    /// The depth as `sao` reads it.
    pub fn depth_image(&self) -> sao::DepthImage<'_> {
        sao::DepthImage {
            data: &self.depth,
            width: self.width,
            height: self.height,
            format: sao::DepthFormat::Window,
        }
    }
}

/// The built-in scene ray-cast at `size`.
pub fn builtin_frame(_size: Size) -> anyhow::Result<SceneFrame> {
    anyhow::bail!("scenes are not available yet: sao-scene does not expose its scene API in this build")
}
