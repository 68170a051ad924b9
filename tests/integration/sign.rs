//! Sign modes: the band's inside/outside against exact references (parry's pseudonormal
//! inside test for closed meshes, the winding number summed over every triangle for open
//! ones), on small meshes and on the models of $LSG_MODELS (issue 14's acceptance figures).

use std::collections::HashMap;

use glam::{DVec2, DVec3, IVec3, Vec3};
use levelset_grid::{
    reference, Axis, BuildSettings, Error, LevelSetGrid, SignMode, SignReport, SliceSettings,
    TriangleMesh,
};
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{TriMesh, TriMeshFlags};
use rayon::prelude::*;

use crate::common::{cuboid, load, models_dir, Model, MODELS};

const H: f64 = 0.2;

/// Voxel centres nearer the mesh than this lie on it: either sign is right there.
const ON_SURFACE: f64 = 1e-3 * H;

/// The active voxels of a grid and their values.
pub(crate) fn band(grid: &LevelSetGrid) -> HashMap<IVec3, f32> {
    let mut out = HashMap::new();
    grid.for_each_active_batch(256, |ijk, v| {
        out.extend(ijk.iter().copied().zip(v.iter().copied()))
    })
    .unwrap();
    out
}

/// The winding number at `p`, summed exactly over every triangle.
fn exact_winding(mesh: &TriangleMesh, p: DVec3) -> f64 {
    let v = mesh.vertices();
    mesh.triangles()
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| v[i as usize].as_dvec3() - p);
            let (la, lb, lc) = (a.length(), b.length(), c.length());
            let num = a.dot(b.cross(c));
            let den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
            2.0 * num.atan2(den)
        })
        .sum::<f64>()
        / (4.0 * std::f64::consts::PI)
}

fn parry(mesh: &TriangleMesh, oriented: bool) -> TriMesh {
    let vertices = mesh
        .vertices()
        .iter()
        .map(|v| Vector::new(f64::from(v.x), f64::from(v.y), f64::from(v.z)))
        .collect();
    let flags = if oriented {
        TriMeshFlags::ORIENTED
    } else {
        TriMeshFlags::empty()
    };
    TriMesh::with_flags(vertices, mesh.triangles().to_vec(), flags).unwrap()
}

/// Projects `p` onto the mesh: (distance, inside by parry's pseudonormals).
fn project(mesh: &TriMesh, p: DVec3) -> (f64, bool) {
    let q = Vector::new(p.x, p.y, p.z);
    let proj = mesh.project_local_point(q, false);
    ((proj.point - q).length(), proj.is_inside)
}

/// The band voxels of `grid` (every `every`-th) off the surface, with whether `truth` calls
/// them inside.
fn judged(
    grid: &HashMap<IVec3, f32>,
    every: usize,
    truth: &(dyn Fn(DVec3) -> Option<bool> + Sync),
) -> Vec<(IVec3, f32, bool)> {
    let mut voxels: Vec<(IVec3, f32)> = grid.iter().map(|(k, v)| (*k, *v)).collect();
    voxels.sort_by_key(|(k, _)| (k.x, k.y, k.z));
    voxels
        .into_par_iter()
        .step_by(every)
        .filter_map(|(k, v)| truth(k.as_dvec3() * H).map(|t| (k, v, t)))
        .collect()
}

fn model(file: &str) -> Option<(TriangleMesh, &'static Model)> {
    let dir = models_dir()?;
    let m = MODELS.iter().find(|m| m.file == file).unwrap();
    Some((load(&dir, m), m))
}

fn build(mesh: &TriangleMesh, mode: SignMode) -> (LevelSetGrid, SignReport) {
    LevelSetGrid::from_mesh_with_report(mesh, &BuildSettings::new(H).sign(mode)).unwrap()
}

/// Two boxes 4 mm wide facing each other across a slot `gap` wide centred on x = 0.
fn slotted(gap: f32) -> TriangleMesh {
    let (mut v, mut t) = cuboid(Vec3::new(-4.0, -2.0, -2.0), Vec3::new(-gap / 2.0, 2.0, 2.0));
    let (v2, t2) = cuboid(Vec3::new(gap / 2.0, -2.0, -2.0), Vec3::new(4.0, 2.0, 2.0));
    let n = v.len() as u32;
    v.extend(v2);
    t.extend(t2.into_iter().map(|tri| tri.map(|i| i + n)));
    TriangleMesh::new(v, t).unwrap()
}

