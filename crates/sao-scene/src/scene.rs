//! Scenes: world-space triangles loaded from glTF 2.0 or OBJ, or built in code.
//!
//! A [`Scene`] is a flat list of world-space triangles (metres, +Y up by convention), each
//! tagged with the object it came from. glTF node transforms are applied (the whole hierarchy,
//! as `parent · child`), and positions may be `KHR_mesh_quantization`'s 8- and 16-bit
//! integers; OBJ polygons are fan-triangulated and negative (relative) indices resolved by
//! `tobj`. Nothing else of the file is kept: no materials, normals or textures,
//! since ambient obscurance depends on geometry alone. Triangles are double-sided.

use std::io::{BufRead, BufReader, Read};
use std::path::{Path, PathBuf};

use glam::{Mat4, Vec3};
use gltf::accessor::{DataType, Dimensions};
use serde::{Deserialize, Serialize};

use crate::error::{Result, SceneError};

/// How to load a scene file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default)]
pub struct LoadOptions {
    /// Multiplies every position after the file's own transforms, e.g. 0.01 for a scene in
    /// centimetres (Crytek Sponza), 0.001 for millimetres (the Cornell box). Default 1.
    pub scale: f32,
    /// Names to leave out. A glTF node whose name is listed is dropped with all its
    /// children; so is any primitive whose mesh or material name is listed. An OBJ object
    /// or group (`o`/`g`) or material (`usemtl`) whose name is listed is dropped. Names must
    /// match exactly. Sponza's floating banner is node `16___Default`. Default: none.
    pub exclude: Vec<String>,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            scale: 1.0,
            exclude: Vec::new(),
        }
    }
}

impl LoadOptions {
    /// Options that scale by `scale` (file units to metres) and exclude nothing.
    pub fn scaled(scale: f32) -> LoadOptions {
        LoadOptions {
            scale,
            ..LoadOptions::default()
        }
    }

    /// Adds a name to [`LoadOptions::exclude`].
    pub fn excluding(mut self, name: impl Into<String>) -> LoadOptions {
        self.exclude.push(name.into());
        self
    }

    fn excludes(&self, name: Option<&str>) -> bool {
        name.is_some_and(|n| self.exclude.iter().any(|e| e == n))
    }
}

/// One triangle in world space. Winding carries no meaning: every triangle is two-sided.
pub type Triangle = [Vec3; 3];

/// A named run of triangles: a glTF primitive or an OBJ object.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Object {
    /// Node name (glTF; the mesh name where the node has none) or object name (OBJ).
    pub name: String,
    /// Material name, where the file names one.
    pub material: Option<String>,
    /// Indices into [`Scene::triangles`].
    pub range: std::ops::Range<usize>,
}

/// World-space triangles and where they came from.
#[derive(Debug, Clone, Default)]
pub struct Scene {
    triangles: Vec<Triangle>,
    objects: Vec<Object>,
    /// Triangles the load options excluded.
    excluded: usize,
}

impl Scene {
    /// An empty scene, to be filled with [`Scene::push_object`].
    pub fn new() -> Scene {
        Scene::default()
    }

    /// A scene of one unnamed object holding `triangles`.
    pub fn from_triangles(triangles: Vec<Triangle>) -> Scene {
        let mut scene = Scene::new();
        scene.push_object("triangles", None, triangles);
        scene
    }

    /// Appends an object. Empty objects are ignored.
    pub fn push_object(
        &mut self,
        name: impl Into<String>,
        material: Option<String>,
        triangles: Vec<Triangle>,
    ) {
        if triangles.is_empty() {
            return;
        }
        let start = self.triangles.len();
        self.triangles.extend(triangles);
        self.objects.push(Object {
            name: name.into(),
            material,
            range: start..self.triangles.len(),
        });
    }

