//! Binary STL: the input is the triangle records (50 bytes each) after an 80-byte header and a
//! count that matches them, so every input takes the binary reader (detection is by size).
#![no_main]

use libfuzzer_sys::fuzz_target;

#[path = "mesh_build.rs"]
mod mesh_build;

fuzz_target!(|data: &[u8]| {
    let count = data.len() / 50;
    let mut file = vec![0u8; 80];
    file.extend_from_slice(&(count as u32).to_le_bytes());
    file.extend_from_slice(&data[..count * 50]);
    if let Ok(mesh) = levelset_grid::TriangleMesh::from_stl_reader(&file[..], "fuzz.stl") {
        mesh_build::build_and_slice(&mesh);
    }
});
