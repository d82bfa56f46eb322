//! Loading: the shared scenes, OBJ quads and negative indices, glTF node transforms, and bad
//! files that must be typed errors, never panics.

use std::path::Path;

use base64::Engine as _;
use glam::Vec3;
use sao_scene::shared::{self, SharedScene};
use sao_scene::{LoadOptions, Scene, SceneError};

#[test]
fn every_shared_scene_loads_with_the_documented_triangle_count() {
    let Some(dir) = shared::data_dir_for_test("every_shared_scene_loads_with_the_documented_triangle_count")
    else {
        return;
    };
    for s in SharedScene::ALL {
        let scene = Scene::load(&dir.join(s.relative_path()), &LoadOptions::default())
            .unwrap_or_else(|e| panic!("{}: {e}", s.name()));
        assert_eq!(scene.triangle_count(), s.file_triangle_count(), "{}", s.name());
    }
    // Sponza without the banner is the canonical scene.
    let sponza = SharedScene::CrytekSponza.load(&dir).unwrap();
    assert_eq!(sponza.triangle_count(), 262_267);
    assert_eq!(sponza.excluded_triangles(), 16_896);
    let (lo, hi) = sponza.bounds().unwrap();
    // README bounds, centimetres → metres.
    assert!(
        (lo.x + 19.21).abs() < 0.02 && (hi.y - 14.29).abs() < 0.02,
        "{lo} {hi}"
    );
    // The van Gogh room's root node turns it −90° about X: it must come out +Y up, a room
    // a few metres tall.
    let room = SharedScene::VanGoghRoom.load(&dir).unwrap();
    let (lo, hi) = room.bounds().unwrap();
    let size = hi - lo;
    assert!(
        lo.y.abs() < 0.05 && size.y > 2.0 && size.y < 5.0 && size.z > size.y,
        "{lo} {hi}"
    );
    // Every README camera sees something.
    for s in SharedScene::ALL {
        let Some(camera) = s.camera() else { continue };
        let scene = s.load(&dir).unwrap();
        let tracer = sao_scene::Tracer::new(&scene);
        let frame = sao_scene::render(&tracer, &camera.view(32, 18).unwrap());
        let seen = frame.surface_mask().iter().filter(|&&m| m).count();
        assert!(seen > 32 * 18 / 4, "{}: only {seen} pixels hit", s.name());
    }
}

#[test]
fn cornell_box_quads_and_negative_indices() {
    let Some(dir) = shared::data_dir_for_test("cornell_box_quads_and_negative_indices") else {
        return;
    };
    let scene = SharedScene::CornellBox.load(&dir).unwrap();
    assert_eq!(scene.triangle_count(), 36);
    // The light ("f -4 -3 -2 -1") is the quad at y = 548 mm.
    let light = scene.objects().iter().find(|o| o.name == "light").unwrap();
    assert_eq!(light.range.len(), 2);
    assert_eq!(light.material.as_deref(), Some("light"));
    for t in &scene.triangles()[light.range.clone()] {
        for v in t {
            assert!((v.y - 0.548).abs() < 1e-6, "{v}");
        }
    }
    let excluded = Scene::load(
        &dir.join(SharedScene::CornellBox.relative_path()),
        &LoadOptions::default().excluding("light"),
    )
    .unwrap();
    assert_eq!(
        (excluded.triangle_count(), excluded.excluded_triangles()),
        (34, 2)
    );
}

const OBJ: &str = "# quads, a pentagon, negative indices, a material without a library
o square
v 0 0 0
v 1 0 0
v 1 1 0
v 0 1 0
f 1 2 3 4
o pentagon
v 0 0 1
v 1 0 1
v 1.5 1 1
v 0.5 2 1
v -0.5 1 1
f -5 -4 -3 -2 -1
o tri
usemtl red
f 1 3 -1
";