    /// Loads a `.gltf` (with its `.bin` files beside it), `.glb` or `.obj` file, chosen by
    /// the extension (case-insensitive).
    ///
    /// ```no_run
    /// use sao_scene::{LoadOptions, Scene};
    /// let sponza = Scene::load(
    ///     "sponza.glb".as_ref(),
    ///     &LoadOptions::scaled(0.01).excluding("16___Default"),
    /// )?;
    /// assert_eq!(sponza.triangle_count(), 262_267);
    /// # Ok::<(), sao_scene::SceneError>(())
    /// ```
    pub fn load(path: &Path, options: &LoadOptions) -> Result<Scene> {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("gltf") | Some("glb") => load_gltf(path, options),
            Some("obj") => load_obj(path, options),
            _ => Err(SceneError::UnknownFormat {
                path: path.to_owned(),
            }),
        }
    }

    /// Loads a glTF 2.0 document (JSON or binary) from memory. External buffers are read
    /// relative to `base_dir`; without one no file is read, and a buffer that names a file
    /// is [`SceneError::GltfUnsupported`] (GLB chunks and `data:` URIs still load). `path` is
    /// only used in messages.
    pub fn load_gltf_slice(
        bytes: &[u8],
        base_dir: Option<&Path>,
        path: &Path,
        options: &LoadOptions,
    ) -> Result<Scene> {
        gltf_from_slice(bytes, base_dir, path, options)
    }

    /// Loads an OBJ file from memory. `mtllib` files are looked up relative to `base_dir`
    /// (and ignored when missing); without one no file is read, and objects keep no
    /// material names. `path` is only used in messages.
    pub fn load_obj_reader(
        reader: impl Read,
        base_dir: Option<&Path>,
        path: &Path,
        options: &LoadOptions,
    ) -> Result<Scene> {
        obj_from_reader(reader, base_dir, path, options)
    }

    /// The built-in procedural scene (see [`crate::builtin`]) and its default camera.
    pub fn builtin() -> (Scene, crate::Camera) {
        (crate::builtin::scene(), crate::builtin::camera())
    }

    /// The triangles, world space.
    pub fn triangles(&self) -> &[Triangle] {
        &self.triangles
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The objects, in file order.
    pub fn objects(&self) -> &[Object] {
        &self.objects
    }

    /// Triangles that [`LoadOptions::exclude`] dropped while loading.
    pub fn excluded_triangles(&self) -> usize {
        self.excluded
    }

    /// Axis-aligned bounds `(min, max)`; `None` for an empty scene.
    pub fn bounds(&self) -> Option<(Vec3, Vec3)> {
        let mut it = self.triangles.iter().flatten();
        let first = *it.next()?;
        Some(it.fold((first, first), |(lo, hi), &p| (lo.min(p), hi.max(p))))
    }

    /// Adds a square ground plane at height `y`, `half_extent` metres from the centre of the
    /// scene's footprint each way (for models such as the bunny that come without one).
    pub fn add_ground_plane(&mut self, y: f32, half_extent: f32) {
        let (lo, hi) = self.bounds().unwrap_or((Vec3::ZERO, Vec3::ZERO));
        let c = (lo + hi) * 0.5;
        let e = half_extent;
        let p = |dx: f32, dz: f32| Vec3::new(c.x + dx, y, c.z + dz);
        let (a, b, cc, d) = (p(-e, -e), p(e, -e), p(e, e), p(-e, e));
        self.push_object("ground", None, vec![[a, cc, b], [a, d, cc]]);
    }

    /// Applies `m` to every vertex.
    pub fn transform(&mut self, m: Mat4) {
        for t in &mut self.triangles {
            for v in t.iter_mut() {
                *v = m.transform_point3(*v);
            }
        }
    }
}

fn io_error(path: &Path, error: std::io::Error) -> SceneError {
    SceneError::Io {
        path: path.to_owned(),
        error,
    }
}

