//! Typed errors: every rejected input names the value or pixel at fault.

use thiserror::Error;

/// A setting outside its documented range (DESIGN §4).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
#[error("{name} must be {requirement}, got {value}")]
pub struct SettingsError {
    /// The field of [`crate::Settings`] at fault, e.g. `"radius"`.
    pub name: &'static str,
    /// What the field must satisfy, e.g. `"> 0 and finite"`.
    pub requirement: &'static str,
    /// The rejected value as text.
    pub value: String,
}

/// A projection that cannot be used: not perspective or orthographic, or degenerate.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum ProjectionError {
    /// The matrix has a NaN or infinite entry.
    #[error("projection matrix has a non-finite entry at row {row}, column {col}: {value}")]
    NonFinite {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
        /// The entry.
        value: f64,
    },
    /// The matrix is neither a perspective (w = −z) nor an orthographic (w = 1) projection
    /// aligned with the view axes.
    #[error("projection matrix is neither perspective nor orthographic: {reason}")]
    NotPerspectiveOrOrthographic {
        /// Which entry broke the pattern.
        reason: String,
    },
    /// A constructor parameter is out of range.
    #[error("{name} must be {requirement}, got {value}")]
    Parameter {
        /// The parameter at fault, e.g. `"near"`.
        name: &'static str,
        /// What it must satisfy.
        requirement: &'static str,
        /// The rejected value as text.
        value: String,
    },
}

/// A depth image that cannot be processed.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum DepthError {
    /// Width or height is zero.
    #[error("depth image has zero size ({width}x{height})")]
    ZeroSize {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// The sample buffer does not hold width × height values.
    #[error("depth image is {width}x{height} = {expected} pixels but holds {actual} values")]
    LengthMismatch {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
        /// width × height.
        expected: usize,
        /// Length of the buffer.
        actual: usize,
    },
    /// The image is larger than the algorithm's 32-bit pixel coordinates allow (sides below
    /// [`crate::depth::MAX_SIDE`]).
    #[error(
        "depth image {width}x{height} is too large (each side must be below {})",
        crate::depth::MAX_SIDE
    )]
    TooLarge {
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// A window-depth value is NaN or outside [0, 1].
    #[error("window depth at pixel ({x}, {y}) is {value}, outside [0, 1]")]
    WindowDepthOutOfRange {
        /// Column.
        x: usize,
        /// Row (0 at the top).
        y: usize,
        /// The value.
        value: f32,
    },
    /// A linear depth or distance is negative.
    #[error("{format} depth at pixel ({x}, {y}) is negative: {value}")]
    Negative {
        /// "linear" or "distance".
        format: &'static str,
        /// Column.
        x: usize,
        /// Row (0 at the top).
        y: usize,
        /// The value.
        value: f32,
    },
    /// A linear depth or distance is infinite.
    #[error("{format} depth at pixel ({x}, {y}) is infinite")]
    Infinite {
        /// "linear" or "distance".
        format: &'static str,
        /// Column.
        x: usize,
        /// Row (0 at the top).
        y: usize,
    },
    /// The guard band leaves no interior.
    #[error("guard band of {guard_band} px leaves nothing of a {width}x{height} image")]
    GuardBandTooLarge {
        /// The band in pixels.
        guard_band: u32,
        /// Width in pixels.
        width: usize,
        /// Height in pixels.
        height: usize,
    },
    /// A quantisation step ([`crate::quantisation::DepthStep`]) that is not positive and finite.
    #[error("{name} must be > 0 and finite, got {value}")]
    InvalidStep {
        /// Which quantity.
        name: &'static str,
        /// The value given.
        value: f32,
    },
}

/// Any error of this crate.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum Error {
    /// The frame description of temporal accumulation is unusable.
    #[error(transparent)]
    Frame(#[from] FrameError),
    /// Invalid settings.
    #[error(transparent)]
    Settings(#[from] SettingsError),
    /// Unusable projection.
    #[error(transparent)]
    Projection(#[from] ProjectionError),
    /// Unusable depth image.
    #[error(transparent)]
    Depth(#[from] DepthError),
}

/// A [`crate::temporal::Frame`] that temporal accumulation cannot use.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum FrameError {
    /// The view matrix has a NaN or infinite entry.
    #[error("frame view matrix has a non-finite entry at row {row}, column {col}")]
    NonFiniteView {
        /// Row of the entry.
        row: usize,
        /// Column of the entry.
        col: usize,
    },
    /// The view matrix cannot be inverted.
    #[error("frame view matrix is singular (determinant near 0)")]
    SingularView,
    /// The motion vectors are not one per pixel.
    #[error("motion vectors for a {width}x{height} frame must be {width}·{height} pairs, got {actual}")]
    MotionSize {
        /// Frame width.
        width: usize,
        /// Frame height.
        height: usize,
        /// Pairs given.
        actual: usize,
    },
    /// A motion vector is NaN or infinite.
    #[error("motion vector at pixel ({x}, {y}) is not finite")]
    NonFiniteMotion {
        /// Column.
        x: usize,
        /// Row.
        y: usize,
    },
}
