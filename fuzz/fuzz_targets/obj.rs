//! Wavefront OBJ: any bytes through the OBJ reader.
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "mesh_build.rs"]
mod mesh_build;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = levelset_grid::TriangleMesh::from_obj_reader(data, "fuzz.obj") {
        mesh_build::build_and_slice(&mesh);
    }
});
