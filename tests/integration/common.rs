//! Shared helpers: the real meshes in $LSG_MODELS, scaled as MODELS.md says.

use std::path::PathBuf;

use levelset_grid::TriangleMesh;

/// A development model: file name, scale to mm, whether it is watertight.
pub struct Model {
    pub file: &'static str,
    pub scale: f32,
    pub watertight: bool,
}

/// Every model in ../shared/models with its MODELS.md scale.
pub const MODELS: &[Model] = &[
    Model { file: "featuretype.stl", scale: 25.4, watertight: true },
    Model { file: "tray_bottom_1002.stl", scale: 1.0, watertight: true },
    Model { file: "spot.obj", scale: 50.0, watertight: true },
    Model { file: "goathead.obj", scale: 5.0, watertight: true },
    Model { file: "tolerance_test.stl", scale: 1.0, watertight: true },
    Model { file: "thin_wall_test.stl", scale: 1.0, watertight: true },
    Model { file: "calibration_cube.stl", scale: 1.0, watertight: true },
    Model { file: "bridge_spiral_test.stl", scale: 1.0, watertight: false },
    Model { file: "extra_surface_broken.stl", scale: 1.0, watertight: false },
    Model { file: "teapot.stl", scale: 1.0, watertight: false },
];

/// The models folder from LSG_MODELS, or None (tests that need it then skip, saying so).
pub fn models_dir() -> Option<PathBuf> {
    let dir = PathBuf::from(std::env::var_os("LSG_MODELS")?);
    dir.is_dir().then_some(dir)
}

/// Loads a model scaled to mm.
pub fn load(dir: &std::path::Path, m: &Model) -> TriangleMesh {
    let mesh = TriangleMesh::from_path(dir.join(m.file)).unwrap_or_else(|e| panic!("{}: {e}", m.file));
    if m.scale == 1.0 {
        mesh
    } else {
        mesh.scaled(m.scale).unwrap()
    }
}

/// A scratch directory for files a test writes.
pub fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("lsg-test-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}
