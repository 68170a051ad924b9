//! End-to-end tests of the `lsg` binary.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use glam::Vec3;
use levelset_grid::TriangleMesh;
use serde_json::Value;

fn lsg(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_lsg"))
        .args(args)
        .output()
        .expect("the lsg binary runs")
}

/// Runs lsg and asserts that it succeeded, showing its stderr otherwise.
fn lsg_ok(args: &[&str]) -> Output {
    let out = lsg(args);
    assert!(
        out.status.success(),
        "lsg {args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn read_json(path: &Path) -> Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// A fresh directory under the target's temp dir, removed first if it exists.
fn scratch(name: &str) -> PathBuf {
    let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("lsg-cli-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes `mesh` as a binary STL.
fn write_stl(mesh: &TriangleMesh, path: &Path) {
    let facets = mesh.triangles().iter().map(|t| {
        let [a, b, c] = t.map(|i| mesh.vertices()[i as usize]);
        stl_io::Triangle {
            normal: stl_io::Normal::new((b - a).cross(c - a).normalize_or_zero().to_array()),
            vertices: [a, b, c].map(|p| stl_io::Vertex::new(p.to_array())),
        }
    });
    stl_io::write_stl(&mut std::fs::File::create(path).unwrap(), facets).unwrap();
}

/// A cylinder of radius 5 and height 10 standing on z = 0, as an STL file in `dir`.
fn cylinder_stl(dir: &Path) -> PathBuf {
    let mesh = TriangleMesh::cylinder(Vec3::ZERO, 5.0, 10.0, 64).unwrap();
    let path = dir.join("cylinder.stl");
    write_stl(&mesh, &path);
    path
}

/// `lsg check` with a 4 mm ball and a 12:20 holder, verdicts to `out`; asserts success.
fn check_with_holder(stl: &Path, poses: &Path, out: &Path) -> Output {
    lsg_ok(&[
        "check",
        stl.to_str().unwrap(),
        "--tool",
        "ball:4:20",
        "--holder",
        "12:20",
        "--poses",
        poses.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ])
}

fn keys(v: &Value) -> BTreeSet<&str> {
    v.as_object()
        .expect("an object")
        .keys()
        .map(String::as_str)
        .collect()
}

fn signed_area(ring: &[Value]) -> f64 {
    let p: Vec<(f64, f64)> = ring
        .iter()
        .map(|q| {
            (
                q[0].as_f64().expect("a number"),
                q[1].as_f64().expect("a number"),
            )
        })
        .collect();
    0.5 * (0..p.len())
        .map(|i| {
            let (a, b) = (p[i], p[(i + 1) % p.len()]);
            a.0 * b.1 - b.0 * a.1
        })
        .sum::<f64>()
}

/// Checks the slice JSON's exact key sets and ring rules; returns (layers, rings).
fn check_slice_json(v: &Value, axis: &str) -> (usize, usize) {
    assert_eq!(
        keys(v),
        BTreeSet::from(["axis", "voxel_size", "level", "layers"])
    );
    assert_eq!(v["axis"], axis);
    assert!(v["voxel_size"].as_f64().unwrap() > 0.0);
    let layers = v["layers"].as_array().unwrap();
    let mut rings = 0;
    for l in layers {
        assert_eq!(keys(l), BTreeSet::from(["position", "contours"]));
        assert!(l["position"].as_f64().unwrap().is_finite());
        for ring in l["contours"].as_array().unwrap() {
            let ring = ring.as_array().unwrap();
            assert!(ring.len() >= 3);
            assert_ne!(ring.first(), ring.last(), "first point repeated");
            assert!(ring.iter().all(|p| p.as_array().unwrap().len() == 2));
            rings += 1;
        }
    }
    (layers.len(), rings)
}

fn assert_one_line_error(out: &Output) {
    assert!(
        !out.status.success(),
        "expected failure, got {:?}",
        out.status
    );
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(err.lines().count(), 1, "stderr: {err}");
    assert!(err.starts_with("lsg: error: "), "stderr: {err}");
    assert!(!err.contains("panicked"), "stderr: {err}");
}

#[test]
fn demo_writes_its_files() {
    let dir = scratch("demo");
    let out = lsg_ok(&["demo", "--out", dir.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    for figure in [
        "voxel size:",
        "active voxels:",
        "memory:",
        "world bbox:",
        "build time:",
    ] {
        assert!(text.contains(figure), "missing {figure} in {text}");
    }
    for f in [
        "demo.vdb",
        "slices.json",
        "slices.svg",
        "path.json",
        "path.svg",
    ] {
        assert!(dir.join(f).is_file(), "{f} missing");
        assert!(!dir.join(format!("{f}.partial")).exists());
    }
    let v: Value = read_json(&dir.join("slices.json"));
    let (layers, rings) = check_slice_json(&v, "z");
    assert_eq!(layers, 60); // 18 mm at 0.3 mm
    assert!(rings >= layers);
    let p: Value = read_json(&dir.join("path.json"));
    assert_eq!(p["axis"], "y");
    assert_eq!(p["layers"].as_array().unwrap().len(), 41); // y = -20..20 every 1 mm
    let svg = std::fs::read_to_string(dir.join("slices.svg")).unwrap();
    assert!(svg.starts_with("<svg") && svg.contains("class=\"hole\"") && svg.contains("scale-bar"));
    // The .vdb reads back.
    let info = lsg_ok(&["info", dir.join("demo.vdb").to_str().unwrap()]);
    assert!(String::from_utf8_lossy(&info.stdout).contains("demo_part"));
    // The hybrid cell: the finished part within 1 % of the design, a closed STL, a picture of
    // every round.
    let line = text
        .lines()
        .find(|l| l.contains("against the design's"))
        .unwrap_or_else(|| panic!("no cell result in {text}"));
    let percent: f64 = line
        .split('(')
        .nth(1)
        .and_then(|t| t.split(" %").next())
        .and_then(|t| t.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    assert!(percent.abs() < 1.0, "{line}");
    let stl = TriangleMesh::from_path(dir.join("cell-finished.stl")).unwrap();
    assert!(stl.is_closed());
    assert!(dir.join("cell-round-0.svg").is_file());
}

#[test]
fn slice_stl_rings_are_closed_and_wound() {
    let dir = scratch("slice");
    let stl = cylinder_stl(&dir);
    let json = dir.join("c.json");
    lsg_ok(&[
        "slice",
        stl.to_str().unwrap(),
        "--step",
        "0.5",
        "-o",
        json.to_str().unwrap(),
    ]);
    let v: Value = read_json(&json);
    let (layers, rings) = check_slice_json(&v, "z");
    assert_eq!(layers, 20);
    assert_eq!(rings, 20);
    let first = &v["layers"][0];
    assert!((first["position"].as_f64().unwrap() - 0.25).abs() < 1e-9);
    for l in v["layers"].as_array().unwrap() {
        let ring = l["contours"][0].as_array().unwrap();
        let area = signed_area(ring);
        assert!(area < 0.0, "outer ring must be clockwise, area {area}");
        let expect = 0.5 * 64.0 * 25.0 * (std::f64::consts::TAU / 64.0).sin();
        assert!(
            (-area - expect).abs() < 0.02 * expect,
            "area {area} vs {expect}"
        );
    }
    // --every and --from/--to; to stdout, quiet on stderr when piped.
    let out = lsg_ok(&[
        "slice",
        stl.to_str().unwrap(),
        "--every",
        "10",
        "--from",
        "1",
        "--to",
        "9",
    ]);
    assert!(out.status.success());
    assert!(
        out.stderr.is_empty(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let pos: Vec<f64> = v["layers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|l| l["position"].as_f64().unwrap())
        .collect();
    assert_eq!(pos.len(), 4, "{pos:?}"); // 2, 4, 6, 8
                                         // SVG by extension.
    let svg = dir.join("c.svg");
    lsg_ok(&[
        "slice",
        stl.to_str().unwrap(),
        "--step",
        "1",
        "-o",
        svg.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&svg).unwrap();
    assert!(text.starts_with("<svg") && text.matches("class=\"layer\"").count() == 10);
}

/// The largest distance of a slice's ring points from the z axis.
fn max_radius(v: &Value) -> f64 {
    v["layers"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|l| l["contours"].as_array().unwrap())
        .flat_map(|r| r.as_array().unwrap())
        .map(|p| p[0].as_f64().unwrap().hypot(p[1].as_f64().unwrap()))
        .fold(0.0, f64::max)
}

/// A hexagonal prism's corners (the faces turn by 60°) are kept by default, cut with
/// `--no-corners`, and cut with a feature angle above the turn.
#[test]
fn slice_corners_follow_the_feature_options() {
    let dir = scratch("slice-corners");
    // Turned so that no corner lies on a voxel plane, where a crossing would hit it exactly.
    let mesh = TriangleMesh::cylinder(Vec3::ZERO, 5.0, 10.0, 6)
        .unwrap()
        .rotated(glam::Quat::from_rotation_z(0.1))
        .unwrap();
    let stl = dir.join("hexagon.stl");
    write_stl(&mesh, &stl);
    let slice = |extra: &[&str]| -> Value {
        let mut args = vec!["slice", stl.to_str().unwrap(), "--step", "2"];
        args.extend_from_slice(extra);
        serde_json::from_slice(&lsg_ok(&args).stdout).unwrap()
    };
    let (corners, plain, above) = (
        slice(&[]),
        slice(&["--no-corners"]),
        slice(&["--feature-angle", "70"]),
    );
    let h = corners["voxel_size"].as_f64().unwrap();
    assert!(
        (max_radius(&corners) - 5.0).abs() < 0.3 * h,
        "{}",
        max_radius(&corners)
    );
    let points = |v: &Value| -> usize {
        v["layers"]
            .as_array()
            .unwrap()
            .iter()
            .flat_map(|l| l["contours"].as_array().unwrap())
            .map(|r| r.as_array().unwrap().len())
            .sum()
    };
    let (_, rings) = check_slice_json(&plain, "z");
    assert!(
        points(&corners) >= points(&plain) + 6 * rings,
        "{} points with corners, {} without, {rings} rings",
        points(&corners),
        points(&plain)
    );
    assert!(
        max_radius(&plain) < max_radius(&corners),
        "{}",
        max_radius(&plain)
    );
    assert_eq!(above, plain);
}

#[test]
fn slice_calibration_cube_when_available() {
    let Some(models) = std::env::var_os("LSG_MODELS") else {
        // As the library's model tests: under LSG_REQUIRE_MODELS=1 (CI) missing is a failure.
        let required = std::env::var_os("LSG_REQUIRE_MODELS").is_some_and(|v| v == "1");
        assert!(
            !required,
            "LSG_MODELS is not set, and LSG_REQUIRE_MODELS=1 requires it"
        );
        eprintln!("LSG_MODELS is not set: skipping");
        return;
    };
    let cube = Path::new(&models).join("calibration_cube.stl");
    let out = lsg_ok(&["slice", cube.to_str().unwrap(), "--step", "0.3"]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    let (layers, _) = check_slice_json(&v, "z");
    assert_eq!(layers, 67);
}

#[test]
fn convert_then_info() {
    let dir = scratch("convert");
    let stl = cylinder_stl(&dir);
    let vdb = dir.join("c.vdb");
    lsg_ok(&[
        "convert",
        stl.to_str().unwrap(),
        vdb.to_str().unwrap(),
        "--voxel",
        "0.25",
        "--half-width",
        "2",
    ]);
    assert!(vdb.is_file());
    let out = lsg_ok(&["info", vdb.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("voxel size:     0.25"), "{text}");
    assert!(text.contains("half width:     2 voxels"), "{text}");
    for figure in [
        "active voxels:",
        "leaf nodes:",
        "memory:",
        "index bbox:",
        "world bbox:",
    ] {
        assert!(text.contains(figure), "{text}");
    }
    let out = lsg_ok(&["info", stl.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.contains("triangles:      256") && text.contains("closed:         yes"),
        "{text}"
    );
    // Slicing the .vdb works too.
    let out = lsg_ok(&["slice", vdb.to_str().unwrap(), "--step", "1"]);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(check_slice_json(&v, "z").0 >= 9);
}

#[test]
fn bad_inputs_fail_with_one_line() {
    let dir = scratch("bad");
    let stl = cylinder_stl(&dir);
    let s = stl.to_str().unwrap();
    let missing = dir.join("missing.stl");
    let bogus = dir.join("model.ply");
    std::fs::write(&bogus, "ply\n").unwrap();
    let garbage = dir.join("garbage.stl");
    std::fs::write(&garbage, "not an stl").unwrap();
    let out_vdb = dir.join("x.vdb");
    let txt = dir.join("x.txt");
    let cases: Vec<Vec<&str>> = vec![
        vec!["info", missing.to_str().unwrap()],
        vec!["slice", s, "--voxel", "0"],
        vec!["slice", s, "--voxel", "-1"],
        vec!["slice", s, "--half-width", "0.5"],
        vec!["slice", s, "--format", "xml"],
        vec!["slice", s, "--axis", "w"],
        vec!["slice", s, "--step", "0.3", "--every", "2"],
        vec!["slice", s, "--every", "0"],
        vec!["slice", s, "--level", "5"],
        vec!["info", bogus.to_str().unwrap()],
        vec!["info", garbage.to_str().unwrap()],
        vec!["convert", s, txt.to_str().unwrap()],
        vec![
            "convert",
            missing.to_str().unwrap(),
            out_vdb.to_str().unwrap(),
        ],
        vec!["path", s, "--tool-axis", "0,0"],
        vec!["path", s, "--max-angle", "200"],
        vec!["slice", s, "-o", "/nonexistent-dir/out.json"],
        vec!["frobnicate"],
    ];
    for args in cases {
        let out = lsg(&args);
        assert_one_line_error(&out);
    }
    assert!(!out_vdb.exists());
    assert!(!Path::new("/nonexistent-dir/out.json.partial").exists());
}

#[test]
fn path_formats() {
    let dir = scratch("path");
    let stl = cylinder_stl(&dir);
    let s = stl.to_str().unwrap();
    let json = dir.join("p.json");
    lsg_ok(&[
        "path",
        s,
        "--axis",
        "y",
        "--every",
        "5",
        "-o",
        json.to_str().unwrap(),
    ]);
    let v: Value = read_json(&json);
    assert_eq!(
        keys(&v),
        BTreeSet::from(["axis", "voxel_size", "tool_axis", "max_angle_deg", "layers"])
    );
    assert_eq!(v["axis"], "y");
    assert_eq!(v["max_angle_deg"], 89.0);
    assert_eq!(v["tool_axis"], serde_json::json!([0.0, 0.0, 1.0]));
    let layers = v["layers"].as_array().unwrap();
    assert!(!layers.is_empty());
    let cos = 89f64.to_radians().cos();
    let (mut points, mut edge_points) = (0, 0);
    for l in layers {
        assert_eq!(keys(l), BTreeSet::from(["position", "paths"]));
        for p in l["paths"].as_array().unwrap() {
            let (pts, nrm) = (
                p["points"].as_array().unwrap(),
                p["normals"].as_array().unwrap(),
            );
            assert_eq!(pts.len(), nrm.len());
            // `edges` only where a path has an edge point, one flag per point.
            if let Some(edges) = p.get("edges") {
                assert_eq!(keys(p), BTreeSet::from(["points", "normals", "edges"]));
                let edges: Vec<bool> = edges
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|e| e.as_bool().unwrap())
                    .collect();
                assert_eq!(edges.len(), pts.len());
                assert!(edges.contains(&true));
                edge_points += edges.iter().filter(|&&e| e).count();
            } else {
                assert_eq!(keys(p), BTreeSet::from(["points", "normals"]));
            }
            for n in nrm {
                let n: Vec<f64> = n
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|x| x.as_f64().unwrap())
                    .collect();
                assert!((n[0] * n[0] + n[1] * n[1] + n[2] * n[2] - 1.0).abs() < 1e-6);
                assert!(n[2] >= cos - 1e-9, "normal {n:?} outside the tool's range");
            }
            points += pts.len();
        }
    }
    assert!(points > 0);
    // The paths over the top end at its rim.
    assert!(
        edge_points > 0 && edge_points < points,
        "{edge_points} of {points}"
    );
    // CSV to stdout.
    let out = lsg_ok(&[
        "path",
        s,
        "--format",
        "csv",
        "--tool-axis",
        "0,0,-1",
        "--max-angle",
        "30",
    ]);
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("x,y,z,nx,ny,nz,segment,section,edge"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert!(!rows.is_empty());
    assert!(
        rows.iter()
            .all(|r| r.len() == 9 && r[5] < -0.8 && r[2].abs() < 0.01),
        "bottom face only"
    );
    assert!(rows.iter().all(|r| r[8] == 0.0 || r[8] == 1.0));
    assert!(rows.iter().any(|r| r[8] == 1.0), "edge points at the rim");
    // SVG by extension.
    let svg = dir.join("p.svg");
    lsg_ok(&["path", s, "--simplify", "0.05", "-o", svg.to_str().unwrap()]);
    let text = std::fs::read_to_string(&svg).unwrap();
    for class in [
        "class=\"path\"",
        "class=\"normals\"",
        "class=\"edges\"",
        "class=\"rejected\"",
        "scale-bar",
        "data-view=\"top\"",
        "data-view=\"side\"",
    ] {
        assert!(text.contains(class), "missing {class}");
    }
}

#[test]
fn check_drop_partial_and_info_json() {
    let dir = scratch("hybrid");
    let stl = cylinder_stl(&dir);
    let poses = dir.join("poses.csv");
    let top = {
        let out = lsg_ok(&["info", stl.to_str().unwrap(), "--format", "json"]);
        let v: Value = serde_json::from_slice(&out.stdout).unwrap();
        for k in [
            "voxel_size",
            "active_voxels",
            "memory_bytes",
            "volume_mm3",
            "area_mm2",
        ] {
            assert!(v.get(k).is_some(), "{k} missing in {v}");
        }
        v["bbox_max"][2].as_f64().unwrap()
    };
    std::fs::write(
        &poses,
        format!(
            "x,y,z,ax,ay,az\n0,0,{},0,0,1\n0,0,{},0,0,1\n",
            top + 1.0,
            top - 1.0
        ),
    )
    .unwrap();
    let verdicts = dir.join("v.csv");
    let out = check_with_holder(&stl, &poses, &verdicts);
    assert!(String::from_utf8_lossy(&out.stderr).contains("checked 2 poses in"));
    let text = std::fs::read_to_string(&verdicts).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[0], "index,collides,clearance,part");
    assert!(
        lines[1].starts_with("0,0,")
            && lines[2].starts_with("1,1,")
            && lines[2].ends_with("cutter"),
        "{text}"
    );

    let out = lsg_ok(&[
        "drop",
        stl.to_str().unwrap(),
        "--tool",
        "ball:4:20",
        "--raster",
        "2",
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("dropped"));
    let cl = String::from_utf8(out.stdout).unwrap();
    assert_eq!(cl.lines().next(), Some("x,y,z"));
    assert!(cl.lines().count() > 10);

    let out = lsg_ok(&["partial", stl.to_str().unwrap(), "--up-to", "0"]);
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("partial volume"));

    // Bad input: a bad number names its line and column; a bad tool is one line.
    let check = |tool: &str| {
        lsg(&[
            "check",
            stl.to_str().unwrap(),
            "--tool",
            tool,
            "--poses",
            poses.to_str().unwrap(),
            "-o",
            verdicts.to_str().unwrap(),
        ])
    };
    std::fs::write(&poses, "x,y,z\n0,0,1\n0,zz,1\n").unwrap();
    let out = check("ball:4");
    assert_one_line_error(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("line 3") && err.contains("column `y`"),
        "{err}"
    );
    std::fs::write(&poses, "x,y\n0,0\n").unwrap();
    assert!(String::from_utf8_lossy(&check("ball:4").stderr).contains("missing column `z`"));
    for bad in ["ball:0", "ball:-1", "ball:NaN", "bull:6:4", "ball:6:2"] {
        assert_one_line_error(&check(bad));
    }
    // A zero axis; and nothing was written over the earlier verdicts by any failed run.
    std::fs::write(&poses, "x,y,z,ax,ay,az\n0,0,1,0,0,0\n").unwrap();
    assert_one_line_error(&check("ball:4"));
    assert_eq!(std::fs::read_to_string(&verdicts).unwrap(), text);
}

#[test]
fn avoid_and_paths_on_the_built_part() {
    let dir = scratch("avoid");
    let stl = cylinder_stl(&dir);
    // A move through the cylinder (radius 5, z 0..10) at mid-height.
    let path = dir.join("path.csv");
    std::fs::write(&path, "x,y,z\n-12,0,5\n12,0,5\n").unwrap();
    let (out_csv, samples) = (dir.join("avoided.csv"), dir.join("samples.csv"));
    let out = lsg_ok(&[
        "avoid",
        stl.to_str().unwrap(),
        "--tool",
        "ball:4:20",
        "--holder",
        "12:20",
        "--path",
        path.to_str().unwrap(),
        "--clearance",
        "0.5",
        "--sample-every",
        "0.5",
        "--samples",
        samples.to_str().unwrap(),
        "-o",
        out_csv.to_str().unwrap(),
    ]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("checked clear"));
    let text = std::fs::read_to_string(&out_csv).unwrap();
    assert_eq!(text.lines().next(), Some("x,y,z,lifted"));
    let top = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse::<f64>().unwrap())
        .fold(f64::MIN, f64::max);
    assert!(
        (top - 10.5).abs() < 0.05,
        "lifted over the top by the clearance: {top}"
    );
    // Every sampled pose of the avoided path is clear by lsg check.
    let verdicts = dir.join("v.csv");
    check_with_holder(&stl, &samples, &verdicts);
    let v = std::fs::read_to_string(&verdicts).unwrap();
    assert!(v.lines().skip(1).all(|l| l.split(',').nth(1) == Some("0")));
    // A point repeated is a move of zero length: an error naming its lines, nothing written.
    std::fs::write(&path, "x,y,z\n-12,0,5\n0,0,12\n0,0,12\n12,0,5\n").unwrap();
    let repeated = dir.join("repeated.csv");
    let out = lsg(&[
        "avoid",
        stl.to_str().unwrap(),
        "--tool",
        "ball:4:20",
        "--path",
        path.to_str().unwrap(),
        "-o",
        repeated.to_str().unwrap(),
    ]);
    assert_one_line_error(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("lines 3 and 4") && err.contains("zero length"),
        "{err}"
    );
    assert!(!repeated.exists());

    // Paths on the part built up to z = 5 stay below the front. Below it the cylinder has
    // only its wall, whose normals are horizontal: a tool along z reaches it within 91°.
    let out = lsg_ok(&[
        "path",
        stl.to_str().unwrap(),
        "--built-to",
        "5",
        "--max-angle",
        "91",
        "--format",
        "csv",
    ]);
    let csv = String::from_utf8(out.stdout).unwrap();
    let zs: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    assert!(
        !zs.is_empty() && zs.iter().all(|&z| z < 5.0 - 0.09),
        "{:?}",
        zs.iter().fold(f64::MIN, |a, &b| a.max(b))
    );
}

#[test]
fn remove_prints_the_removed_volume_and_writes_the_machined_grid() {
    let dir = scratch("remove");
    let stl = cylinder_stl(&dir);
    let moves = dir.join("moves.csv");
    // A 4 mm flat end plunging 2 mm into the top face at the centre: a hole of π·2²·2 mm³.
    std::fs::write(&moves, "x0,y0,z0,x1,y1,z1\n0,0,12,0,0,8\n").unwrap();
    let out_vdb = dir.join("machined.vdb");
    let (s, o) = (stl.to_str().unwrap(), out_vdb.to_str().unwrap());
    let m = moves.to_str().unwrap();
    let remove = |extra: &[&str]| {
        let mut args = vec!["remove", s, "--tool", "flat:4:20", "--moves", m];
        args.extend_from_slice(extra);
        lsg(&args)
    };
    // `removed volume V mm3 (...)` on stdout.
    let removed = |out: &Output| -> f64 {
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let text = String::from_utf8_lossy(&out.stdout);
        text.strip_prefix("removed volume ")
            .and_then(|t| t.split_whitespace().next())
            .and_then(|t| t.parse().ok())
            .unwrap_or_else(|| panic!("{text}"))
    };
    let out = remove(&["-o", o]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("removed 1 moves in"));
    let v = removed(&out);
    let exact = std::f64::consts::PI * 8.0;
    assert!((v - exact).abs() < 0.01 * exact, "{v} vs {exact}");
    // The machined grid reads back with the hole: its floor at z = 8 on the axis.
    let info = lsg_ok(&["info", o, "--format", "json"]);
    let info: Value = serde_json::from_slice(&info.stdout).unwrap();
    let whole = std::f64::consts::PI * 25.0 * 10.0;
    assert!(info["volume_mm3"].as_f64().unwrap() < whole - 0.9 * exact);
    // On a box stock 1 mm around the cylinder (top at z = 11, as far as the grid's surface
    // extent resolves it: within a fifth of a voxel) the hole is 3 mm deep.
    let out = remove(&["--stock", "box:1"]);
    let v = removed(&out);
    assert!((v - 1.5 * exact).abs() < 0.02 * 1.5 * exact, "{v}");
    assert!(!String::from_utf8_lossy(&out.stderr).contains("warning"));
    // A stock that misses part of the model: machined all the same, with a warning.
    let small = dir.join("small.stl");
    let cylinder = TriangleMesh::cylinder(Vec3::ZERO, 3.0, 11.0, 32).unwrap();
    write_stl(&cylinder, &small);
    let out = remove(&["--stock", small.to_str().unwrap()]);
    removed(&out);
    assert!(String::from_utf8_lossy(&out.stderr).contains("does not contain the model"));
    // A cutter without a body is refused.
    assert_one_line_error(&lsg(&["remove", s, "--tool", "ball:0", "--moves", m]));
    // Bad moves: one line naming the file's line, nothing written.
    let bad = dir.join("bad.vdb");
    for body in [
        "x0,y0,z0,x1,y1,z1\n0,0,12,0,0,12\n",
        "x0,y0,z0,x1,y1,z1\n0,0,nan,0,0,8\n",
    ] {
        std::fs::write(&moves, body).unwrap();
        let out = remove(&["-o", bad.to_str().unwrap()]);
        assert_one_line_error(&out);
        assert!(String::from_utf8_lossy(&out.stderr).contains("line 2"));
        assert!(!bad.exists());
    }
}

/// The volume `lsg mesh` printed: `... volume V mm3 ...`.
fn printed_volume(out: &Output) -> f64 {
    let text = String::from_utf8_lossy(&out.stdout);
    let after = text
        .split("volume ")
        .nth(1)
        .unwrap_or_else(|| panic!("{text}"));
    after.split_whitespace().next().unwrap().parse().unwrap()
}

#[test]
fn mesh_writes_closed_stl_and_obj() {
    let dir = scratch("mesh");
    let stl = cylinder_stl(&dir);
    let input = TriangleMesh::from_path(&stl).unwrap().volume();
    let out_stl = dir.join("out.stl");
    let out = lsg_ok(&["mesh", stl.to_str().unwrap(), out_stl.to_str().unwrap()]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        text.starts_with("meshed ") && text.contains(" triangles, "),
        "{text}"
    );
    let mesh = TriangleMesh::from_path(&out_stl).unwrap();
    assert!(mesh.is_closed());
    assert!(
        text.contains(&format!("meshed {} triangles", mesh.triangle_count())),
        "{text}"
    );
    assert!(
        (mesh.volume() - printed_volume(&out)).abs() < 1e-3,
        "{text}"
    );
    assert!(
        (mesh.volume() / input - 1.0).abs() < 0.005,
        "{} vs {input}",
        mesh.volume()
    );
    let (lo, hi) = mesh.bbox();
    assert!(lo.z.abs() < 0.05 && (hi.z - 10.0).abs() < 0.05 && (hi.x - 5.0).abs() < 0.05);

    // From a .vdb, adaptive, as OBJ; --scale applies to meshes.
    let vdb = dir.join("c.vdb");
    lsg_ok(&["convert", stl.to_str().unwrap(), vdb.to_str().unwrap()]);
    // A machined part comes as a .vdb: its sections draw as SVG from it.
    let svg = dir.join("sections.svg");
    lsg_ok(&[
        "slice",
        vdb.to_str().unwrap(),
        "--step",
        "2",
        "--format",
        "svg",
        "-o",
        svg.to_str().unwrap(),
    ]);
    let pic = std::fs::read_to_string(&svg).unwrap();
    assert!(pic.starts_with("<svg"), "{pic}");
    assert_eq!(
        pic.matches("<g class=\"layer\"").count(),
        5,
        "layers at z = 1, 3, .., 9"
    );
    assert_eq!(pic.matches("<path class=\"outer\"").count(), 5);
    let obj = dir.join("out.obj");
    let out = lsg_ok(&[
        "mesh",
        vdb.to_str().unwrap(),
        obj.to_str().unwrap(),
        "--adaptivity",
        "0.5",
    ]);
    let coarse = TriangleMesh::from_path(&obj).unwrap();
    assert!(coarse.is_closed());
    assert!(coarse.triangle_count() < mesh.triangle_count() / 2);
    // Facets up to a leaf wide (8 voxels, 1.6 mm) on a radius of 5 mm: their chords cut off
    // about 1.7 % (adaptivity 0 above: within 0.5 %).
    assert!(
        (coarse.volume() / input - 1.0).abs() < 0.025,
        "{}",
        coarse.volume()
    );
    assert!((coarse.volume() - printed_volume(&out)).abs() < 1e-3);
    let big = dir.join("big.stl");
    let out = lsg_ok(&[
        "mesh",
        stl.to_str().unwrap(),
        big.to_str().unwrap(),
        "--scale",
        "2",
        "--voxel",
        "0.4",
    ]);
    assert!((printed_volume(&out) / (8.0 * input) - 1.0).abs() < 0.005);
}

#[test]
fn mesh_bad_outputs_name_the_path_and_write_nothing() {
    let dir = scratch("mesh-bad");
    let stl = cylinder_stl(&dir);
    let s = stl.to_str().unwrap();
    let ply = dir.join("out.ply");
    let missing = dir.join("no-such-dir").join("out.stl");
    for (args, named) in [
        (vec!["mesh", s, ply.to_str().unwrap()], Some(&ply)),
        (vec!["mesh", s, missing.to_str().unwrap()], Some(&missing)),
        (vec!["mesh", s, "x.stl", "--adaptivity", "1.5"], None),
        (vec!["mesh", s, "x.stl", "--level", "5"], None),
    ] {
        let out = lsg(&args);
        assert_one_line_error(&out);
        if let Some(path) = named {
            let err = String::from_utf8_lossy(&out.stderr);
            assert!(err.contains(path.to_str().unwrap()), "{err}");
        }
    }
    // Only the input is left: no output, no temporary file.
    let names: Vec<_> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["cylinder.stl"]);
    assert!(!Path::new("x.stl").exists());
}

#[test]
fn info_on_hostile_vdb_files_prints_nothing_on_stdout() {
    // OpenVDB's logger printed "WARN: unsupported VDB file format ..." on stdout, then read the
    // file; and a raw chunk longer than its leaf aborted the process. Now each is one line on
    // stderr naming the byte, and stdout stays empty.
    let corpus = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/data/vdb-mutants");
    for (file, says) in [
        ("version-225.vdb", "file format version 225"),
        ("blosc-raw-72372.vdb", "raw chunk of 72372 bytes"),
    ] {
        let out = lsg(&["info", corpus.join(file).to_str().unwrap()]);
        assert_one_line_error(&out);
        assert!(
            out.stdout.is_empty(),
            "{file}: stdout {:?}",
            String::from_utf8_lossy(&out.stdout)
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(says) && err.contains("at byte"),
            "{file}: {err}"
        );
    }
    let out = lsg_ok(&["info", corpus.join("seed.vdb").to_str().unwrap()]);
    assert!(!String::from_utf8_lossy(&out.stdout).contains("WARN"));
}