#[test]
fn flood_is_the_plain_build_bit_for_bit() {
    let (v, t) = crate::common::uv_sphere(2.0, 24, 48);
    for mesh in [slotted(0.3), TriangleMesh::new(v, t).unwrap()] {
        let (flood, report) = build(&mesh, SignMode::Flood);
        let plain = reference::mesh_to_level_set(&mesh, H, 3.0).unwrap();
        assert!(flood.identical(&plain).unwrap());
        assert_eq!(report.used, SignMode::Flood);
        assert_eq!(report.corrected_voxels(), 0);
        assert!(report.warnings.is_empty(), "{report}");
    }
}

#[test]
fn auto_is_the_default_and_picks_by_the_mesh() {
    assert_eq!(BuildSettings::new(H).sign, SignMode::Auto);
    let closed = slotted(0.3);
    let (_, report) = build(&closed, SignMode::Auto);
    assert_eq!(report.used, SignMode::Exact);
    assert!(report.topology.closed());
    assert_eq!(report.topology.shells, 2);
    // A box without its top: open, so the winding number decides, and says so.
    let (v, t) = cuboid(Vec3::splat(-2.0), Vec3::splat(2.0));
    let open = TriangleMesh::new(v, t[..2].iter().chain(&t[4..]).copied().collect()).unwrap();
    let (grid, report) = build(&open, SignMode::Auto);
    assert_eq!(report.used, SignMode::Winding);
    assert_eq!(report.topology.boundary_edges, 4);
    assert!(report.to_string().contains("picked by auto"), "{report}");
    // Its bottom half is inside by the winding number (w > 3/4 there).
    let inside = grid.values_at(&[IVec3::new(0, 0, -5)]).unwrap()[0];
    assert!(inside < 0.0, "{inside}");
    match LevelSetGrid::from_mesh(&open, &BuildSettings::new(H).sign(SignMode::Exact)) {
        Err(Error::InvalidParameter { .. }) => {}
        other => panic!("exact on an open mesh: {other:?}"),
    }
}

/// Two cubes as separate shells, `b` wound inwards when `cavity`.
fn two_cubes(a: (Vec3, Vec3), b: (Vec3, Vec3), cavity: bool) -> TriangleMesh {
    let (mut v, mut t) = cuboid(a.0, a.1);
    let (v2, t2) = cuboid(b.0, b.1);
    let n = v.len() as u32;
    v.extend(v2);
    t.extend(t2.into_iter().map(|[i, j, k]| {
        let tri = [i + n, j + n, k + n];
        if cavity {
            [tri[0], tri[2], tri[1]]
        } else {
            tri
        }
    }));
    TriangleMesh::new(v, t).unwrap()
}

/// Overlapping closed shells (meant as their union): inside one, next to the other's
/// surface, the closest feature says outside; Auto sees the overlap and takes the winding
/// number. A cavity (an inner shell wound inwards) is no overlap: Auto stays exact.
#[test]
fn auto_takes_the_winding_number_where_shells_overlap() {
    let a = (Vec3::splat(-2.0), Vec3::splat(2.0));
    let overlapping = two_cubes(a, (Vec3::splat(1.0), Vec3::splat(3.0)), false);
    let (g, report) = build(&overlapping, SignMode::Auto);
    assert!(
        report.topology.closed() && report.overlapping_shells,
        "{report}"
    );
    assert_eq!(report.used, SignMode::Winding);
    assert!(report.to_string().contains("shells overlap"), "{report}");
    // 0.2 mm inside each cube, beside the other's faces: all material.
    let probes = [
        IVec3::new(4, 4, 4),
        IVec3::new(6, 6, 6),
        IVec3::new(11, 11, 11),
    ];
    let values = g.values_at(&probes).unwrap();
    assert!(values.iter().all(|&v| v < 0.0), "{values:?}");
    let (_, exact) = build(&overlapping, SignMode::Exact);
    assert!(
        exact.warnings.iter().any(|w| w.contains("overlap")),
        "{exact}"
    );

    let hollow = two_cubes(a, (Vec3::splat(-1.0), Vec3::splat(1.0)), true);
    let (g, report) = build(&hollow, SignMode::Auto);
    assert!(!report.overlapping_shells, "{report}");
    assert_eq!(report.used, SignMode::Exact);
    // OpenVDB drops the cavity's walls from the band (its flood fill calls the cavity
    // interior); they are restored, and the cavity is empty.
    assert!(report.restored_voxels > 0, "{report}");
    let values = g.values_at(&[IVec3::ZERO, IVec3::new(0, 0, 7)]).unwrap();
    assert!(values[0] > 0.0 && values[1] < 0.0, "{values:?}");
    let (flood, _) = build(&hollow, SignMode::Flood);
    assert!(
        flood.values_at(&[IVec3::ZERO]).unwrap()[0] < 0.0,
        "the flood fill fills it"
    );

    // Inside out (every triangle reversed, so the pseudonormals are negated): the same
    // verdicts, the probes' own shells counted with the other orientation.
    let reversed = |m: &TriangleMesh| {
        let t = m.triangles().iter().map(|&[i, j, k]| [i, k, j]).collect();
        TriangleMesh::new(m.vertices().to_vec(), t).unwrap()
    };
    for (mesh, overlap) in [(&overlapping, true), (&hollow, false)] {
        let (_, report) = build(&reversed(mesh), SignMode::Auto);
        assert_eq!(report.overlapping_shells, overlap, "{report}");
    }
}