/// The file that `reference` names relative to the scene's directory `base`: only a relative
/// path to a regular file that stays inside `base` once links are followed, so that a scene
/// cannot make the loader read elsewhere on the machine or a device that never ends
/// (`/dev/zero`). `what` says who named it, for the error.
fn referenced_file(base: &Path, reference: &str, what: &str, path: &Path) -> Result<PathBuf> {
    let refuse = |reason: String| SceneError::Reference {
        path: path.to_owned(),
        what: what.to_owned(),
        reference: reference.to_owned(),
        reason,
    };
    // A scene file named without a directory lies in the current one.
    let base = if base.as_os_str().is_empty() {
        Path::new(".")
    } else {
        base
    };
    let relative = Path::new(reference);
    if relative.is_absolute() || relative.has_root() {
        return Err(refuse(
            "is an absolute path; scene files may only name files beside them".into(),
        ));
    }
    let file = base.join(relative);
    let inside = |p: &Path| p.canonicalize().map_err(|e| io_error(p, e));
    // The file first, so that a missing one is named in the error.
    let real = inside(&file)?;
    let dir = inside(base)?;
    if !real.starts_with(&dir) {
        return Err(refuse(format!("leaves the scene's directory {}", dir.display())));
    }
    let meta = std::fs::metadata(&real).map_err(|e| io_error(&file, e))?;
    if !meta.is_file() {
        return Err(refuse("is not a regular file".into()));
    }
    Ok(real)
}

fn finish(scene: Scene, path: &Path, excluded: usize) -> Result<Scene> {
    if scene.triangles.is_empty() {
        return Err(SceneError::Empty {
            path: path.to_owned(),
            excluded,
        });
    }
    Ok(Scene { excluded, ..scene })
}

// ---------------------------------------------------------------------------------------
// glTF

fn load_gltf(path: &Path, options: &LoadOptions) -> Result<Scene> {
    let bytes = std::fs::read(path).map_err(|e| io_error(path, e))?;
    gltf_from_slice(&bytes, path.parent(), path, options)
}

fn gltf_data(path: &Path, reason: String) -> SceneError {
    SceneError::GltfData {
        path: path.to_owned(),
        reason,
    }
}

fn gltf_buffers(
    doc: &gltf::Document,
    blob: Option<Vec<u8>>,
    base_dir: Option<&Path>,
    path: &Path,
) -> Result<Vec<Vec<u8>>> {
    use base64::Engine as _;
    let mut blob = blob;
    let mut out = Vec::new();
    for buffer in doc.buffers() {
        let data = match buffer.source() {
            gltf::buffer::Source::Bin => blob.take().ok_or_else(|| {
                gltf_data(
                    path,
                    format!(
                        "buffer {} refers to a GLB binary chunk that is missing",
                        buffer.index()
                    ),
                )
            })?,
            gltf::buffer::Source::Uri(uri) => {
                if let Some(rest) = uri.strip_prefix("data:") {
                    let payload = rest.split_once(";base64,").map(|(_, p)| p).ok_or_else(|| {
                        SceneError::GltfUnsupported {
                            path: path.to_owned(),
                            what: format!("buffer {}: data URI that is not base64", buffer.index()),
                        }
                    })?;
                    base64::engine::general_purpose::STANDARD
                        .decode(payload)
                        .map_err(|e| gltf_data(path, format!("buffer {}: bad base64: {e}", buffer.index())))?
                } else if uri.contains("://") {
                    return Err(SceneError::GltfUnsupported {
                        path: path.to_owned(),
                        what: format!("buffer {}: URI {uri:?} is not a relative path", buffer.index()),
                    });
                } else {
                    let Some(dir) = base_dir else {
                        return Err(SceneError::GltfUnsupported {
                            path: path.to_owned(),
                            what: format!(
                                "buffer {}: file {uri:?}, but the document was loaded from memory without a base directory",
                                buffer.index()
                            ),
                        });
                    };
                    let file = referenced_file(dir, uri, &format!("buffer {}", buffer.index()), path)?;
                    // No more than the buffer declares: the rest of a longer file is unused.
                    let mut data = Vec::new();
                    std::fs::File::open(&file)
                        .and_then(|f| f.take(buffer.length() as u64).read_to_end(&mut data))
                        .map_err(|e| io_error(&file, e))?;
                    data
                }
            }
        };
        if data.len() < buffer.length() {
            return Err(gltf_data(
                path,
                format!(
                    "buffer {} holds {} bytes, the file declares {} (truncated?)",
                    buffer.index(),
                    data.len(),
                    buffer.length()
                ),
            ));
        }
        out.push(data);
    }
    Ok(out)
}

