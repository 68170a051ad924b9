//! Polygon assembly and simplification on traced shapes.

mod common;

use common::*;
use levelset_contour::*;

fn radius(x: f64, y: f64) -> f64 {
    ((x - 30.0).powi(2) + (y - 30.0).powi(2)).sqrt()
}

/// Ring of material between radii `r0` and `r1` plus a disc of radius `d` in its hole.
fn target(r0: f64, r1: f64, d: f64) -> DenseField {
    DenseField::from_fn([0, 0], 61, 61, |i, j| {
        let r = radius(f64::from(i), f64::from(j));
        (r - r1).max(r0 - r).min(r - d).clamp(-3.0, 3.0) as f32
    })
    .unwrap()
    .with_band(-3.0, 3.0)
}

#[test]
fn thin_features_survive_coarse_simplification() {
    // Walls 1.5 cells thick and 1.5-cell gaps, simplified at 3 cells: plain RDP would cross.
    let f = target(10.0, 11.5, 8.5);
    let rings = trace(&f, &TraceOptions::default()).unwrap().rings;
    assert_eq!(rings.len(), 3);
    for tol in [0.5, 1.0, 3.0, 10.0] {
        let s = simplify_rings(&rings, tol);
        for r in &s {
            check_ring_basic(r).unwrap();
        }
        check_simple_disjoint(&s).unwrap();
        check_winding_parity(&s).unwrap();
        for k in 0..3 {
            assert_eq!(depth(&s, k), depth(&rings, k), "tol {tol}");
        }
        let total: usize = s.iter().map(Ring::len).sum();
        assert!(total < rings.iter().map(Ring::len).sum::<usize>());
    }
}

#[test]
fn polygon_simplify_keeps_structure() {
    let f = target(15.0, 25.0, 8.0);
    let polys = assemble_polygons(trace(&f, &TraceOptions::default()).unwrap().rings);
    assert_eq!(polys.len(), 2);
    for p in &polys {
        let s = p.simplify(0.5);
        assert_eq!(s.holes.len(), p.holes.len());
        assert!(s.outer.is_clockwise());
        assert!(s.holes.iter().all(|h| !h.is_clockwise()));
        assert!(s.outer.len() < p.outer.len());
        // Every dropped point is within tol of its chord: the area moves by < tol × perimeter.
        assert!((s.area() - p.area()).abs() < 0.5 * p.perimeter());
        assert!(s.perimeter() <= p.perimeter() + 1e-9);
        let gis = s.to_ccw_outer();
        assert!(!gis.outer.is_clockwise());
        assert_eq!(gis.bbox(), s.bbox());
    }
    let annulus = polys.iter().find(|p| !p.holes.is_empty()).unwrap();
    assert!(annulus.contains(DVec2::new(30.0, 50.0)));
    assert!(!annulus.contains(DVec2::new(30.0, 40.0)));
    assert!(!annulus.contains(DVec2::new(30.0, 30.0)));
    let disc = polys.iter().find(|p| p.holes.is_empty()).unwrap();
    assert!(disc.contains(DVec2::new(30.0, 30.0)));
    let bb = disc.bbox();
    assert!((bb.min.x - 22.0).abs() < 0.05 && (bb.max.y - 38.0).abs() < 0.05);
}

#[test]
fn many_rings_assemble_quickly() {
    // 20×20 islands each with a hole: 800 rings.
    let f = DenseField::from_fn([0, 0], 200, 200, |i, j| {
        let (x, y) = (f64::from(i % 10) - 4.5, f64::from(j % 10) - 4.5);
        let r = (x * x + y * y).sqrt();
        ((r - 4.0).max(1.5 - r)).clamp(-3.0, 3.0) as f32
    })
    .unwrap();
    let rings = trace(&f, &TraceOptions::default()).unwrap().rings;
    assert_eq!(rings.len(), 800);
    let polys = assemble_polygons(rings);
    assert_eq!(polys.len(), 400);
    assert!(polys.iter().all(|p| p.holes.len() == 1));
}

#[cfg(feature = "geo")]
#[test]
fn geo_conversion_uses_gis_orientation() {
    let f = target(15.0, 25.0, 8.0);
    let polys = assemble_polygons(trace(&f, &TraceOptions::default()).unwrap().rings);
    let mp = to_multi_polygon(&polys);
    assert_eq!(mp.0.len(), 2);
    for (g, p) in mp.0.iter().zip(&polys) {
        let ext = &g.exterior().0;
        assert_eq!(ext.first(), ext.last());
        assert_eq!(ext.len(), p.outer.len() + 1);
        assert_eq!(g.interiors().len(), p.holes.len());
        let signed: f64 = ext
            .windows(2)
            .map(|w| w[0].x * w[1].y - w[1].x * w[0].y)
            .sum::<f64>()
            / 2.0;
        assert!((signed - p.outer.signed_area().abs()).abs() < 1e-6);
    }
}
