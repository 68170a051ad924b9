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
    Model {
        file: "featuretype.stl",
        scale: 25.4,
        watertight: true,
    },
    Model {
        file: "tray_bottom_1002.stl",
        scale: 1.0,
        watertight: true,
    },
    Model {
        file: "spot.obj",
        scale: 50.0,
        watertight: true,
    },
    Model {
        file: "goathead.obj",
        scale: 5.0,
        watertight: true,
    },
    Model {
        file: "tolerance_test.stl",
        scale: 1.0,
        watertight: true,
    },
    Model {
        file: "thin_wall_test.stl",
        scale: 1.0,
        watertight: true,
    },
    Model {
        file: "calibration_cube.stl",
        scale: 1.0,
        watertight: true,
    },
    Model {
        file: "bridge_spiral_test.stl",
        scale: 1.0,
        watertight: false,
    },
    Model {
        file: "extra_surface_broken.stl",
        scale: 1.0,
        watertight: false,
    },
    Model {
        file: "teapot.stl",
        scale: 1.0,
        watertight: false,
    },
];

/// Reports that a test's data is missing: the test then skips, saying so, unless
/// LSG_REQUIRE_MODELS=1 (set by CI), which makes missing data a failure rather than a pass.
pub fn missing(what: &str) {
    let required = std::env::var_os("LSG_REQUIRE_MODELS").is_some_and(|v| v == "1");
    assert!(!required, "{what}, and LSG_REQUIRE_MODELS=1 requires it");
    eprintln!("{what}: skipping");
}

/// The models folder from LSG_MODELS, or None after [`missing`].
pub fn models_dir() -> Option<PathBuf> {
    let dir = std::env::var_os("LSG_MODELS")
        .map(PathBuf::from)
        .filter(|d| d.is_dir());
    if dir.is_none() {
        missing("LSG_MODELS does not name a folder of models");
    }
    dir
}

/// Loads a model scaled to mm.
pub fn load(dir: &std::path::Path, m: &Model) -> TriangleMesh {
    let mesh =
        TriangleMesh::from_path(dir.join(m.file)).unwrap_or_else(|e| panic!("{}: {e}", m.file));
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

/// A closed UV sphere of `radius` around the origin, `stacks` × `slices` facets, wound
/// counter-clockwise seen from outside.
pub fn uv_sphere(radius: f32, stacks: u32, slices: u32) -> (Vec<glam::Vec3>, Vec<[u32; 3]>) {
    use glam::Vec3;
    use std::f32::consts::{PI, TAU};
    let mut v = vec![Vec3::Z * radius, -Vec3::Z * radius];
    for i in 1..stacks {
        let theta = PI * i as f32 / stacks as f32;
        for j in 0..slices {
            let phi = TAU * j as f32 / slices as f32;
            v.push(
                radius
                    * Vec3::new(
                        theta.sin() * phi.cos(),
                        theta.sin() * phi.sin(),
                        theta.cos(),
                    ),
            );
        }
    }
    let ring = |i: u32, j: u32| 2 + (i - 1) * slices + j % slices;
    let mut t = Vec::new();
    for j in 0..slices {
        t.push([0, ring(1, j), ring(1, j + 1)]);
        t.push([ring(stacks - 1, j), 1, ring(stacks - 1, j + 1)]);
    }
    for i in 1..stacks - 1 {
        for j in 0..slices {
            let (a, b, c, d) = (
                ring(i, j),
                ring(i, j + 1),
                ring(i + 1, j),
                ring(i + 1, j + 1),
            );
            t.push([a, c, d]);
            t.push([a, d, b]);
        }
    }
    (v, t)
}

/// A binary STL file for `triangles` (each three corners), zero normals and header, as bytes
/// (tests cut and corrupt them).
pub fn binary_stl(triangles: &[[glam::Vec3; 3]]) -> Vec<u8> {
    let facets = triangles.iter().map(|t| stl_io::Triangle {
        normal: stl_io::Normal::new([0.0; 3]),
        vertices: t.map(|p| stl_io::Vertex::new(p.to_array())),
    });
    let mut out = Vec::new();
    stl_io::write_stl(&mut out, facets).unwrap();
    out
}

/// A closed axis-aligned box mesh from `lo` to `hi`, wound counter-clockwise seen from
/// outside.
pub fn cuboid(lo: glam::Vec3, hi: glam::Vec3) -> (Vec<glam::Vec3>, Vec<[u32; 3]>) {
    let v: Vec<glam::Vec3> = (0..8)
        .map(|i| {
            glam::Vec3::new(
                if i & 1 == 0 { lo.x } else { hi.x },
                if i & 2 == 0 { lo.y } else { hi.y },
                if i & 4 == 0 { lo.z } else { hi.z },
            )
        })
        .collect();
    let quads = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let t = quads
        .iter()
        .flat_map(|q| [[q[0], q[1], q[2]], [q[0], q[2], q[3]]])
        .collect();
    (v, t)
}
