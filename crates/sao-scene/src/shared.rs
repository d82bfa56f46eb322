//! The project's real test scenes (`shared/data`, found through `SAO_DATA_DIR`): where each
//! file is, how to load it in metres, its documented triangle count and a good camera.
//!
//! ```no_run
//! use sao_scene::shared::SharedScene;
//! let dir = sao_scene::shared::data_dir().expect("set SAO_DATA_DIR");
//! let sponza = SharedScene::CrytekSponza.load(&dir)?; // metres, banner left out
//! let camera = SharedScene::CrytekSponza.camera().unwrap(); // the atrium
//! # Ok::<(), sao_scene::SceneError>(())
//! ```

use std::path::{Path, PathBuf};

use crate::camera::Camera;
use crate::error::Result;
use crate::scene::{LoadOptions, Scene};

/// The environment variable that points at the shared data folder.
pub const DATA_DIR_VAR: &str = "SAO_DATA_DIR";

/// The environment variable that, set to `1`, makes tests fail instead of skip when the
/// shared data folder is absent (CI sets it, so a lost `SAO_DATA_DIR` cannot pass silently).
pub const REQUIRE_DATA_VAR: &str = "SAO_REQUIRE_DATA";

/// `$SAO_DATA_DIR` as a path, if set and non-empty.
pub fn data_dir() -> Option<PathBuf> {
    std::env::var_os(DATA_DIR_VAR)
        .filter(|v| !v.is_empty())
        .map(PathBuf::from)
}

/// The data folder for a test that needs it; `what` names the test (or what it reads) in
/// the messages.
///
/// - `SAO_DATA_DIR` set to a directory: that directory.
/// - Unset or empty: prints `skipped <what>: SAO_DATA_DIR is unset ...` on stderr (which
///   `cargo test` shows only with `--nocapture`) and returns `None`, unless
///   `SAO_REQUIRE_DATA=1`, where it panics.
/// - Set but not a directory: panics, since setting it asks for the data tests and a wrong
///   path must not pass as a skip.
///
/// ```no_run
/// // In a test:
/// let Some(dir) = sao_scene::shared::data_dir_for_test("loading sponza") else { return };
/// # let _ = dir;
/// ```
pub fn data_dir_for_test(what: &str) -> Option<PathBuf> {
    let required = std::env::var_os(REQUIRE_DATA_VAR).is_some_and(|v| v == "1");
    let Some(dir) = data_dir() else {
        assert!(
            !required,
            "{REQUIRE_DATA_VAR}=1 but {DATA_DIR_VAR} is unset: {what} needs the shared data \
             folder (point {DATA_DIR_VAR} at shared/data)"
        );
        eprintln!(
            "skipped {what}: {DATA_DIR_VAR} is unset (point it at shared/data; \
             {REQUIRE_DATA_VAR}=1 makes this a failure)"
        );
        return None;
    };
    assert!(
        dir.is_dir(),
        "{DATA_DIR_VAR}={} is not a directory: {what} needs the shared data folder",
        dir.display()
    );
    Some(dir)
}

/// Sponza's floating banner node, left out of the canonical 262,267-triangle scene.
pub const SPONZA_BANNER: &str = "16___Default";

/// One of the scenes in the shared data folder.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SharedScene {
    /// Crytek Sponza (centimetres in the file; loaded in metres without the banner).
    CrytekSponza,
    /// The van Gogh room (metres; the root node rotates it −90° about X, which the loader
    /// applies).
    VanGoghRoom,
    /// The Cornell box (millimetres; loaded in metres), quads and negative indices.
    CornellBox,
    /// The Stanford bunny (metres; [`SharedScene::load`] adds a ground plane under it).
    StanfordBunny,
    /// Blender's Suzanne, off the origin.
    Suzanne,
}

impl SharedScene {
    /// All of them.
    pub const ALL: [SharedScene; 5] = [
        SharedScene::CrytekSponza,
        SharedScene::VanGoghRoom,
        SharedScene::CornellBox,
        SharedScene::StanfordBunny,
        SharedScene::Suzanne,
    ];