/// Checks that every element of `accessor` lies inside its view and the view inside its
/// buffer, so that the reader cannot index out of bounds.
fn check_accessor(accessor: &gltf::Accessor<'_>, buffers: &[Vec<u8>], path: &Path, what: &str) -> Result<()> {
    if accessor.sparse().is_some() {
        return Err(SceneError::GltfUnsupported {
            path: path.to_owned(),
            what: format!("sparse accessor {} ({what})", accessor.index()),
        });
    }
    let view = accessor.view().ok_or_else(|| SceneError::GltfUnsupported {
        path: path.to_owned(),
        what: format!("accessor {} ({what}) without a buffer view", accessor.index()),
    })?;
    let buffer_len = buffers.get(view.buffer().index()).map_or(0, Vec::len);
    let view_end = view.offset().checked_add(view.length());
    if view_end.is_none_or(|end| end > buffer_len) {
        return Err(gltf_data(
            path,
            format!(
                "buffer view {} ({}+{} bytes) runs past buffer {} ({buffer_len} bytes)",
                view.index(),
                view.offset(),
                view.length(),
                view.buffer().index()
            ),
        ));
    }
    let size = accessor.size();
    let count = accessor.count();
    // glTF requires count ≥ 1, and the gltf crate's reader computes `count - 1` unchecked
    // (a panic where overflow checks are on); it also only `debug_assert`s the stride.
    if count == 0 {
        return Err(gltf_data(
            path,
            format!(
                "accessor {} ({what}) has no elements (glTF requires count ≥ 1)",
                accessor.index()
            ),
        ));
    }
    let stride = view.stride().unwrap_or(size);
    if stride < size {
        return Err(gltf_data(
            path,
            format!(
                "accessor {} ({what}): buffer view {} strides {stride} bytes, less than its {size}-byte elements",
                accessor.index(),
                view.index()
            ),
        ));
    }
    let needed = (count - 1)
        .checked_mul(stride)
        .and_then(|b| b.checked_add(size))
        .and_then(|b| b.checked_add(accessor.offset()));
    if needed.is_none_or(|n| n > view.length()) {
        return Err(gltf_data(
            path,
            format!(
                "accessor {} ({what}): {count} elements of {size} bytes at offset {} do not fit buffer view {} ({} bytes)",
                accessor.index(),
                accessor.offset(),
                view.index(),
                view.length()
            ),
        ));
    }
    Ok(())
}

/// Checks that `accessor` holds what the reader will read from it (the gltf crate's readers
/// only `debug_assert` that element sizes match, then index with the file's sizes).
fn check_accessor_type(
    accessor: &gltf::Accessor<'_>,
    path: &Path,
    what: &str,
    types: &[DataType],
    dimensions: Dimensions,
) -> Result<()> {
    if !types.contains(&accessor.data_type()) || accessor.dimensions() != dimensions {
        return Err(gltf_data(
            path,
            format!(
                "accessor {} ({what}) holds {:?} {:?}, not {dimensions:?} of {types:?}",
                accessor.index(),
                accessor.dimensions(),
                accessor.data_type()
            ),
        ));
    }
    Ok(())
}

