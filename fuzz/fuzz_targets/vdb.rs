//! .vdb files: any bytes through `LevelSetGrid::read_vdb` (the Rust pre-validator, then
//! OpenVDB's reader); a grid that reads is measured and sliced, as `lsg info` and `lsg slice`
//! would. OpenVDB's own code is not instrumented (Debian's build), but ASan's interceptors see
//! its memcpy and memset, where the heap overflows of issue 15 were.
#![no_main]

use levelset_grid::{Axis, CrossSection, LevelSetGrid};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    // read_vdb reads a path, as users call it: one scratch file per process, in memory where
    // /dev/shm is.
    thread_local! {
        static PATH: std::path::PathBuf = {
            let dir = std::path::Path::new("/dev/shm");
            let dir = if dir.is_dir() { dir.to_path_buf() } else { std::env::temp_dir() };
            dir.join(format!("lsg-fuzz-{}.vdb", std::process::id()))
        };
    }
    let path = PATH.with(|p| p.clone());
    std::fs::write(&path, data).expect("scratch file");
    let Ok(grid) = LevelSetGrid::read_vdb(&path, None) else {
        return;
    };
    let _ = grid.measure();
    if let Ok(Some((lo, hi))) = grid.world_bbox() {
        if let Ok(section) = CrossSection::new(&grid, Axis::Z, 0.5 * (lo.z + hi.z)) {
            let _ = section.polygons(0.0);
        }
    }
});
