//! ASCII STL: any bytes through the STL reader (detection by content sends all but the rare
//! input whose size matches its binary count to the ASCII parser), seeded with ASCII files.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "mesh_build.rs"]
mod mesh_build;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = levelset_grid::TriangleMesh::from_stl_reader(data, "fuzz.stl") {
        mesh_build::build_and_slice(&mesh);
    }
});