#[test]
fn exact_keeps_a_slot_narrower_than_the_band_open() {
    // 0.3 mm = 1.5 voxels: the flood fill closes it; the plane x = 0 lies inside it.
    let mesh = slotted(0.3);
    let in_slot = |g: &LevelSetGrid| {
        let ijk: Vec<IVec3> = (-8..=8)
            .flat_map(|j| (-8..=8).map(move |k| IVec3::new(0, j, k)))
            .collect();
        g.values_at(&ijk).unwrap()
    };
    let (flood, _) = build(&mesh, SignMode::Flood);
    assert!(
        in_slot(&flood).iter().any(|&v| v < 0.0),
        "the flood fill closes the slot"
    );
    for mode in [SignMode::Auto, SignMode::Exact] {
        let (g, report) = build(&mesh, mode);
        assert!(in_slot(&g).iter().all(|&v| v > 0.0), "{mode}");
        assert!(report.corrected_to_outside > 0);
        assert_eq!(report.corrected_to_inside, 0, "{report}");
    }
}

/// Closed models: Auto (exact) differs from the flood fill only where the flood fill's sign
/// is wrong, and in the band voxels it restored (OpenVDB's self-intersection cleanup drops
/// them in filled gaps: their flood value is ±background, not a distance), which carry their
/// exact distance; it agrees with parry's exact test at every band voxel off the surface.
#[test]
fn closed_models_change_only_where_the_flood_fill_was_wrong() {
    let Some(dir) = models_dir() else {
        return;
    };
    for m in MODELS.iter().filter(|m| m.watertight) {
        let mesh = load(&dir, m);
        let truth = parry(&mesh, true);
        let (flood, _) = build(&mesh, SignMode::Flood);
        let (ours, report) = build(&mesh, SignMode::Auto);
        assert_eq!(report.used, SignMode::Exact, "{}", m.file);
        let (b_flood, b_ours) = (band(&flood), band(&ours));
        assert!(b_flood.keys().all(|k| b_ours.contains_key(k)), "{}", m.file);
        let restored: Vec<(IVec3, f32)> = b_ours
            .iter()
            .filter(|(k, _)| !b_flood.contains_key(k))
            .map(|(k, v)| (*k, *v))
            .collect();
        assert_eq!(restored.len() as u64, report.restored_voxels, "{}", m.file);
        // Restored voxels take the sign of the closest feature and, like meshToVolume's own
        // widening of its band, the distance to the nearest of their neighbours' triangles.
        let judged_restored: Vec<(bool, f64)> = restored
            .par_iter()
            .map(|(k, v)| {
                let (d, inside) = project(&truth, k.as_dvec3() * H);
                (
                    d > ON_SURFACE && inside != (*v < 0.0),
                    f64::from(v.abs()) - d,
                )
            })
            .collect();
        let misplaced = judged_restored.iter().filter(|r| r.0).count();
        let (mut errors, n) = (
            judged_restored.iter().map(|r| r.1).collect::<Vec<f64>>(),
            judged_restored.len(),
        );
        errors.sort_by(f64::total_cmp);
        let (median, worst) = if n == 0 {
            (0.0, 0.0)
        } else {
            (errors[n / 2], errors[0].abs().max(errors[n - 1].abs()))
        };
        let changed: Vec<(IVec3, f32)> = b_ours
            .iter()
            .filter(|(k, v)| b_flood.get(k).is_some_and(|f| f.to_bits() != v.to_bits()))
            .map(|(k, v)| (*k, *v))
            .collect();
        let wrongly_changed = changed
            .par_iter()
            .filter(|(k, v)| {
                let (d, inside) = project(&truth, k.as_dvec3() * H);
                d <= ON_SURFACE || inside != (*v < 0.0) || (b_flood[k] < 0.0) == inside
            })
            .count();
        // Sampled: the largest models hold tens of millions of band voxels.
        let every = 1 + b_ours.len() / 400_000;
        let sample = judged(&b_ours, every, &|p| {
            let (d, inside) = project(&truth, p);
            (d > ON_SURFACE).then_some(inside)
        });
        let wrong = sample.iter().filter(|(_, v, t)| (*v < 0.0) != *t).count();
        eprintln!(
            "{}: {} changed ({} to outside), {wrongly_changed} not corrections; {} restored, \
             {misplaced} of them of the wrong sign, distance error median {median:.2e} max \
             {worst:.2e}; {wrong} of {} sampled voxels wrong",
            m.file,
            changed.len(),
            report.corrected_to_outside,
            restored.len(),
            sample.len()
        );
        assert_eq!(wrongly_changed, 0, "{}", m.file);
        assert_eq!(misplaced, 0, "{}", m.file);
        // A neighbour's triangle that is not the closest overestimates; off by under half a
        // voxel, a voxel or more from the surface, it moves no contour.
        assert!(worst <= 0.5 * H, "{}: {worst}", m.file);
        assert!(wrong as f64 <= 1e-4 * sample.len() as f64, "{}", m.file);
    }
}

