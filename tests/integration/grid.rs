//! LevelSetGrid: primitives, accessors, clip, files, threads.

use glam::{DVec3, IVec3};
use levelset_grid::LevelSetGrid;

#[test]
fn sphere_centre_is_minus_background_and_surface_is_zero() {
    let h = 0.2;
    let g = LevelSetGrid::sphere(DVec3::ZERO, 5.0, h, 3.0).unwrap();
    assert_eq!(g.values_at(&[IVec3::ZERO]).unwrap()[0], -g.background());
    let pts: Vec<DVec3> = (0..500)
        .map(|i| {
            let t = i as f64 * 0.7;
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / 500.0;
            let r = (1.0 - z * z).sqrt();
            DVec3::new(r * t.cos(), r * t.sin(), z) * 5.0
        })
        .collect();
    let d = g.sample(&pts).unwrap();
    let worst = d.iter().fold(0f64, |m, v| m.max(v.abs()));
    assert!(worst < 0.05 * h, "max |phi| on the surface {worst}");
}
