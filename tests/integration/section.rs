//! Cross-sections and their contours: analytic shapes, sparse against dense route.

use glam::DVec3;
use levelset_grid::{Axis, CrossSection, LevelSetGrid};

fn radius_errors(rings: &[levelset_grid::Contour], r: f64) -> (f64, f64) {
    let d: Vec<f64> = rings
        .iter()
        .flat_map(|c| c.points.iter().map(|p| (p.length() - r).abs()))
        .collect();
    (
        d.iter().sum::<f64>() / d.len() as f64,
        d.iter().cloned().fold(0.0, f64::max),
    )
}

#[test]
fn sphere_sections_have_exact_radius_area_and_winding() {
    let (h, r) = (0.2, 10.0);
    let g = LevelSetGrid::sphere(DVec3::ZERO, r, h, 3.0).unwrap();
    let (mut mean_all, mut max_all, mut n) = (0.0, 0.0f64, 0);
    for i in -45..=45 {
        let z = i as f64 * 0.2 + 0.1; // between voxel planes too (every other one)
        let z = if i % 2 == 0 { i as f64 * h } else { z };
        let s = CrossSection::new(&g, Axis::Z, z).unwrap();
        let rings = s.contours(0.0).unwrap();
        assert_eq!(rings.len(), 1, "z = {z}");
        assert!(rings[0].is_clockwise());
        let rz = (r * r - z * z).sqrt();
        let (mean, max) = radius_errors(&rings, rz);
        let area = -rings[0].signed_area();
        let exact = std::f64::consts::PI * rz * rz;
        assert!(
            (area - exact).abs() < 1e-3 * exact,
            "z = {z}: area {area} vs {exact}"
        );
        mean_all += mean;
        max_all = max_all.max(max);
        n += 1;
    }
    mean_all /= n as f64;
    eprintln!(
        "sphere R=10 h=0.2: mean radius error {:.5} h, max {:.5} h",
        mean_all / h,
        max_all / h
    );
    assert!(mean_all <= 0.01 * h && max_all <= 0.05 * h);
}

/// Rings as point lists rotated to start at their smallest point, sorted: equal iff the two
/// sets hold the same rings (the routes scan cells in different orders).
fn canonical(rings: Vec<levelset_grid::Contour>) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = rings
        .into_iter()
        .map(|r| {
            let p: Vec<(f64, f64)> = r.points.iter().map(|p| (p.x, p.y)).collect();
            let start = (0..p.len())
                .min_by(|&a, &b| p[a].partial_cmp(&p[b]).unwrap())
                .unwrap();
            p[start..].iter().chain(&p[..start]).copied().collect()
        })
        .collect();
    out.sort_by(|a, b| a.partial_cmp(b).unwrap());
    out
}

#[test]
fn sparse_and_dense_routes_give_identical_rings() {
    let g = LevelSetGrid::demo_part(0.2).unwrap();
    for axis in [Axis::X, Axis::Y, Axis::Z] {
        for k in [-100, -50, -7, 0, 3, 20, 40, 60, 89, 140] {
            let sparse = CrossSection::new(&g, axis, k as f64 * 0.2)
                .unwrap()
                .contours(0.0)
                .unwrap();
            let dense = CrossSection::dense_via_clip(&g, axis, k)
                .unwrap()
                .contours(0.0)
                .unwrap();
            let (s, d) = (canonical(sparse), canonical(dense));
            assert!(
                s == d,
                "axis {axis:?} plane {k}: sparse {} rings, dense {} rings",
                s.len(),
                d.len()
            );
        }
    }
}

/// The same on real parts: planes through every model, along each axis.
#[test]
fn sparse_and_dense_routes_agree_on_real_models() {
    let Some(dir) = crate::common::models_dir() else {
        return;
    };
    for m in crate::common::MODELS.iter().filter(|m| m.watertight) {
        // The default (exact) signs: tolerance_test's open gaps cut the interior's tiles.
        let g = levelset_grid::LevelSetGrid::from_mesh(
            &crate::common::load(&dir, m),
            &levelset_grid::BuildSettings::new(0.2),
        )
        .unwrap();
        let b = g.index_bbox().unwrap().unwrap();
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            let a = axis.index();
            for q in 1..6 {
                let k = b.min[a] + (b.max[a] - b.min[a]) * q / 6;
                let sparse = canonical(
                    CrossSection::new(&g, axis, k as f64 * 0.2)
                        .unwrap()
                        .contours(0.0)
                        .unwrap(),
                );
                let dense = canonical(
                    CrossSection::dense_via_clip(&g, axis, k)
                        .unwrap()
                        .contours(0.0)
                        .unwrap(),
                );
                assert!(
                    sparse == dense,
                    "{} {axis:?} plane {k}: {} vs {} rings",
                    m.file,
                    sparse.len(),
                    dense.len()
                );
            }
        }
    }
}