/// tolerance_test: the flood fill fills the pin gaps; the exact sign leaves none filled.
#[test]
fn tolerance_test_gaps_stay_open() {
    let Some((mesh, _)) = model("tolerance_test.stl") else {
        return;
    };
    let truth = parry(&mesh, true);
    for (mode, expect_filled) in [(SignMode::Flood, true), (SignMode::Auto, false)] {
        let (g, _) = build(&mesh, mode);
        // Outside centres filled: in the gaps (the only places the flood fill fills).
        let filled: Vec<(f64, IVec3)> = band(&g)
            .into_par_iter()
            .filter(|(_, v)| *v < 0.0)
            .filter_map(|(k, _)| {
                let (d, inside) = project(&truth, k.as_dvec3() * H);
                (d > ON_SURFACE && !inside).then_some((d, k))
            })
            .collect();
        eprintln!(
            "tolerance_test {mode}: {} outside centres filled",
            filled.len()
        );
        if expect_filled {
            assert!(filled.len() > 10_000, "{mode}: {}", filled.len());
        } else {
            assert!(filled.is_empty(), "{mode}: {filled:?}");
        }
    }
}

/// Open and broken models against the winding number: the share of band voxels (off the
/// surface) inside by w > 3/4 that come out outside, and of all that disagree.
fn winding_figures(mesh: &TriangleMesh, grid: &LevelSetGrid, every: usize) -> (f64, f64) {
    let near = parry(mesh, false);
    let sample = judged(&band(grid), every, &|p| {
        (project(&near, p).0 > ON_SURFACE).then(|| exact_winding(mesh, p) > 0.75)
    });
    let inside = sample.iter().filter(|s| s.2).count();
    let lost = sample.iter().filter(|s| s.2 && s.1 > 0.0).count();
    let wrong = sample.iter().filter(|s| s.2 != (s.1 < 0.0)).count();
    (
        lost as f64 / inside.max(1) as f64,
        wrong as f64 / sample.len() as f64,
    )
}

/// An open model built with `SignMode::Auto` (which must take the winding number), its
/// grid and [`winding_figures`] over every `every`-th band voxel, printed.
fn open_model(name: &str, every: usize) -> Option<(TriangleMesh, LevelSetGrid, f64, f64)> {
    let (mesh, _) = model(name)?;
    let (g, report) = build(&mesh, SignMode::Auto);
    assert_eq!(report.used, SignMode::Winding);
    let (lost, wrong) = winding_figures(&mesh, &g, every);
    eprintln!(
        "{name}: {:.3} % of inside lost, {:.3} % wrong\n{report}",
        lost * 100.0,
        wrong * 100.0
    );
    Some((mesh, g, lost, wrong))
}

