//! Depth input: what a depth image holds and how it is checked (DESIGN.md §2).

use crate::error::DepthError;

/// What the values of a [`DepthImage`] mean.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum DepthFormat {
    /// Window depth d ∈ [0, 1] as a depth buffer holds it, standard or reversed as the
    /// [`crate::Projection`] says. The clear value (1, or 0 reversed) is background; NaN or a
    /// value outside [0, 1] is an error.
    #[default]
    Window,
    /// Linear depth −z in metres along the view axis (depth sensors, offline renderers).
    /// 0 or NaN means "no measurement" and is background; negative or infinite values are
    /// errors.
    Linear,
    /// Distance t in metres from the eye along the pixel's ray (for orthographic projections,
    /// from the z = 0 plane, so it equals linear depth). 0 or NaN is background; negative or
    /// infinite values are errors.
    Distance,
}

impl DepthFormat {
    /// Index 0..=2, as the wgpu backend passes it to its shader.
    pub fn index(self) -> u32 {
        self as u32
    }

    /// Lower-case name used in messages.
    pub fn name(self) -> &'static str {
        match self {
            DepthFormat::Window => "window",
            DepthFormat::Linear => "linear",
            DepthFormat::Distance => "distance",
        }
    }
}

/// A borrowed depth image: row-major, row 0 at the top, one f32 per pixel.
#[derive(Debug, Clone, Copy)]
pub struct DepthImage<'a> {
    /// `width · height` values.
    pub data: &'a [f32],
    /// Width in pixels.
    pub width: usize,
    /// Height in pixels.
    pub height: usize,
    /// What the values mean.
    pub format: DepthFormat,
}

/// Sides must be below this: the pyramid packs a pixel's x and y into 16 bits each.
pub const MAX_SIDE: usize = 1 << 16;

impl<'a> DepthImage<'a> {
    /// A depth image, checked for size (values are checked when converted).
    pub fn new(
        data: &'a [f32],
        width: usize,
        height: usize,
        format: DepthFormat,
    ) -> Result<Self, DepthError> {
        let image = DepthImage {
            data,
            width,
            height,
            format,
        };
        image.check_size()?;
        Ok(image)
    }

    /// Checks that the size is non-zero, supported, and matches the buffer.
    pub fn check_size(&self) -> Result<(), DepthError> {
        let (width, height) = (self.width, self.height);
        if width == 0 || height == 0 {
            return Err(DepthError::ZeroSize { width, height });
        }
        if width >= MAX_SIDE || height >= MAX_SIDE {
            return Err(DepthError::TooLarge { width, height });
        }
        let expected = width * height;
        if self.data.len() != expected {
            return Err(DepthError::LengthMismatch {
                width,
                height,
                expected,
                actual: self.data.len(),
            });
        }
        Ok(())
    }
}

/// Checks that a `width × height` image is not empty and that every buffer of `lens` holds
/// one value per pixel: the pre-passes' check of their input and output.
pub(crate) fn check_buffers(width: usize, height: usize, lens: &[usize]) -> Result<(), DepthError> {
    if width == 0 || height == 0 {
        return Err(DepthError::ZeroSize { width, height });
    }
    let expected = width * height;
    match lens.iter().find(|&&len| len != expected) {
        Some(&actual) => Err(DepthError::LengthMismatch {
            width,
            height,
            expected,
            actual,
        }),
        None => Ok(()),
    }
}