    /// A short lower-case name (`sponza`, `van-gogh`, `cornell`, `bunny`, `suzanne`).
    pub fn name(self) -> &'static str {
        match self {
            SharedScene::CrytekSponza => "sponza",
            SharedScene::VanGoghRoom => "van-gogh",
            SharedScene::CornellBox => "cornell",
            SharedScene::StanfordBunny => "bunny",
            SharedScene::Suzanne => "suzanne",
        }
    }

    /// The scene whose [`SharedScene::name`] is `name`.
    pub fn from_name(name: &str) -> Option<SharedScene> {
        SharedScene::ALL.into_iter().find(|s| s.name() == name)
    }

    /// The file, relative to the data folder.
    pub fn relative_path(self) -> &'static str {
        match self {
            SharedScene::CrytekSponza => "crytek_sponza/sponza.glb",
            SharedScene::VanGoghRoom => "van_gogh_room/scene_notex.gltf",
            SharedScene::CornellBox => "cornell_box/cornell_box.obj",
            SharedScene::StanfordBunny => "stanford_bunny/stanford-bunny.obj",
            SharedScene::Suzanne => "suzanne/suzanne.obj",
        }
    }

    /// Triangles in the whole file, as the data README documents them.
    pub fn file_triangle_count(self) -> usize {
        match self {
            SharedScene::CrytekSponza => 279_163,
            SharedScene::VanGoghRoom => 11_272,
            SharedScene::CornellBox => 36,
            SharedScene::StanfordBunny => 69_451,
            SharedScene::Suzanne => 968,
        }
    }

    /// Scale from file units to metres.
    pub fn scale(self) -> f32 {
        match self {
            SharedScene::CrytekSponza => 0.01,
            SharedScene::CornellBox => 0.001,
            _ => 1.0,
        }
    }

    /// Options that load it in metres (and, for Sponza, without the banner).
    pub fn load_options(self) -> LoadOptions {
        let options = LoadOptions::scaled(self.scale());
        match self {
            SharedScene::CrytekSponza => options.excluding(SPONZA_BANNER),
            _ => options,
        }
    }

    /// Loads it from `data_dir` with [`SharedScene::load_options`]; the bunny gets a ground
    /// plane at its lowest point.
    pub fn load(self, data_dir: &Path) -> Result<Scene> {
        let mut scene = Scene::load(&data_dir.join(self.relative_path()), &self.load_options())?;
        if self == SharedScene::StanfordBunny {
            let y = scene.bounds().map_or(0.0, |(lo, _)| lo.y);
            scene.add_ground_plane(y, 1.0);
        }
        Ok(scene)
    }

    /// The data README's camera, in metres (Sponza: the atrium view; Suzanne has none).
    pub fn camera(self) -> Option<Camera> {
        let c = match self {
            SharedScene::CrytekSponza => Camera::look_at([0.0, 1.2, 0.4], [-10.0, 2.0, 0.4], 75.0),
            SharedScene::VanGoghRoom => Camera::look_at([0.0, 1.5, 5.6], [0.0, 1.0, 0.0], 65.0),
            SharedScene::CornellBox => Camera {
                near: 0.05,
                far: 10.0,
                ..Camera::look_at([0.278, 0.273, -0.8], [0.278, 0.273, 0.0], 39.31)
            },
            SharedScene::StanfordBunny => Camera {
                near: 0.01,
                far: 10.0,
                ..Camera::look_at([-0.016, 0.11, 0.45], [-0.016, 0.11, 0.0], 30.0)
            },
            SharedScene::Suzanne => return None,
        };
        Some(c)
    }

    /// Sponza's second README view, through the arch: eye (12, 1.6, 0.4) → (−10, 4.2, 0.4),
    /// fov 60°.
    pub fn sponza_arch_camera() -> Camera {
        Camera::look_at([12.0, 1.6, 0.4], [-10.0, 4.2, 0.4], 60.0)
    }

    /// An SAO radius that suits the scene's size, metres (used by docs/QUALITY.md).
    pub fn suggested_radius(self) -> f32 {
        match self {
            SharedScene::CrytekSponza => 1.0,
            SharedScene::VanGoghRoom => 0.5,
            SharedScene::CornellBox => 0.1,
            SharedScene::StanfordBunny => 0.02,
            SharedScene::Suzanne => 0.3,
        }
    }
}