#[test]
fn teapot_keeps_its_interior() {
    let Some((mesh, g, lost, _)) = open_model("teapot.stl", 3) else {
        return;
    };
    assert!(lost <= 0.01, "{lost}");
    // Material on every layer of its height.
    let (lo, hi) = mesh.bbox();
    let positions: Vec<f64> = (0..)
        .map(|i| f64::from(lo.z) + 0.1 + 0.5 * f64::from(i))
        .take_while(|&z| z < f64::from(hi.z) - 0.1)
        .collect();
    let layers = g
        .slice(&SliceSettings::positions(Axis::Z, &positions))
        .unwrap();
    for l in &layers {
        let area: f64 = l.polygons().iter().map(|p| p.area()).sum();
        assert!(area > 0.0, "teapot: no material at z = {}", l.position);
    }
}

#[test]
fn bridge_spiral_test_agrees_with_the_winding_number() {
    let Some((_, _, _, wrong)) = open_model("bridge_spiral_test.stl", 16) else {
        return;
    };
    assert!(wrong <= 0.0015, "{wrong}");
}

#[test]
fn extra_surface_broken_makes_no_material_of_its_stray_sheet() {
    let Some((mesh, _)) = model("extra_surface_broken.stl") else {
        return;
    };
    let (lo, hi) = mesh.bbox();
    let centre = DVec2::new(f64::from(lo.x + hi.x), f64::from(lo.y + hi.y)) / 2.0;
    let z0 = f64::from(lo.z);
    let (flood, _) = build(&mesh, SignMode::Flood);
    let (ours, report) = build(&mesh, SignMode::Auto);
    assert_eq!(report.used, SignMode::Winding);
    eprintln!("{report}");
    let (b_flood, b_ours) = (band(&flood), band(&ours));
    let near = parry(&mesh, false);
    let (mut at_sheet, mut closed_part_changed) = (0, 0);
    for (k, v) in &b_ours {
        let p = k.as_dvec3() * H;
        let r = (p.truncate() - centre).length();
        // The disc base is 5 mm tall, the tube's outer radius 10 mm; the sheet stands on the
        // base's rim (r = 20 mm): beyond the tube and above the base, nothing is material.
        let sheet_side = p.z - z0 > 5.0 + 4.0 * H && r > 10.0 + 4.0 * H;
        let near_sheet = (r - 20.0).abs() < 4.0 * H && p.z - z0 > 5.0 - 4.0 * H;
        if sheet_side {
            // Centres on the sheet itself are neither inside nor out.
            at_sheet += (*v < 0.0 && project(&near, p).0 > ON_SURFACE) as usize;
        } else if !near_sheet {
            closed_part_changed +=
                b_flood.get(k).is_none_or(|f| f.to_bits() != v.to_bits()) as usize;
        }
    }
    eprintln!(
        "extra_surface_broken: {at_sheet} material voxels at the sheet, \
         {closed_part_changed} changed in the closed part"
    );
    assert_eq!(at_sheet, 0);
    assert_eq!(closed_part_changed, 0);
}

/// A 10 mm box whose top face is two plates with a slit `slit` wide between them at x = 5.
fn box_with_a_slit_lid(slit: f32) -> TriangleMesh {
    let (mut v, mut t) = cuboid(Vec3::ZERO, Vec3::splat(10.0));
    // The cuboid's top is its third and fourth triangles (corners 4..7 at z = 10).
    t.drain(2..4);
    let (a, b) = (5.0 - slit / 2.0, 5.0 + slit / 2.0);
    let n = v.len() as u32;
    v.extend([
        Vec3::new(a, 0.0, 10.0),
        Vec3::new(a, 10.0, 10.0),
        Vec3::new(b, 0.0, 10.0),
        Vec3::new(b, 10.0, 10.0),
    ]);
    // Wound counter-clockwise seen from above: normals out of the box.
    t.extend([
        [4, n, n + 1],
        [4, n + 1, 6],
        [n + 2, 5, 7],
        [n + 2, 7, n + 3],
    ]);
    TriangleMesh::new(v, t).unwrap()
}