/// Extensions a file may require that this loader reads although the gltf crate does not
/// know them: `KHR_mesh_quantization` only widens the component types that vertex
/// attributes may have (8- and 16-bit positions, as gltfpack and glTF-Transform write them),
/// which [`read_quantized_positions`] reads.
const READ_EXTENSIONS: [&str; 1] = ["KHR_mesh_quantization"];

/// The gltf crate's parse and validation, with [`READ_EXTENSIONS`] taken off the required
/// list first (the crate refuses every extension it does not know).
fn gltf_parse(bytes: &[u8]) -> gltf::Result<gltf::Gltf> {
    let gltf::Gltf { document, blob } = gltf::Gltf::from_slice_without_validation(bytes)?;
    let mut json = document.into_json();
    json.extensions_required
        .retain(|e| !READ_EXTENSIONS.contains(&e.as_str()));
    let document = gltf::Document::from_json(json)?;
    Ok(gltf::Gltf { document, blob })
}

/// The positions of an integer POSITION accessor that [`check_accessor`] and
/// [`check_accessor_type`] passed, `KHR_mesh_quantization`'s 8- and 16-bit components as the
/// extension defines them (normalized: `max(c / (2ⁿ⁻¹ − 1), −1)` signed, `c / (2ⁿ − 1)`
/// unsigned; else the integer itself); the node's transform scales them back after.
fn read_quantized_positions(accessor: &gltf::Accessor<'_>, buffers: &[Vec<u8>]) -> Option<Vec<Vec3>> {
    let view = accessor.view()?;
    let data = buffers.get(view.buffer().index())?;
    let size = accessor.size();
    let stride = view.stride().unwrap_or(size);
    let start = view.offset() + accessor.offset();
    let component = size / 3;
    let normalized = accessor.normalized();
    let value = |b: &[u8]| -> f32 {
        match (accessor.data_type(), normalized) {
            (DataType::I8, false) => b[0] as i8 as f32,
            (DataType::U8, false) => b[0] as f32,
            (DataType::I16, false) => i16::from_le_bytes([b[0], b[1]]) as f32,
            (DataType::U16, false) => u16::from_le_bytes([b[0], b[1]]) as f32,
            (DataType::I8, true) => (b[0] as i8 as f32 / 127.0).max(-1.0),
            (DataType::U8, true) => b[0] as f32 / 255.0,
            (DataType::I16, true) => (i16::from_le_bytes([b[0], b[1]]) as f32 / 32767.0).max(-1.0),
            (DataType::U16, true) => u16::from_le_bytes([b[0], b[1]]) as f32 / 65535.0,
            _ => f32::NAN,
        }
    };
    (0..accessor.count())
        .map(|i| {
            let at = start + i * stride;
            let e = data.get(at..at + size)?;
            Some(Vec3::new(
                value(&e[..component]),
                value(&e[component..2 * component]),
                value(&e[2 * component..]),
            ))
        })
        .collect()
}

struct GltfCtx<'a> {
    buffers: &'a [Vec<u8>],
    path: &'a Path,
    options: &'a LoadOptions,
    scene: Scene,
    excluded: usize,
    depth_guard: usize,
}