#[test]
fn obj_polygons_are_triangulated_and_relative_indices_resolved() {
    let fixed = OBJ;
    let scene = Scene::load_obj_reader(
        fixed.as_bytes(),
        None,
        Path::new("inline.obj"),
        &LoadOptions::scaled(2.0),
    )
    .unwrap();
    let names: Vec<_> = scene
        .objects()
        .iter()
        .map(|o| (o.name.as_str(), o.range.len()))
        .collect();
    assert_eq!(names, [("square", 2), ("pentagon", 3), ("tri", 1)]);
    let tri = scene.triangles()[5];
    assert_eq!(
        tri,
        [Vec3::ZERO, Vec3::new(2.0, 2.0, 0.0), Vec3::new(-1.0, 2.0, 2.0)]
    );
    let pentagon = &scene.triangles()[2..5];
    assert!(pentagon.iter().flatten().all(|v| v.z == 2.0));
    let dropped = Scene::load_obj_reader(
        fixed.as_bytes(),
        None,
        Path::new("inline.obj"),
        &LoadOptions::default().excluding("pentagon"),
    )
    .unwrap();
    assert_eq!(dropped.triangle_count(), 3);
}

#[test]
fn bad_obj_is_a_typed_error_with_a_line() {
    let bad_position = "v 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n";
    match Scene::load_obj_reader(
        bad_position.as_bytes(),
        None,
        Path::new("bad.obj"),
        &LoadOptions::default(),
    ) {
        Err(e @ SceneError::Obj { line: Some(2), .. }) => {
            assert!(e.to_string().starts_with("bad.obj:2: "), "{e}")
        }
        other => panic!("{other:?}"),
    }
    let out_of_range = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n";
    let e = Scene::load_obj_reader(
        out_of_range.as_bytes(),
        None,
        Path::new("bad.obj"),
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            SceneError::Obj {
                error: tobj::LoadError::FaceVertexOutOfBounds,
                ..
            }
        ),
        "{e}"
    );
    let empty = Scene::load_obj_reader(
        "# nothing\n".as_bytes(),
        None,
        Path::new("e.obj"),
        &LoadOptions::default(),
    );
    assert!(matches!(empty, Err(SceneError::Empty { .. })));
    let missing = Scene::load(Path::new("/nonexistent/x.obj"), &LoadOptions::default()).unwrap_err();
    assert!(matches!(missing, SceneError::Io { .. }) && missing.to_string().contains("/nonexistent/x.obj"));
    assert!(matches!(
        Scene::load(Path::new("x.fbx"), &LoadOptions::default()),
        Err(SceneError::UnknownFormat { .. })
    ));
    // From memory without a base directory no `mtllib` is read (issue 17), even one that
    // exists; with the directory it is.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("m.mtl"), "newmtl red\nKd 1 0 0\n").unwrap();
    let obj = "mtllib m.mtl\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    let material = |base: Option<&Path>| {
        let scene = Scene::load_obj_reader(obj.as_bytes(), base, Path::new("m.obj"), &LoadOptions::default());
        scene.unwrap().objects()[0].material.clone()
    };
    assert_eq!(material(Some(dir.path())).as_deref(), Some("red"));
    assert_eq!(material(None), None);
    // Every truncation of a valid file loads or fails cleanly.
    let good = OBJ;
    for cut in 0..good.len() {
        let _ = Scene::load_obj_reader(
            &good.as_bytes()[..cut],
            None,
            Path::new("cut.obj"),
            &LoadOptions::default(),
        );
    }
}

/// A glTF with a translated parent node and a scaled child, one triangle each.
fn gltf_parts() -> (String, Vec<u8>) {
    let positions: [f32; 9] = [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0];
    let indices: [u32; 3] = [0, 1, 2];
    let mut bin: Vec<u8> = positions.iter().flat_map(|f| f.to_le_bytes()).collect();
    bin.extend(indices.iter().flat_map(|i| i.to_le_bytes()));
    let json = r#"{
  "asset": {"version": "2.0"},
  "scene": 0,
  "scenes": [{"nodes": [0, 2]}],
  "nodes": [
    {"name": "parent", "translation": [10, 0, 0], "mesh": 0, "children": [1]},
    {"name": "child", "scale": [2, 2, 2], "mesh": 0},
    {"name": "banner", "mesh": 0}
  ],
  "meshes": [{"name": "tri", "primitives": [{"attributes": {"POSITION": 0}, "indices": 1}]}],
  "accessors": [
    {"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3",
     "min": [0, 0, 0], "max": [1, 1, 0]},
    {"bufferView": 1, "componentType": 5125, "count": 3, "type": "SCALAR"}
  ],
  "bufferViews": [
    {"buffer": 0, "byteOffset": 0, "byteLength": 36},
    {"buffer": 0, "byteOffset": 36, "byteLength": 12}
  ],
  "buffers": [{"byteLength": 48 URI}]
}"#;
    (json.to_string(), bin)
}

