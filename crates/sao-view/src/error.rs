//! What can go wrong in the viewer's frame loop.

/// A viewer error: the GPU side (from `sao-wgpu`), SAO's settings, or the scene.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The GPU, its device or a pass failed (`sao-wgpu`'s error names which).
    #[error(transparent)]
    Gpu(#[from] sao_wgpu::Error),
    /// The SAO settings are invalid.
    #[error("invalid SAO settings: {0}")]
    Settings(sao::SettingsError),
    /// The scene has nothing to draw.
    #[error("the scene has no triangles")]
    EmptyScene,
    /// A view of another size than the viewer's.
    #[error("the view is {got_w}x{got_h} but the viewer renders {want_w}x{want_h}; resize first")]
    SizeMismatch {
        /// The view's size.
        got_w: u32,
        /// The view's height.
        got_h: u32,
        /// The viewer's width.
        want_w: u32,
        /// The viewer's height.
        want_h: u32,
    },
}

/// `Result` with the viewer's [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

// The settings error is part of the message, not a `source()` as well (a chain printed whole
// says it once).
impl From<sao::SettingsError> for Error {
    fn from(e: sao::SettingsError) -> Self {
        Error::Settings(e)
    }
}
