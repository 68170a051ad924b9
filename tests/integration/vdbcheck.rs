//! The .vdb check before OpenVDB reads (src/vdb_validate.rs, issue 15): valid files from our
//! writer (with and without grid offsets) and from pyopenvdb (blosc, half floats, several
//! grids, other grid types) still load with the same values, and the kept corpus of hostile
//! mutants (tests/data/vdb-mutants) ends in clean errors or correct grids.

use glam::{DVec3, IVec3};
use levelset_grid::{Error, LevelSetGrid};

use crate::common::{missing, scratch};

fn probes() -> Vec<IVec3> {
    let mut v = Vec::new();
    for i in -12..=12 {
        v.push(IVec3::new(i, 0, 0));
        v.push(IVec3::new(0, i, 1));
        v.push(IVec3::new(2, -1, i));
    }
    v
}

fn same(a: &LevelSetGrid, b: &LevelSetGrid) {
    assert_eq!(a.active_voxel_count(), b.active_voxel_count());
    assert_eq!(a.background(), b.background());
    assert_eq!(
        a.values_at(&probes()).unwrap(),
        b.values_at(&probes()).unwrap()
    );
}

/// A new FIFO `name` in `dir`, or None after [`missing`] where mkfifo is not available.
fn fifo(dir: &std::path::Path, name: &str) -> Option<std::path::PathBuf> {
    let path = dir.join(name);
    let _ = std::fs::remove_file(&path);
    let made = std::process::Command::new("mkfifo").arg(&path).status();
    if made.is_ok_and(|s| s.success()) {
        Some(path)
    } else {
        missing("mkfifo is not available");
        None
    }
}

#[test]
fn a_vdb_written_without_grid_offsets_reads_back() {
    // Devices and FIFOs are written without offsets (a stream cannot seek back to them).
    let dir = scratch("vdbcheck-fifo");
    let Some(fifo) = fifo(&dir, "pipe.vdb") else {
        return;
    };
    let g = LevelSetGrid::sphere(DVec3::new(0.1, 0.0, -0.2), 2.0, 0.2, 3.0).unwrap();
    let reader = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::read(fifo).unwrap())
    };
    g.write_vdb(&fifo).unwrap();
    let bytes = reader.join().unwrap();
    assert_eq!(bytes[20], 0, "the header says: no grid offsets");
    let path = dir.join("streamed.vdb");
    std::fs::write(&path, &bytes).unwrap();
    same(&LevelSetGrid::read_vdb(&path, None).unwrap(), &g);
}

#[test]
fn a_vdb_reads_from_a_fifo_and_from_a_path_that_is_not_utf8() {
    // The checked bytes are the bytes OpenVDB reads: the file is read once, so a pipe works,
    // and the path is never handed to C++ as text.
    use std::os::unix::ffi::OsStrExt;
    let dir = scratch("vdbcheck-read-once");
    let g = LevelSetGrid::sphere(DVec3::new(0.1, 0.0, -0.2), 2.0, 0.2, 3.0).unwrap();
    let plain = dir.join("sphere.vdb");
    g.write_vdb(&plain).unwrap();
    let bytes = std::fs::read(&plain).unwrap();

    let odd = dir.join(std::ffi::OsStr::from_bytes(b"w\xfcrfel.vdb"));
    std::fs::write(&odd, &bytes).unwrap();
    same(&LevelSetGrid::read_vdb(&odd, None).unwrap(), &g);

    let Some(fifo) = fifo(&dir, "in.vdb") else {
        return;
    };
    let writer = {
        let fifo = fifo.clone();
        std::thread::spawn(move || std::fs::write(fifo, bytes).unwrap())
    };
    let read = LevelSetGrid::read_vdb(&fifo, None);
    writer.join().unwrap();
    same(&read.unwrap(), &g);
}