fn gltf_from_slice(
    bytes: &[u8],
    base_dir: Option<&Path>,
    path: &Path,
    options: &LoadOptions,
) -> Result<Scene> {
    // gltf 1.4 subtracts the 12-byte GLB header from the length the header declares
    // without checking it: a length under 12 overflows, a panic where overflow checks are on.
    if let [b'g', b'l', b'T', b'F', _, _, _, _, a, b, c, d, ..] = *bytes {
        let length = u32::from_le_bytes([a, b, c, d]);
        if length < 12 {
            return Err(gltf_data(
                path,
                format!("GLB header declares {length} bytes, less than the 12-byte header itself"),
            ));
        }
    }
    // The gltf crate's validation indexes arrays with the file's indices unchecked (a
    // POSITION accessor index past the accessors panics): a parser bug must not take the
    // process down.
    let parsed = std::panic::catch_unwind(|| gltf_parse(bytes))
        .map_err(|_| gltf_data(path, "the glTF parser failed on this file".into()))?;
    let gltf::Gltf { document, blob } = parsed.map_err(|error| SceneError::Gltf {
        path: path.to_owned(),
        error,
    })?;
    let buffers = gltf_buffers(&document, blob, base_dir, path)?;
    let mut ctx = GltfCtx {
        buffers: &buffers,
        path,
        options,
        scene: Scene::new(),
        excluded: 0,
        depth_guard: 0,
    };
    let root = Mat4::from_scale(Vec3::splat(options.scale));
    let roots: Vec<gltf::Node<'_>> = match document.default_scene().or_else(|| document.scenes().next()) {
        Some(s) => s.nodes().collect(),
        None => {
            // No scene: treat every node that is nobody's child as a root.
            let mut is_child = vec![false; document.nodes().len()];
            for n in document.nodes() {
                for c in n.children() {
                    if let Some(flag) = is_child.get_mut(c.index()) {
                        *flag = true;
                    }
                }
            }
            document.nodes().filter(|n| !is_child[n.index()]).collect()
        }
    };
    for node in roots {
        gltf_node(&mut ctx, &node, root)?;
    }
    let excluded = ctx.excluded;
    finish(ctx.scene, path, excluded)
}

fn gltf_node(ctx: &mut GltfCtx<'_>, node: &gltf::Node<'_>, parent: Mat4) -> Result<()> {
    // Validation forbids cycles, but a hostile file should not overflow the stack either.
    if ctx.depth_guard > 256 {
        return Err(gltf_data(
            ctx.path,
            "node hierarchy deeper than 256 levels".into(),
        ));
    }
    let world = parent * Mat4::from_cols_array_2d(&node.transform().matrix());
    if ctx.options.excludes(node.name()) {
        ctx.excluded += count_node_triangles(node, 0);
        return Ok(());
    }
    if let Some(mesh) = node.mesh() {
        for primitive in mesh.primitives() {
            let material = primitive.material().name().map(str::to_owned);
            let name = node
                .name()
                .or(mesh.name())
                .map(str::to_owned)
                .unwrap_or_else(|| format!("node {}", node.index()));
            let tris = gltf_primitive(ctx, &primitive, world, &name)?;
            if ctx.options.excludes(mesh.name()) || ctx.options.excludes(material.as_deref()) {
                ctx.excluded += tris.len();
                continue;
            }
            ctx.scene.push_object(name, material, tris);
        }
    }
    ctx.depth_guard += 1;
    for child in node.children() {
        gltf_node(ctx, &child, world)?;
    }
    ctx.depth_guard -= 1;
    Ok(())
}

fn count_node_triangles(node: &gltf::Node<'_>, depth: usize) -> usize {
    if depth > 256 {
        return 0;
    }
    let own: usize = node.mesh().map_or(0, |m| {
        m.primitives()
            .filter(|p| p.mode() == gltf::mesh::Mode::Triangles)
            .map(|p| {
                p.indices().map_or_else(
                    || p.get(&gltf::Semantic::Positions).map_or(0, |a| a.count()),
                    |a| a.count(),
                ) / 3
            })
            .sum()
    });
    own + node
        .children()
        .map(|c| count_node_triangles(&c, depth + 1))
        .sum::<usize>()
}