fn glb(json: &str, bin: &[u8]) -> Vec<u8> {
    let mut j = json.as_bytes().to_vec();
    j.resize(j.len().div_ceil(4) * 4, b' ');
    let mut b = bin.to_vec();
    b.resize(b.len().div_ceil(4) * 4, 0);
    let total = 12 + 8 + j.len() + 8 + b.len();
    let mut out = Vec::new();
    out.extend(b"glTF");
    out.extend(2u32.to_le_bytes());
    out.extend((total as u32).to_le_bytes());
    out.extend((j.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(j);
    out.extend((b.len() as u32).to_le_bytes());
    out.extend(b"BIN\0");
    out.extend(b);
    out
}

#[test]
fn gltf_node_transforms_apply_down_the_hierarchy() {
    let (json, bin) = gltf_parts();
    let uri = format!(
        r#", "uri": "data:application/octet-stream;base64,{}""#,
        base64::engine::general_purpose::STANDARD.encode(&bin)
    );
    let json = json.replace(" URI", &uri);
    let path = Path::new("inline.gltf");
    let scene = Scene::load_gltf_slice(json.as_bytes(), None, path, &LoadOptions::default()).unwrap();
    assert_eq!(scene.triangle_count(), 3);
    // parent: translated by 10 in x; child: scaled by 2 then translated.
    assert_eq!(scene.triangles()[0][1], Vec3::new(11.0, 0.0, 0.0));
    assert_eq!(scene.triangles()[1][1], Vec3::new(12.0, 0.0, 0.0));
    assert_eq!(scene.triangles()[2][2], Vec3::new(0.0, 1.0, 0.0));
    // Excluding a node drops it and its children; scale applies last.
    let opts = LoadOptions::scaled(0.5).excluding("parent");
    let scene = Scene::load_gltf_slice(json.as_bytes(), None, path, &opts).unwrap();
    assert_eq!((scene.triangle_count(), scene.excluded_triangles()), (1, 2));
    assert_eq!(scene.triangles()[0][1], Vec3::new(0.5, 0.0, 0.0));
    // The same as GLB.
    let binary = glb(&gltf_parts().0.replace(" URI", ""), &bin);
    let scene =
        Scene::load_gltf_slice(&binary, None, Path::new("inline.glb"), &LoadOptions::default()).unwrap();
    assert_eq!(scene.triangle_count(), 3);
}

#[test]
fn bad_gltf_is_a_typed_error_never_a_panic() {
    let (json, bin) = gltf_parts();
    let path = Path::new("bad.glb");
    let opts = LoadOptions::default();
    let binary = glb(&json.replace(" URI", ""), &bin);
    for cut in 0..binary.len() {
        match Scene::load_gltf_slice(&binary[..cut], None, path, &opts) {
            Err(SceneError::Gltf { .. } | SceneError::GltfData { .. }) => {}
            other => panic!("cut at {cut}: {other:?}"),
        }
    }
    // The BIN chunk shorter than the buffer declares.
    let short = glb(&json.replace(" URI", ""), &bin[..40]);
    let e = Scene::load_gltf_slice(&short, None, path, &opts).unwrap_err();
    assert!(
        matches!(e, SceneError::GltfData { .. } | SceneError::Gltf { .. }),
        "{e}"
    );
    // An accessor that claims more elements than its view holds.
    let liar = glb(
        &json
            .replace(" URI", "")
            .replace(r#""count": 3, "type": "VEC3""#, r#""count": 300, "type": "VEC3""#),
        &bin,
    );
    let e = Scene::load_gltf_slice(&liar, None, path, &opts).unwrap_err();
    assert!(
        matches!(e, SceneError::GltfData { .. } | SceneError::Gltf { .. }),
        "{e}"
    );
    // An index past the vertex count.
    let mut bad_index = bin.clone();
    bad_index[44..48].copy_from_slice(&7u32.to_le_bytes());
    let e =
        Scene::load_gltf_slice(&glb(&json.replace(" URI", ""), &bad_index), None, path, &opts).unwrap_err();
    assert!(e.to_string().contains("index 7"), "{e}");
    // Not JSON at all, and a missing external buffer (named in the error).
    assert!(matches!(
        Scene::load_gltf_slice(b"{ not json", None, Path::new("x.gltf"), &opts),
        Err(SceneError::Gltf { .. })
    ));
    let external = json.replace(" URI", r#", "uri": "missing.bin""#);
    let e = Scene::load_gltf_slice(
        external.as_bytes(),
        Some(Path::new("/nonexistent")),
        Path::new("x.gltf"),
        &opts,
    )
    .unwrap_err();
    assert!(
        matches!(e, SceneError::Io { .. }) && e.to_string().contains("missing.bin"),
        "{e}"
    );
    // From memory without a base directory nothing is read from disk (issue 17: the fuzz
    // targets load from bytes), not even a file that exists.
    let here = json.replace(" URI", r#", "uri": "/proc/self/status""#);
    let e = Scene::load_gltf_slice(here.as_bytes(), None, Path::new("x.gltf"), &opts).unwrap_err();
    assert!(
        matches!(e, SceneError::GltfUnsupported { .. }) && e.to_string().contains("without a base directory"),
        "{e}"
    );
    // Truncated JSON text at every length.
    let inline = json.replace(
        " URI",
        &format!(
            r#", "uri": "data:application/octet-stream;base64,{}""#,
            base64::engine::general_purpose::STANDARD.encode(&bin)
        ),
    );
    for cut in 0..inline.len() {
        assert!(Scene::load_gltf_slice(&inline.as_bytes()[..cut], None, Path::new("x.gltf"), &opts).is_err());
    }
}

/// Issue 17, found by `fuzz/scene_gltf`: a GLB header that declares fewer than its own 12
/// bytes overflowed a subtraction in the gltf crate (a panic with overflow checks on, as in
/// tests and debug builds).
#[test]
fn scene_files_name_only_regular_files_inside_their_directory() {
    let opts = LoadOptions::default();
    let root = tempfile::tempdir().unwrap();
    let dir = root.path().join("scene");
    std::fs::create_dir_all(dir.join("sub/deeper")).unwrap();
    let (json, bin) = gltf_parts();
    // The buffer file may be longer than declared: only the declared bytes are read.
    let mut long = bin.clone();
    long.extend([0u8; 100]);
    std::fs::write(dir.join("tri.bin"), &long).unwrap();
    std::fs::write(dir.join("sub/tri.bin"), &bin).unwrap();
    std::fs::write(root.path().join("outside.bin"), &bin).unwrap();
    std::os::unix::fs::symlink("/dev/zero", dir.join("zero.bin")).unwrap();
    std::os::unix::fs::symlink("../outside.bin", dir.join("link.bin")).unwrap();
    let load = |uri: &str| {
        let doc = json.replace(" URI", &format!(r#", "uri": "{uri}""#));
        Scene::load_gltf_slice(doc.as_bytes(), Some(&dir), Path::new("x.gltf"), &opts)
    };
    for good in [
        "tri.bin",
        "sub/tri.bin",
        "./sub/../tri.bin",
        "sub/deeper/../tri.bin",
    ] {
        assert_eq!(
            load(good)
                .unwrap_or_else(|e| panic!("{good}: {e}"))
                .triangle_count(),
            3
        );
    }
    for (bad, why) in [
        ("../outside.bin", "leaves the scene's directory"),
        ("sub/../../outside.bin", "leaves the scene's directory"),
        ("link.bin", "leaves the scene's directory"),
        ("zero.bin", "leaves the scene's directory"),
        ("/dev/zero", "absolute path"),
        ("sub", "not a regular file"),
    ] {
        let e = load(bad).unwrap_err();
        assert!(
            matches!(e, SceneError::Reference { .. })
                && e.to_string().contains(why)
                && e.to_string().contains(bad),
            "{bad}: {e}"
        );
    }
    // An OBJ's mtllib likewise; a missing one still only costs the material names.
    std::fs::write(root.path().join("m.mtl"), "newmtl red\nKd 1 0 0\n").unwrap();
    let obj = |mtl: &str| {
        let text = format!("mtllib {mtl}\nusemtl red\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n");
        Scene::load_obj_reader(text.as_bytes(), Some(&dir), Path::new("x.obj"), &opts)
    };
    for bad in ["../m.mtl", "/etc/passwd", "zero.bin"] {
        let e = obj(bad).unwrap_err();
        assert!(
            matches!(e, SceneError::Reference { .. }) && e.to_string().contains("mtllib"),
            "{bad}: {e}"
        );
    }
    assert_eq!(obj("missing.mtl").unwrap().objects()[0].material, None);
    // From a file the same: the scene's directory is its parent.
    let file = dir.join("x.gltf");
    std::fs::write(&file, json.replace(" URI", r#", "uri": "../outside.bin""#)).unwrap();
    assert!(matches!(
        Scene::load(&file, &opts),
        Err(SceneError::Reference { .. })
    ));
}

#[test]
fn issue_17_glb_declaring_less_than_its_header_is_an_error() {
    for length in [0u32, 1, 11] {
        let mut glb = b"glTF".to_vec();
        glb.extend_from_slice(&2u32.to_le_bytes());
        glb.extend_from_slice(&length.to_le_bytes());
        glb.extend_from_slice(b"\0\0\0\0JSON{}");
        let e =
            Scene::load_gltf_slice(&glb, None, Path::new("short.glb"), &LoadOptions::default()).unwrap_err();
        assert!(
            matches!(e, SceneError::GltfData { .. })
                && e.to_string().contains("less than the 12-byte header"),
            "{e}"
        );
    }
}

/// Issue 17, found by `fuzz/scene_gltf`: the gltf crate's validation indexed the accessors
/// with a primitive's POSITION index unchecked, a panic in release builds too.
#[test]
fn issue_17_gltf_position_accessor_out_of_range_is_an_error() {
    let json = r#"{"asset": {"version": "2.0"}, "accessors": [],
        "meshes": [{"primitives": [{"attributes": {"POSITION": 5}}]}]}"#;
    let e = Scene::load_gltf_slice(
        json.as_bytes(),
        None,
        Path::new("x.gltf"),
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(e, SceneError::GltfData { .. }) && e.to_string().contains("parser failed"),
        "{e}"
    );
}

/// Issue 17, found by `fuzz/scene_gltf`: a POSITION accessor of VEC2 (or indices that are
/// not unsigned scalars) reached the gltf crate's reader, which only `debug_assert`s that
/// the element size is what it reads.
/// `KHR_mesh_quantization` (gltfpack's and glTF-Transform's output): 8- and 16-bit positions,
/// normalized or not, placed by their node's transform, load as the float mesh they stand
/// for; an extension the loader does not read is still refused by name.
#[test]
fn quantized_gltf_positions_load_as_the_mesh_they_encode() {
    use base64::Engine;
    // One triangle (0, 0, 0), (1, 0, 0), (0, 1, 0) four ways: the component type, whether
    // normalized, the node's scale that brings it back, the bytes of one vertex's components
    // and the buffer view's stride (vertex attributes align to 4 bytes).
    /// Component type, normalized, node scale, each vertex's bytes, stride.
    type Case<'a> = (u32, bool, f32, [&'a [u8]; 3], usize);
    let cases: [Case; 4] = [
        (
            5123,
            false,
            1.0 / 1000.0,
            [
                &[0, 0, 0, 0, 0, 0],
                &[0xe8, 3, 0, 0, 0, 0],
                &[0, 0, 0xe8, 3, 0, 0],
            ],
            8,
        ),
        (
            5122,
            true,
            1.0,
            [
                &[0, 0, 0, 0, 0, 0],
                &[0xff, 0x7f, 0, 0, 0, 0],
                &[0, 0, 0xff, 0x7f, 0, 0],
            ],
            8,
        ),
        (5121, true, 1.0, [&[0, 0, 0], &[255, 0, 0], &[0, 255, 0]], 4),
        (5120, false, 0.01, [&[0, 0, 0], &[100, 0, 0], &[0, 100, 0]], 4),
    ];
    for (component, normalized, scale, vertices, stride) in cases {
        let mut bin = Vec::new();
        for v in vertices {
            bin.extend_from_slice(v);
            bin.resize(bin.len().div_ceil(stride) * stride, 0);
        }
        let len = bin.len();
        let uri = base64::engine::general_purpose::STANDARD.encode(&bin);
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, "extensionsUsed": ["KHR_mesh_quantization"],
            "extensionsRequired": ["KHR_mesh_quantization"],
            "buffers": [{{"byteLength": {len}, "uri": "data:application/octet-stream;base64,{uri}"}}],
            "bufferViews": [{{"buffer": 0, "byteLength": {len}, "byteStride": {stride}}}],
            "accessors": [{{"bufferView": 0, "componentType": {component}, "normalized": {normalized},
                "count": 3, "type": "VEC3", "min": [0, 0, 0], "max": [1, 1, 0]}}],
            "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}}}]}}],
            "nodes": [{{"mesh": 0, "scale": [{scale}, {scale}, {scale}], "translation": [0, 0, -2]}}]}}"#
        );
        let path = Path::new("quantized.gltf");
        let scene = Scene::load_gltf_slice(json.as_bytes(), None, path, &LoadOptions::default())
            .unwrap_or_else(|e| panic!("component type {component}: {e}"));
        assert_eq!(scene.triangle_count(), 1);
        let want = [
            Vec3::new(0.0, 0.0, -2.0),
            Vec3::new(1.0, 0.0, -2.0),
            Vec3::new(0.0, 1.0, -2.0),
        ];
        for (got, want) in scene.triangles()[0].iter().zip(want) {
            assert!(
                (*got - want).abs().max_element() < 1e-6,
                "component type {component}: {got} vs {want}"
            );
        }
    }
    let json = r#"{"asset": {"version": "2.0"}, "extensionsUsed": ["KHR_draco_mesh_compression"],
        "extensionsRequired": ["KHR_draco_mesh_compression"]}"#;
    let e = Scene::load_gltf_slice(
        json.as_bytes(),
        None,
        Path::new("d.gltf"),
        &LoadOptions::default(),
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "d.gltf: invalid glTF: extensionsRequired[0] = \"KHR_draco_mesh_compression\": Unsupported extension"
    );
}

#[test]
fn issue_17_gltf_accessors_of_the_wrong_type_are_errors() {
    let bin = base64::engine::general_purpose::STANDARD.encode([0u8; 36]);
    for (positions, indices) in [
        ("VEC2", "SCALAR\", \"componentType\": 5123"),
        ("VEC3", "VEC2\", \"componentType\": 5123"),
        ("VEC3", "SCALAR\", \"componentType\": 5126"),
    ] {
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, "buffers": [{{"byteLength": 36, "uri": "data:application/octet-stream;base64,{bin}"}}],
            "bufferViews": [{{"buffer": 0, "byteLength": 36}}],
            "accessors": [
                {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "{positions}", "min": [0, 0, 0], "max": [0, 0, 0]}},
                {{"bufferView": 0, "count": 3, "type": "{indices}}}],
            "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}}],
            "nodes": [{{"mesh": 0}}]}}"#
        );
        let e = Scene::load_gltf_slice(
            json.as_bytes(),
            None,
            Path::new("t.gltf"),
            &LoadOptions::default(),
        )
        .unwrap_err();
        assert!(
            matches!(e, SceneError::GltfData { .. }) && e.to_string().contains("holds"),
            "{positions} {indices}: {e}"
        );
    }
}

/// Issue 17, found by `fuzz/scene_gltf` in CI: an accessor of `count: 0` (glTF requires at
/// least one element) reached the gltf crate's reader, which works out the accessor's end
/// from `count - 1` unchecked, a panic where overflow checks are on. A buffer view that
/// strides less than its accessor's element is refused for the same reason (the reader
/// only `debug_assert`s it).
#[test]
fn issue_17_gltf_accessor_of_no_elements_or_overlapping_ones_is_an_error() {
    let opts = LoadOptions::default();
    let found = include_bytes!("data/fuzz/gltf-accessor-of-no-elements.gltf");
    let e = Scene::load_gltf_slice(found, None, Path::new("ci.gltf"), &opts).unwrap_err();
    assert!(
        matches!(e, SceneError::GltfData { .. }) && e.to_string().contains("no elements"),
        "{e}"
    );

    let bin = base64::engine::general_purpose::STANDARD.encode([0u8; 48]);
    for (position_count, index_count, stride, wanted) in [
        (0, 3, "", "no elements"),
        (3, 0, "", "no elements"),
        (3, 3, r#", "byteStride": 4"#, "strides 4 bytes"),
    ] {
        let json = format!(
            r#"{{"asset": {{"version": "2.0"}}, "buffers": [{{"byteLength": 48, "uri": "data:application/octet-stream;base64,{bin}"}}],
            "bufferViews": [{{"buffer": 0, "byteLength": 36{stride}}}, {{"buffer": 0, "byteOffset": 36, "byteLength": 12}}],
            "accessors": [
                {{"bufferView": 0, "componentType": 5126, "count": {position_count}, "type": "VEC3", "min": [0, 0, 0], "max": [0, 0, 0]}},
                {{"bufferView": 1, "componentType": 5125, "count": {index_count}, "type": "SCALAR"}}],
            "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}}],
            "nodes": [{{"mesh": 0}}]}}"#
        );
        let e = Scene::load_gltf_slice(json.as_bytes(), None, Path::new("t.gltf"), &opts).unwrap_err();
        assert!(
            matches!(e, SceneError::GltfData { .. }) && e.to_string().contains(wanted),
            "{position_count} {index_count} {stride:?}: {e}"
        );
    }
}