/// Runs `script` with /usr/bin/python3 and pyopenvdb, `dir` as argv[1]; false when missing.
fn python(script: &str, dir: &std::path::Path) -> bool {
    let probe = std::process::Command::new("/usr/bin/python3")
        .args(["-c", "import pyopenvdb"])
        .output();
    if !probe.as_ref().is_ok_and(|o| o.status.success()) {
        missing("python3 with pyopenvdb is not available (Debian: python3-openvdb)");
        return false;
    }
    let out = std::process::Command::new("/usr/bin/python3")
        .args(["-c", script, dir.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    true
}

#[test]
fn pyopenvdb_files_pass_the_check_and_read_the_same() {
    let dir = scratch("vdbcheck-pyopenvdb");
    let script = "import sys, pyopenvdb as vdb\n\
        d = sys.argv[1]\n\
        def ls(name):\n\
        \x20   g = vdb.createLevelSetSphere(radius=2.0, center=(0.1, 0.0, -0.2), voxelSize=0.2, halfWidth=3.0)\n\
        \x20   g.name = name\n\
        \x20   return g\n\
        vdb.write(d + '/blosc.vdb', grids=[ls('ls')])\n\
        h = ls('ls')\n\
        h['is_saved_as_half_float'] = True\n\
        vdb.write(d + '/half.vdb', grids=[h])\n\
        v = vdb.Vec3SGrid()\n\
        v.name = 'velocity'\n\
        v.fill((-40, -40, -40), (40, 40, 40), (1.0, 2.0, 3.0))\n\
        f = vdb.FloatGrid()\n\
        f.name = 'density'\n\
        f.fill((0, 0, 0), (30, 30, 30), 0.5)\n\
        vdb.write(d + '/mixed.vdb', grids=[v, f, ls('ls')])\n\
        vdb.write(d + '/twice.vdb', grids=[ls('ls'), ls('ls')])\n";
    if !python(script, &dir) {
        return;
    }
    let blosc = LevelSetGrid::read_vdb(dir.join("blosc.vdb"), None).unwrap();
    assert!(blosc.active_voxel_count() > 1000);
    // (Two grids of one name are stored as "ls[0]" and "ls[1]": twice.vdb is read unnamed.)
    for (file, name) in [
        ("half.vdb", Some("ls")),
        ("mixed.vdb", Some("ls")),
        ("twice.vdb", None),
    ] {
        let g =
            LevelSetGrid::read_vdb(dir.join(file), name).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(g.active_voxel_count(), blosc.active_voxel_count(), "{file}");
        let (a, b) = (
            g.values_at(&probes()).unwrap(),
            blosc.values_at(&probes()).unwrap(),
        );
        for (x, y) in a.iter().zip(&b) {
            // Half floats keep 11 significant bits.
            let tol = if file == "half.vdb" { 1e-3 } else { 0.0 };
            assert!((x - y).abs() <= tol, "{file}: {x} vs {y}");
        }
    }
    // The first float level set of a file whose first grids are of other kinds.
    let g = LevelSetGrid::read_vdb(dir.join("mixed.vdb"), None).unwrap();
    assert_eq!(g.active_voxel_count(), blosc.active_voxel_count());
}

#[test]
fn the_kept_hostile_mutants_end_in_clean_errors_or_correct_grids() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/vdb-mutants");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "vdb"))
        .collect();
    files.sort();
    assert!(files.len() >= 10, "the corpus is in {}", dir.display());
    let (mut read, mut refused) = (0, 0);
    for f in &files {
        match LevelSetGrid::read_vdb(f, None) {
            Ok(g) => {
                // A mutant that reads is a usable level set: it slices without a panic.
                assert!(g.background().is_finite() && g.background() > 0.0);
                let _ = g.values_at(&probes()).unwrap();
                read += 1;
            }
            Err(Error::Format { reason, .. }) => {
                assert!(
                    reason.len() < 400,
                    "{}: a one-line error: {reason}",
                    f.display()
                );
                refused += 1;
            }
            Err(e) => panic!("{}: not a format error: {e:?}", f.display()),
        }
    }
    println!("{} mutants: {read} read, {refused} refused", files.len());
}

#[test]
fn openvdb_warnings_go_to_stderr_not_stdout() {
    // Run in a child process (this test binary again) to capture its file descriptors.
    const MESSAGE: &str = "lsg test warning 7f3a";
    if std::env::var_os("LSG_WARNING_CHILD").is_some() {
        LevelSetGrid::sphere(DVec3::ZERO, 1.0, 0.2, 3.0).unwrap();
        levelset_grid::log_openvdb_warning(MESSAGE);
        return;
    }
    let out = std::process::Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "vdbcheck::openvdb_warnings_go_to_stderr_not_stdout",
            "--nocapture",
            "--test-threads=1",
        ])
        .env("LSG_WARNING_CHILD", "1")
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stdout}{stderr}");
    // libopenvdb's logger printed to stdout (its console appender's default) before.
    assert!(!stdout.contains(MESSAGE), "stdout: {stdout}");
    assert!(stderr.contains(MESSAGE), "stderr: {stderr}");
}
