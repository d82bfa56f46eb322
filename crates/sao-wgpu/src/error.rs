//! Typed errors of the wgpu backend: device errors (validation, out of memory, internal,
//! device lost) and missing capabilities become values, never panics.

use thiserror::Error;

/// Any error of `sao-wgpu`.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum Error {
    /// No adapter could be found (no GPU, no driver, or `WGPU_BACKEND` ruled them out).
    #[error("no wgpu adapter found: {0}")]
    NoAdapter(wgpu::RequestAdapterError),
    /// The adapter refused to create a device.
    #[error("could not create a wgpu device: {0}")]
    RequestDevice(wgpu::RequestDeviceError),
    /// The device lacks a capability SAO needs; `limit` names it.
    #[error("{limit} is {available}, SAO needs {required}")]
    Unsupported {
        /// The limit, feature or capability, e.g. `"max_texture_dimension_2d"`.
        limit: &'static str,
        /// What SAO needs.
        required: String,
        /// What the device offers.
        available: String,
    },
    /// The depth texture given to [`crate::SaoPass::encode`] cannot be used.
    #[error("depth texture: {0}")]
    DepthTexture(String),
    /// A field of [`crate::SaoPassDescriptor`] is out of range; `field` names it.
    #[error("SaoPassDescriptor::{field} {message}")]
    Descriptor {
        /// The field, e.g. `"views"`.
        field: &'static str,
        /// What is wrong, with the value given.
        message: String,
    },
    /// [`crate::SaoPass::encode_view`] was given a view the pass does not have.
    #[error("view {view} does not exist: the pass has {views} (SaoPassDescriptor::views)")]
    View {
        /// The view asked for.
        view: u32,
        /// The pass's view count.
        views: u32,
    },
    /// The motion-vector texture given to [`crate::SaoPass::encode_frame`] cannot be used.
    #[error("motion texture: {0}")]
    MotionTexture(String),
    /// Invalid settings, projection or depth image (the same errors as the CPU reference).
    #[error(transparent)]
    Sao(#[from] sao::Error),
    /// wgpu reported a validation error (a bug in this crate or in how it was called).
    #[error("wgpu validation error: {0}")]
    Validation(String),
    /// The device ran out of memory.
    #[error("GPU out of memory: {0}")]
    OutOfMemory(String),
    /// wgpu reported an internal error (e.g. a shader the driver could not compile).
    #[error("wgpu internal error: {0}")]
    Internal(String),
    /// The device was lost (driver reset, removal, or `Device::destroy`).
    #[error("GPU device lost: {0}")]
    DeviceLost(String),
    /// Mapping a buffer for readback failed.
    #[error("buffer mapping failed: {0}")]
    Map(wgpu::BufferAsyncError),
    /// Waiting for the device failed.
    #[error("waiting for the GPU failed: {0}")]
    Poll(wgpu::PollError),
}

// wgpu's errors are part of the messages above, not `source()`s as well, so that a chain
// printed whole says each once.
impl From<wgpu::RequestAdapterError> for Error {
    fn from(e: wgpu::RequestAdapterError) -> Self {
        Error::NoAdapter(e)
    }
}

impl From<wgpu::RequestDeviceError> for Error {
    fn from(e: wgpu::RequestDeviceError) -> Self {
        Error::RequestDevice(e)
    }
}

impl From<wgpu::BufferAsyncError> for Error {
    fn from(e: wgpu::BufferAsyncError) -> Self {
        Error::Map(e)
    }
}

impl From<wgpu::PollError> for Error {
    fn from(e: wgpu::PollError) -> Self {
        Error::Poll(e)
    }
}

impl From<sao::DepthError> for Error {
    fn from(e: sao::DepthError) -> Self {
        Error::Sao(e.into())
    }
}

impl From<sao::ProjectionError> for Error {
    fn from(e: sao::ProjectionError) -> Self {
        Error::Sao(e.into())
    }
}

impl From<sao::FrameError> for Error {
    fn from(e: sao::FrameError) -> Self {
        Error::Sao(e.into())
    }
}

impl From<sao::SettingsError> for Error {
    fn from(e: sao::SettingsError) -> Self {
        Error::Sao(e.into())
    }
}

impl From<wgpu::Error> for Error {
    fn from(e: wgpu::Error) -> Self {
        match e {
            wgpu::Error::OutOfMemory { source } => Error::OutOfMemory(source.to_string()),
            wgpu::Error::Validation { description, .. } => Error::Validation(description),
            wgpu::Error::Internal { description, .. } => Error::Internal(description),
        }
    }
}

/// Result of this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Error scopes around a block of device work: validation, out-of-memory and internal errors
/// raised inside come back as an [`Error`] instead of reaching the device's uncaptured-error
/// handler (whose default panics). Scopes are per thread: push and pop on the same thread.
pub(crate) struct ErrorScopes {
    scopes: [Option<wgpu::ErrorScopeGuard>; 3],
}

impl ErrorScopes {
    pub(crate) fn push(device: &wgpu::Device) -> ErrorScopes {
        ErrorScopes {
            scopes: [
                Some(device.push_error_scope(wgpu::ErrorFilter::Validation)),
                Some(device.push_error_scope(wgpu::ErrorFilter::OutOfMemory)),
                Some(device.push_error_scope(wgpu::ErrorFilter::Internal)),
            ],
        }
    }

    /// Pops the scopes (innermost first) and returns the first error caught.
    pub(crate) fn pop(mut self) -> Result<()> {
        let mut first = None;
        for scope in self.scopes.iter_mut().rev() {
            if let Some(guard) = scope.take() {
                if let Some(e) = pollster::block_on(guard.pop()) {
                    first.get_or_insert(Error::from(e));
                }
            }
        }
        first.map_or(Ok(()), Err)
    }
}

impl Drop for ErrorScopes {
    fn drop(&mut self) {
        // Scopes must close innermost first.
        for scope in self.scopes.iter_mut().rev() {
            drop(scope.take());
        }
    }
}