#[test]
fn material_under_a_slit_ends_at_the_slit_not_below_it() {
    let mesh = box_with_a_slit_lid(1.0);
    assert!(!mesh.is_closed());
    let (g, report) = build(&mesh, SignMode::Auto);
    eprintln!("{report}");
    assert_eq!(report.used, SignMode::Winding);
    // 0.3 mm under the slit the winding number is about 0.67: material, joined to the box's
    // inside without crossing the mesh (the threshold alone calls it outside).
    assert!(report.joined_voxels > 0);
    for z in [9.7, 9.9] {
        let layer = &g.slice(&SliceSettings::positions(Axis::Z, &[z])).unwrap()[0];
        let polygons = layer.polygons();
        let area: f64 = polygons.iter().map(|p| p.area()).sum();
        assert_eq!(polygons.len(), 1, "z = {z}");
        assert!(polygons[0].holes.is_empty(), "z = {z}");
        assert!((area - 100.0).abs() < 2.0, "z = {z}: {area}");
    }
    let inside = g
        .is_inside(&[
            DVec3::new(5.0, 5.0, 9.7),
            DVec3::new(5.0, 5.0, 5.0),
            DVec3::new(5.0, 5.0, 10.5),
            DVec3::new(2.0, 5.0, 10.4),
        ])
        .unwrap();
    assert_eq!(inside, [true, true, false, false]);
}

/// A 20 × 20 × 5 mm box (top at z = 0.1, between voxel centres, so that the centres next to
/// it lie on either side) and an open tube sheet of radius 7 from z = -2 to 6, normals
/// outward: inside the tube above the box w reads 0.47–0.74 (a stray sheet, no material);
/// inside the box beside the tube 0.5–0.75 too (material).
fn box_with_a_stray_tube() -> TriangleMesh {
    let (mut v, mut t) = cuboid(Vec3::new(-10.0, -10.0, -5.0), Vec3::new(10.0, 10.0, 0.1));
    let n = v.len() as u32;
    const SIDES: u32 = 64;
    for i in 0..SIDES {
        let a = std::f32::consts::TAU * i as f32 / SIDES as f32;
        v.push(Vec3::new(7.0 * a.cos(), 7.0 * a.sin(), -2.0));
        v.push(Vec3::new(7.0 * a.cos(), 7.0 * a.sin(), 6.0));
    }
    for i in 0..SIDES {
        let j = (i + 1) % SIDES;
        let (b0, t0, b1, t1) = (n + 2 * i, n + 2 * i + 1, n + 2 * j, n + 2 * j + 1);
        t.extend([[b0, b1, t1], [b0, t1, t0]]);
    }
    TriangleMesh::new(v, t).unwrap()
}

#[test]
fn a_stray_sheet_beside_material_stays_outside_and_the_material_beside_it_inside() {
    let mesh = box_with_a_stray_tube();
    let (g, report) = build(&mesh, SignMode::Auto);
    eprintln!("{report}");
    assert_eq!(report.used, SignMode::Winding);
    let b = band(&g);
    let (mut tube_material, mut box_outside, mut high_in_tube) = (0, 0, 0);
    for (k, v) in &b {
        let p = k.as_dvec3() * H;
        let r = p.truncate().length();
        // Off the tube's sheet (a polygon of 64 sides: within 0.01 mm of r = 7).
        if (r - 7.0).abs() < 0.05 {
            continue;
        }
        let in_box = p.x.abs() < 10.0 && p.y.abs() < 10.0 && p.z > -5.0 && p.z < 0.1;
        let off_faces = 10.0 - p.x.abs().max(p.y.abs()) > ON_SURFACE
            && 0.1 - p.z > ON_SURFACE
            && p.z + 5.0 > ON_SURFACE;
        if in_box && off_faces && *v >= 0.0 {
            box_outside += 1;
        }
        if !in_box && r < 7.0 && p.z > 0.1 && p.z < 6.0 {
            tube_material += (*v < 0.0) as usize;
            high_in_tube += (exact_winding(&mesh, p) > 0.5) as usize;
        }
    }
    eprintln!("{tube_material} material voxels in the tube, {box_outside} outside in the box");
    // The test means something: the tube's inside reads above 1/2 next to the box (without
    // the crossing test the join fills the tube).
    assert!(high_in_tube > 1000, "{high_in_tube}");
    assert_eq!(tube_material, 0);
    assert_eq!(box_outside, 0);
}
