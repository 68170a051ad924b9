//! Issue 15 through the `lsg` binary: closed pipes, awkward output targets.

use std::path::PathBuf;
use std::process::{Command, Output, Stdio};

use glam::DVec3;
use levelset_grid::LevelSetGrid;

/// A fresh directory under the target's temp dir, removed first if it exists.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("lsg-hostile-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A small sphere as a .vdb file in `dir`.
fn sphere_vdb(dir: &std::path::Path) -> PathBuf {
    let vdb = dir.join("sphere.vdb");
    LevelSetGrid::sphere(DVec3::ZERO, 2.0, 0.2, 3.0)
        .unwrap()
        .write_vdb(&vdb)
        .unwrap();
    vdb
}

/// Runs lsg with its stdout a pipe whose reading end is already closed (`lsg … | head -c0`).
fn lsg_into_closed_pipe(args: &[&str]) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_lsg"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    child.wait_with_output().unwrap()
}

#[test]
fn a_closed_stdout_ends_quietly() {
    let dir = scratch("closed-stdout");
    let vdb = sphere_vdb(&dir);
    let vdb = vdb.to_str().unwrap();
    let demo = dir.join("demo");
    for args in [
        vec!["info", vdb],
        vec!["slice", vdb],
        vec!["path", vdb],
        vec!["demo", "--out", demo.to_str().unwrap()],
    ] {
        let out = lsg_into_closed_pipe(&args);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success(),
            "lsg {args:?}: {:?} {stderr}",
            out.status
        );
        assert!(stderr.is_empty(), "lsg {args:?}: {stderr}");
    }
}

/// Runs lsg and asserts that it succeeded, showing its stderr otherwise.
fn lsg_ok(args: &[&str]) -> Output {
    let out = Command::new(env!("CARGO_BIN_EXE_lsg"))
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "lsg {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

#[test]
fn outputs_onto_devices_and_fifos_are_written_not_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let dir = scratch("special-outputs");
    let vdb = sphere_vdb(&dir);
    let vdb = vdb.to_str().unwrap();

    lsg_ok(&["slice", vdb, "-o", "/dev/null"]);
    assert!(std::fs::metadata("/dev/null")
        .unwrap()
        .file_type()
        .is_char_device());

    let out = lsg_ok(&["slice", vdb, "--step", "1", "-o", "-"]);
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["layers"].as_array().unwrap().len(), 4);

    // A FIFO (named .vdb for convert, which insists on the extension) read by another thread.
    let fifo = dir.join("pipe.vdb");
    assert!(Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    for args in [
        vec!["slice", vdb, "--format", "json", "-o"],
        vec!["convert", vdb],
    ] {
        let reader = {
            let fifo = fifo.clone();
            std::thread::spawn(move || std::fs::read(fifo).unwrap())
        };
        let mut args = args.clone();
        args.push(fifo.to_str().unwrap());
        lsg_ok(&args);
        let bytes = reader.join().unwrap();
        let magic = if args[0] == "slice" {
            &b"{\"axis\""[..]
        } else {
            &[0x20, 0x42, 0x44, 0x56][..]
        };
        assert!(
            bytes.starts_with(magic),
            "lsg {args:?}: {} bytes",
            bytes.len()
        );
        assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    }
}

#[test]
fn long_error_messages_stay_one_short_line() {
    let dir = scratch("long-errors");
    let vdb = sphere_vdb(&dir);
    let name = "g".repeat(100_000);
    let out = Command::new(env!("CARGO_BIN_EXE_lsg"))
        .arg("info")
        .arg(&vdb)
        .args(["--grid", &name])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.len() < 1100 && stderr.trim_end().ends_with("..."),
        "{}",
        stderr.len()
    );
}

/// Memory that runs out inside OpenVDB's meshToVolume is an error, not an abort: the unwinding
/// after the first std::bad_alloc frees OpenVDB's partial trees, and Tree::clear allocates
/// (before cpp/memory.cc's reserve, 6 of these 10 builds ended in std::terminate). Each build
/// runs in its own lsg under an address-space limit (prlimit), with both sign routes.
#[test]
fn memory_running_out_in_openvdb_is_an_error_not_an_abort() {
    use std::os::unix::process::ExitStatusExt;
    if Command::new("prlimit").arg("--version").output().is_err() {
        panic!("prlimit (util-linux) is needed for this test");
    }
    let dir = scratch("oom");
    let stl = dir.join("cylinder.stl");
    levelset_grid::TriangleMesh::cylinder(glam::Vec3::ZERO, 10.0, 20.0, 256)
        .unwrap()
        .write_to_path(&stl)
        .unwrap();
    let out_vdb = dir.join("out.vdb");
    let mut out_of_memory = 0;
    for sign in ["flood", "exact"] {
        for mb in [200u64, 250, 300, 350, 400] {
            let _ = std::fs::remove_file(&out_vdb);
            let out = Command::new("prlimit")
                .arg(format!("--as={}", mb * 1_000_000))
                .arg(env!("CARGO_BIN_EXE_lsg"))
                .args(["convert", stl.to_str().unwrap(), out_vdb.to_str().unwrap()])
                .args(["--voxel", "0.03", "--sign", sign])
                .output()
                .unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_eq!(
                out.status.signal(),
                None,
                "{sign} at {mb} MB: killed by a signal: {stderr}"
            );
            if out.status.success() {
                continue;
            }
            assert_eq!(out.status.code(), Some(1), "{sign} at {mb} MB: {stderr}");
            assert!(
                stderr.starts_with("lsg: error: ") && stderr.lines().count() == 1,
                "{sign} at {mb} MB: not one error line: {stderr}"
            );
            out_of_memory += usize::from(stderr.contains("out of memory"));
            assert!(
                !out_vdb.exists(),
                "{sign} at {mb} MB: a file was left behind"
            );
        }
    }
    assert!(
        out_of_memory >= 4,
        "only {out_of_memory} builds ran out of memory: the limits no longer reach OpenVDB"
    );
}
