//! Property tests on random dense fields with exact zeros and saddles.

mod common;

use common::*;
use levelset_contour::*;
use proptest::prelude::*;

#[derive(Debug, Clone)]
struct Case {
    field: DenseField,
    level: f64,
}

fn sample() -> impl Strategy<Value = f32> {
    prop_oneof![
        // Small integers (scaled) make exact zeros, ties and saddles with centre exactly 0.
        3 => prop::sample::select(vec![-2.0f32, -1.0, 0.0, 1.0, 2.0]).prop_map(|v| v * 0.5),
        2 => -2.0f32..2.0,
    ]
}

fn case() -> impl Strategy<Value = Case> {
    (
        1usize..=24,
        1usize..=24,
        -12i32..12,
        -12i32..12,
        any::<bool>(),
    )
        .prop_flat_map(|(w, h, ox, oy, banded)| {
            (
                prop::collection::vec(sample(), w * h),
                prop_oneof![Just(0.0), Just(0.5), Just(-0.5), -1.5f64..1.5],
            )
                .prop_map(move |(values, level)| {
                    let field = DenseField::new([ox, oy], w, h, values).unwrap();
                    let field = if banded {
                        field.with_band(-3.0, 3.0)
                    } else {
                        field
                    };
                    Case { field, level }
                })
        })
}

/// Every ring kept: no area limit, and no distance rules (these fields are not distances).
fn keep_all(level: f64) -> TraceOptions {
    TraceOptions {
        level,
        min_area: 0.0,
        distance_unit: None,
        ..TraceOptions::default()
    }
}

