//! Errors of scene loading, cameras, ray casting and metrics.
//!
//! Every error that comes from a file names the file (`path`), and OBJ parse errors the line
//! the parser was reading, as ripgrep's `ignore` wraps its errors with `WithPath` and
//! `WithLineNumber`. A parser's or the system's error is part of the message and kept as a
//! field, not returned again by `source()`, so that a chain printed whole (`anyhow`'s `{:#}`)
//! says it once.

use std::path::PathBuf;

/// Anything that can go wrong in `sao-scene` outside the depth-file formats.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// A file could not be read.
    #[error("reading {path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        error: std::io::Error,
    },
    /// The file's extension names no format this crate reads.
    #[error("{path}: unknown scene format (expected .gltf, .glb or .obj)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// The glTF parser rejected the file (bad JSON, bad GLB container, failed validation).
    #[error("{path}: invalid glTF: {}", gltf_detail(error))]
    Gltf {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        error: gltf::Error,
    },
    /// The glTF parsed but its data is inconsistent: a buffer shorter than declared, an
    /// accessor outside its buffer view, an index past the vertex count.
    #[error("{path}: invalid glTF data: {reason}")]
    GltfData {
        /// The file.
        path: PathBuf,
        /// What is wrong, naming the mesh, accessor or buffer.
        reason: String,
    },
    /// The glTF uses something this loader does not read (sparse accessors, an external
    /// buffer URI that is not a relative path).
    #[error("{path}: unsupported glTF feature: {what}")]
    GltfUnsupported {
        /// The file.
        path: PathBuf,
        /// What is unsupported.
        what: String,
    },
    /// The OBJ parser rejected the file.
    #[error("{path}{}: invalid OBJ: {error}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Obj {
        /// The file.
        path: PathBuf,
        /// The 1-based line the parser was reading when it failed. For an index out of
        /// bounds the parser notices only when the object ends, so this is the object's last
        /// line (or the next object's first).
        line: Option<usize>,
        /// The parser's error.
        error: tobj::LoadError,
    },
    /// A file the scene names (a glTF buffer, an OBJ `mtllib`) is not one the loader reads: an
    /// absolute path or one that leaves the scene's directory, or not a regular file.
    #[error("{path}: {what} {reference:?} {reason}")]
    Reference {
        /// The scene file.
        path: PathBuf,
        /// What named it ("buffer 0", "mtllib").
        what: String,
        /// The name as the scene file gives it.
        reference: String,
        /// Why it is refused.
        reason: String,
    },
    /// A vertex position is NaN or infinite.
    #[error("{path}: non-finite vertex position in {object}")]
    NonFinite {
        /// The file.
        path: PathBuf,
        /// The node, mesh or OBJ object that holds it.
        object: String,
    },
    /// The scene has no triangles left (after exclusions).
    #[error("{path}: no triangles{}", if *excluded > 0 { format!(" ({excluded} excluded)") } else { String::new() })]
    Empty {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// How many triangles the exclusions dropped.
        excluded: usize,
    },
    /// A camera's JSON form could not be parsed.
    #[error("camera JSON: {0}")]
    CameraJson(serde_json::Error),
    /// A camera parameter is out of range.
    #[error("camera: {name} must be {requirement}, got {value}")]
    Camera {
        /// The parameter.
        name: &'static str,
        /// Its valid range.
        requirement: &'static str,
        /// The value given.
        value: String,
    },
    /// The core crate rejected a projection.
    #[error(transparent)]
    Projection(#[from] sao::ProjectionError),
    /// The core crate's SAO run failed.
    #[error(transparent)]
    Sao(#[from] sao::Error),
    /// An image size or parameter is unusable.
    #[error("{0}")]
    Invalid(String),
}

/// `Result` with [`SceneError`].
pub type Result<T, E = SceneError> = std::result::Result<T, E>;

impl From<serde_json::Error> for SceneError {
    fn from(e: serde_json::Error) -> SceneError {
        SceneError::CameraJson(e)
    }
}

/// A glTF parser error without the "invalid glTF:" its validation errors start with (the
/// variant says it) and the `;` after each.
fn gltf_detail(e: &gltf::Error) -> String {
    match e {
        gltf::Error::Validation(problems) => problems
            .iter()
            .map(|(path, error)| format!("{path}: {error}"))
            .collect::<Vec<_>>()
            .join("; "),
        other => other.to_string(),
    }
}