/// Issue 17, found by `fuzz/scene_obj`: tobj multiplied a face's normal index by 3
/// unchecked, a panic where overflow checks are on (tests, debug builds).
#[test]
fn issue_17_obj_huge_normal_index_is_an_error() {
    let obj = "v 0 0 0\nv 1 0 0\nv 0 1 0\nvn 0 0 1\nf 1//1 2//1 3//7000000000000000000\n";
    let e = Scene::load_obj_reader(obj.as_bytes(), None, Path::new("n.obj"), &LoadOptions::default())
        .unwrap_err();
    assert!(matches!(e, SceneError::Obj { .. }), "{e}");
}

#[test]
fn truncated_shared_files_fail_cleanly() {
    let Some(dir) = shared::data_dir_for_test("truncated_shared_files_fail_cleanly") else {
        return;
    };
    let bytes = std::fs::read(dir.join(SharedScene::CrytekSponza.relative_path())).unwrap();
    for frac in [0.0, 0.01, 0.5, 0.999] {
        let cut = (bytes.len() as f64 * frac) as usize;
        let r = Scene::load_gltf_slice(
            &bytes[..cut],
            None,
            Path::new("sponza.glb"),
            &LoadOptions::default(),
        );
        assert!(r.is_err(), "cut at {cut}");
    }
    let text = std::fs::read(dir.join(SharedScene::VanGoghRoom.relative_path())).unwrap();
    let r = Scene::load_gltf_slice(
        &text[..text.len() / 2],
        Some(&dir.join("van_gogh_room")),
        Path::new("vg.gltf"),
        &LoadOptions::default(),
    );
    assert!(matches!(r, Err(SceneError::Gltf { .. })), "{r:?}");
}