fn extent(f: &DenseField) -> ([i32; 2], [i32; 2]) {
    let o = f.origin();
    (
        o,
        [o[0] + f.width() as i32 - 1, o[1] + f.height() as i32 - 1],
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn rings_are_closed_simple_disjoint_and_wound_by_nesting(c in case()) {
        let out = trace(&c.field, &keep_all(c.level)).unwrap();
        prop_assert_eq!(out.dropped_specks, 0);
        for r in &out.rings {
            check_ring_basic(r).map_err(TestCaseError::fail)?;
        }
        check_simple_disjoint(&out.rings).map_err(TestCaseError::fail)?;
        check_winding_parity(&out.rings).map_err(TestCaseError::fail)?;
        // Crossings are where marching squares puts them; corners only add points.
        let plain = trace(&c.field, &keep_all(c.level).without_corners()).unwrap();
        let (lo, hi) = extent(&c.field);
        check_edge_coverage(&c.field, &plain.rings, c.level, lo, hi).map_err(TestCaseError::fail)?;
        check_corners(&out.rings, &plain.rings).map_err(TestCaseError::fail)?;
        for r in &plain.rings {
            check_ring_basic(r).map_err(TestCaseError::fail)?;
        }
        check_simple_disjoint(&plain.rings).map_err(TestCaseError::fail)?;
        check_winding_parity(&plain.rings).map_err(TestCaseError::fail)?;
        // Same field, same rings in the same order.
        prop_assert_eq!(&trace(&c.field, &keep_all(c.level)).unwrap(), &out);
        // The distance rules resolve saddles and drop rings, on any field, keeping them valid.
        let distance = TraceOptions { distance_unit: Some(1.0), ..keep_all(c.level) };
        for opts in [distance, distance.without_corners()] {
            let rings = trace(&c.field, &opts).unwrap().rings;
            for r in &rings {
                check_ring_basic(r).map_err(TestCaseError::fail)?;
            }
            check_simple_disjoint(&rings).map_err(TestCaseError::fail)?;
            check_winding_parity(&rings).map_err(TestCaseError::fail)?;
        }
    }

    #[test]
    fn tiled_route_matches_dense_route(c in case()) {
        let tiled = TiledField::from_dense(&c.field).unwrap();
        for opts in [keep_all(c.level), TraceOptions::at_level(c.level)] {
            let d = trace(&c.field, &opts).unwrap();
            let t = trace(&tiled, &opts).unwrap();
            prop_assert_eq!(canonical(&d.rings), canonical(&t.rings));
            prop_assert_eq!(d.dropped_specks, t.dropped_specks);
        }
    }

    #[test]
    fn assembly_accounts_for_every_ring(c in case()) {
        let rings = trace(&c.field, &TraceOptions::at_level(c.level)).unwrap().rings;
        let n = rings.len();
        let signed: f64 = rings.iter().map(Ring::signed_area).sum();
        let polys = assemble_polygons(rings);
        prop_assert_eq!(polys.iter().map(|p| 1 + p.holes.len()).sum::<usize>(), n);
        let area: f64 = polys.iter().map(Polygon::area).sum();
        prop_assert!((area + signed).abs() < 1e-9 * (1.0 + area.abs()));
        for p in &polys {
            prop_assert!(p.outer.is_clockwise());
            for h in &p.holes {
                prop_assert!(!h.is_clockwise());
                prop_assert!(p.outer.contains(h.points[0]));
            }
        }
    }

    #[test]
    fn simplification_keeps_rings_valid(c in case(), tol in 0.5f64..2.0) {
        let rings = trace(&c.field, &TraceOptions::at_level(c.level)).unwrap().rings;
        let simple = simplify_rings(&rings, tol);
        prop_assert_eq!(simple.len(), rings.len());
        for (s, r) in simple.iter().zip(&rings) {
            check_ring_basic(s).map_err(TestCaseError::fail)?;
            prop_assert!(s.len() <= r.len());
            prop_assert_eq!(s.is_clockwise(), r.is_clockwise());
            prop_assert!(s.points.iter().all(|p| r.points.contains(p)));
        }
        check_simple_disjoint(&simple).map_err(TestCaseError::fail)?;
        for k in 0..rings.len() {
            prop_assert_eq!(depth(&simple, k), depth(&rings, k), "ring {} changed nesting", k);
        }
    }
}

/// Union of random discs and annuli: long smooth rings with thin walls and gaps, where
/// simplification drops many points and plain RDP would cross rings.
fn shapes() -> impl Strategy<Value = DenseField> {
    let shape = (
        4.0f64..44.0,
        4.0f64..44.0,
        1.0f64..14.0,
        0.6f64..4.0,
        any::<bool>(),
    );
    prop::collection::vec(shape, 1..7).prop_map(|shapes| {
        DenseField::from_fn([0, 0], 48, 48, |i, j| {
            let (x, y) = (f64::from(i), f64::from(j));
            let d = shapes
                .iter()
                .map(|&(cx, cy, r, w, ring)| {
                    let q = ((x - cx).powi(2) + (y - cy).powi(2)).sqrt();
                    if ring {
                        (q - r - w).max(r - q)
                    } else {
                        q - r
                    }
                })
                .fold(f64::INFINITY, f64::min);
            d.clamp(-3.0, 3.0) as f32
        })
        .unwrap()
        .with_band(-3.0, 3.0)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn simplification_of_smooth_shapes(f in shapes(), tol in 0.5f64..2.0) {
        let rings = trace(&f, &TraceOptions::default()).unwrap().rings;
        check_simple_disjoint(&rings).map_err(TestCaseError::fail)?;
        check_winding_parity(&rings).map_err(TestCaseError::fail)?;
        let simple = simplify_rings(&rings, tol);
        for (s, r) in simple.iter().zip(&rings) {
            check_ring_basic(s).map_err(TestCaseError::fail)?;
            prop_assert_eq!(s.is_clockwise(), r.is_clockwise());
        }
        check_simple_disjoint(&simple).map_err(TestCaseError::fail)?;
        for k in 0..rings.len() {
            prop_assert_eq!(depth(&simple, k), depth(&rings, k), "ring {} changed nesting", k);
        }
        let before: usize = rings.iter().map(Ring::len).sum();
        let after: usize = simple.iter().map(Ring::len).sum();
        prop_assert!(after < before || before == 0);
    }
}

/// Regular polygon with `n` vertices, circumradius `r`, turned by `turn` radians.
fn regular(c: DVec2, r: f64, n: usize, turn: f64) -> Vec<DVec2> {
    (0..n)
        .map(|k| {
            let a = turn + std::f64::consts::TAU * k as f64 / n as f64;
            c + r * DVec2::new(a.cos(), a.sin())
        })
        .collect()
}

/// Unions and differences of turned boxes, triangles and hexagons: sharp corners, convex and
/// concave, close to each other and to thin walls, where the corners do the most.
fn sharp_shapes() -> impl Strategy<Value = DenseField> {
    let shape = (
        (4.0f64..36.0, 4.0f64..36.0),
        1.0f64..12.0,
        prop::sample::select(vec![3usize, 4, 6]),
        0.0f64..std::f64::consts::TAU,
        any::<bool>(),
    );
    prop::collection::vec(shape, 1..6).prop_map(|shapes| {
        DenseField::from_fn([0, 0], 40, 40, |i, j| {
            let p = DVec2::new(f64::from(i), f64::from(j));
            let d = shapes
                .iter()
                .fold(f64::INFINITY, |d, &((x, y), r, n, turn, cut)| {
                    let s = convex_sdf(&regular(DVec2::new(x, y), r, n, turn), p);
                    if cut && d.is_finite() {
                        d.max(-s)
                    } else {
                        d.min(s)
                    }
                });
            d.clamp(-3.0, 3.0) as f32
        })
        .unwrap()
        .with_band(-3.0, 3.0)
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn corners_keep_rings_valid_on_sharp_shapes(f in sharp_shapes(), level in -1.5f64..1.5) {
        // Corners only add points (compared without the fragment rule, which reads the rings).
        let opts = TraceOptions { level, min_area: 0.0, distance_unit: None, ..TraceOptions::default() };
        let out = trace(&f, &opts).unwrap();
        let plain = trace(&f, &opts.without_corners()).unwrap();
        for r in &out.rings {
            check_ring_basic(r).map_err(TestCaseError::fail)?;
        }
        check_simple_disjoint(&out.rings).map_err(TestCaseError::fail)?;
        check_winding_parity(&out.rings).map_err(TestCaseError::fail)?;
        check_corners(&out.rings, &plain.rings).map_err(TestCaseError::fail)?;
        for k in 0..out.rings.len() {
            prop_assert_eq!(depth(&out.rings, k), depth(&plain.rings, k));
        }
        let tiled = TiledField::from_dense(&f).unwrap();
        prop_assert_eq!(canonical(&trace(&tiled, &opts).unwrap().rings), canonical(&out.rings));
        // With the distance rules (the default): valid, and the same on either route.
        let opts = TraceOptions { level, min_area: 0.0, ..TraceOptions::default() };
        let rings = trace(&f, &opts).unwrap().rings;
        for r in &rings {
            check_ring_basic(r).map_err(TestCaseError::fail)?;
        }
        check_simple_disjoint(&rings).map_err(TestCaseError::fail)?;
        check_winding_parity(&rings).map_err(TestCaseError::fail)?;
        prop_assert_eq!(canonical(&trace(&tiled, &opts).unwrap().rings), canonical(&rings));
    }
}