fn gltf_primitive(
    ctx: &GltfCtx<'_>,
    primitive: &gltf::Primitive<'_>,
    world: Mat4,
    name: &str,
) -> Result<Vec<Triangle>> {
    use gltf::mesh::Mode;
    let path = ctx.path;
    let mode = primitive.mode();
    if !matches!(mode, Mode::Triangles | Mode::TriangleStrip | Mode::TriangleFan) {
        return Ok(Vec::new()); // points and lines occlude nothing
    }
    let Some(pos_accessor) = primitive.get(&gltf::Semantic::Positions) else {
        return Ok(Vec::new());
    };
    check_accessor(&pos_accessor, ctx.buffers, path, "POSITION")?;
    check_accessor_type(
        &pos_accessor,
        path,
        "POSITION",
        // f32, or KHR_mesh_quantization's integers.
        &[
            DataType::F32,
            DataType::I8,
            DataType::U8,
            DataType::I16,
            DataType::U16,
        ],
        Dimensions::Vec3,
    )?;
    if let Some(ix) = primitive.indices() {
        check_accessor(&ix, ctx.buffers, path, "indices")?;
        let unsigned = [DataType::U8, DataType::U16, DataType::U32];
        check_accessor_type(&ix, path, "indices", &unsigned, Dimensions::Scalar)?;
    }
    let reader = primitive.reader(|b| ctx.buffers.get(b.index()).map(|v| &v[..]));
    let read = if pos_accessor.data_type() == DataType::F32 {
        reader.read_positions().map(|it| it.map(Vec3::from).collect())
    } else {
        read_quantized_positions(&pos_accessor, ctx.buffers)
    };
    let positions: Vec<Vec3> = match read {
        Some(p) => p.into_iter().map(|p: Vec3| world.transform_point3(p)).collect(),
        None => return Err(gltf_data(path, format!("{name}: POSITION could not be read"))),
    };
    if positions.iter().any(|p| !p.is_finite()) {
        return Err(SceneError::NonFinite {
            path: path.to_owned(),
            object: name.to_owned(),
        });
    }
    let indices: Vec<u32> = match reader.read_indices() {
        Some(ix) => ix.into_u32().collect(),
        None => (0..positions.len() as u32).collect(),
    };
    if let Some(&bad) = indices.iter().find(|&&i| i as usize >= positions.len()) {
        return Err(gltf_data(
            path,
            format!("{name}: index {bad} but only {} vertices", positions.len()),
        ));
    }
    let v = |i: u32| positions[i as usize];
    let tris = match mode {
        Mode::Triangles => indices
            .chunks_exact(3)
            .map(|c| [v(c[0]), v(c[1]), v(c[2])])
            .collect(),
        Mode::TriangleStrip => (2..indices.len())
            .map(|k| {
                let (a, b, c) = (indices[k - 2], indices[k - 1], indices[k]);
                if k % 2 == 0 {
                    [v(a), v(b), v(c)]
                } else {
                    [v(b), v(a), v(c)]
                }
            })
            .collect(),
        _ => (2..indices.len())
            .map(|k| [v(indices[0]), v(indices[k - 1]), v(indices[k])])
            .collect(),
    };
    Ok(tris)
}

// ---------------------------------------------------------------------------------------
// OBJ

/// A `BufRead` that counts the lines handed out, so a parse error can name its line.
struct LineCounter<R> {
    inner: R,
    newlines: usize,
    mid_line: bool,
}

impl<R: BufRead> Read for LineCounter<R> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = {
            let available = self.fill_buf()?;
            let n = available.len().min(buf.len());
            buf[..n].copy_from_slice(&available[..n]);
            n
        };
        self.consume(n);
        Ok(n)
    }
}

impl<R: BufRead> BufRead for LineCounter<R> {
    fn fill_buf(&mut self) -> std::io::Result<&[u8]> {
        self.inner.fill_buf()
    }

    fn consume(&mut self, amt: usize) {
        if let Ok(buf) = self.inner.fill_buf() {
            let used = &buf[..amt.min(buf.len())];
            self.newlines += used.iter().filter(|&&b| b == b'\n').count();
            if let Some(&last) = used.last() {
                self.mid_line = last != b'\n';
            }
        }
        self.inner.consume(amt);
    }
}

