//! Errors of scene loading, cameras, ray casting and metrics.
//!
//! Every error that comes from a file names the file (`path`), and OBJ parse errors the line
//! the parser was reading, as ripgrep's `ignore` wraps its errors with `WithPath` and
//! `WithLineNumber`.

use std::path::PathBuf;

/// Anything that can go wrong in `sao-scene` outside the depth-file formats.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// A file could not be read.
    #[error("reading {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
    /// The file's extension names no format this crate reads.
    #[error("{path}: unknown scene format (expected .gltf, .glb or .obj)")]
    UnknownFormat {
        /// The file.
        path: PathBuf,
    },
    /// The glTF parser rejected the file (bad JSON, bad GLB container, failed validation).
    #[error("{path}: invalid glTF: {source}")]
    Gltf {
        /// The file.
        path: PathBuf,
        /// The parser's error.
        #[source]
        source: gltf::Error,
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
    #[error("{path}{}: invalid OBJ: {source}", line.map(|l| format!(":{l}")).unwrap_or_default())]
    Obj {
        /// The file.
        path: PathBuf,
        /// The 1-based line the parser was reading when it failed. For an index out of
        /// bounds the parser notices only when the object ends, so this is the object's last
        /// line (or the next object's first).
        line: Option<usize>,
        /// The parser's error.
        #[source]
        source: tobj::LoadError,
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
    CameraJson(#[from] serde_json::Error),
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