impl<R> LineCounter<R> {
    /// The 1-based line that was being read last.
    fn line(&self) -> usize {
        self.newlines + usize::from(self.mid_line)
    }
}

fn load_obj(path: &Path, options: &LoadOptions) -> Result<Scene> {
    let file = std::fs::File::open(path).map_err(|e| io_error(path, e))?;
    obj_from_reader(file, path.parent(), path, options)
}

fn obj_from_reader(
    reader: impl Read,
    base_dir: Option<&Path>,
    path: &Path,
    options: &LoadOptions,
) -> Result<Scene> {
    let mut counter = LineCounter {
        inner: BufReader::new(reader),
        newlines: 0,
        mid_line: false,
    };
    let load_options = tobj::LoadOptions {
        triangulate: true,
        single_index: false,
        ignore_points: true,
        ignore_lines: true,
    };
    let base = base_dir.map(Path::to_owned);
    // A refused `mtllib` is an error (tobj would take it as a missing file, which only costs
    // the material names).
    let refused = std::cell::RefCell::new(None);
    // tobj multiplies a face's indices by 3 unchecked (a huge `vn` index overflows, a panic
    // where overflow checks are on): a parser bug must not take the process down.
    let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        tobj::load_obj_buf(&mut counter, &load_options, |mtl| match &base {
            Some(b) => match referenced_file(b, &mtl.to_string_lossy(), "mtllib", path) {
                Ok(file) => tobj::load_mtl(file),
                Err(e @ SceneError::Reference { .. }) => {
                    refused.borrow_mut().get_or_insert(e);
                    Err(tobj::LoadError::OpenFileFailed)
                }
                // Missing or unreadable: tobj's own outcome.
                Err(_) => Err(tobj::LoadError::OpenFileFailed),
            },
            None => Err(tobj::LoadError::OpenFileFailed),
        })
    }))
    .unwrap_or(Err(tobj::LoadError::GenericFailure));
    if let Some(e) = refused.into_inner() {
        return Err(e);
    }
    let (models, materials) = result.map_err(|error| SceneError::Obj {
        path: path.to_owned(),
        line: match error {
            tobj::LoadError::OpenFileFailed | tobj::LoadError::InvalidLoadOptionConfig => None,
            _ => Some(counter.line().max(1)),
        },
        error,
    })?;
    // A missing or broken .mtl only costs the material names.
    let materials = materials.unwrap_or_default();
    let scale = options.scale;
    let mut scene = Scene::new();
    let mut excluded = 0;
    for model in models {
        let mesh = &model.mesh;
        let material = mesh
            .material_id
            .and_then(|i| materials.get(i))
            .map(|m| m.name.clone());
        let nverts = mesh.positions.len() / 3;
        let p = |i: u32| -> Option<Vec3> {
            let i = i as usize;
            (i < nverts).then(|| {
                Vec3::new(
                    mesh.positions[3 * i],
                    mesh.positions[3 * i + 1],
                    mesh.positions[3 * i + 2],
                ) * scale
            })
        };
        let mut tris = Vec::with_capacity(mesh.indices.len() / 3);
        for c in mesh.indices.chunks_exact(3) {
            match (p(c[0]), p(c[1]), p(c[2])) {
                (Some(a), Some(b), Some(d)) => tris.push([a, b, d]),
                _ => {
                    return Err(SceneError::Obj {
                        path: path.to_owned(),
                        line: None,
                        error: tobj::LoadError::FaceVertexOutOfBounds,
                    })
                }
            }
        }
        if tris.iter().flatten().any(|v| !v.is_finite()) {
            return Err(SceneError::NonFinite {
                path: path.to_owned(),
                object: model.name.clone(),
            });
        }
        if options.excludes(Some(&model.name)) || options.excludes(material.as_deref()) {
            excluded += tris.len();
            continue;
        }
        scene.push_object(model.name, material, tris);
    }
    finish(scene, path, excluded)
}
