//! Analytic fields with known contours.

mod common;

use std::f64::consts::PI;

use common::*;
use levelset_contour::*;

const R: f64 = 20.0;

fn sdf_field(size: usize, band: f64, f: impl Fn(f64, f64) -> f64) -> DenseField {
    DenseField::from_fn([0, 0], size, size, |i, j| {
        f(f64::from(i), f64::from(j)).clamp(-band, band) as f32
    })
    .unwrap()
    .with_band(-band, band)
}

fn radius(x: f64, y: f64, c: f64) -> f64 {
    ((x - c).powi(2) + (y - c).powi(2)).sqrt()
}

fn disc() -> DenseField {
    sdf_field(50, 3.0, |x, y| radius(x, y, 25.0) - R)
}

#[test]
fn disc_is_one_clockwise_circle() {
    let c = trace(&disc(), &TraceOptions::default()).unwrap();
    assert_eq!(c.rings.len(), 1);
    assert_eq!(c.dropped_specks, 0);
    let ring = &c.rings[0];
    check_ring_basic(ring).unwrap();
    check_simple_disjoint(&c.rings).unwrap();
    assert!(ring.is_clockwise());
    let area = -ring.signed_area();
    assert!((area - PI * R * R).abs() < 1e-3 * PI * R * R, "area {area}");
    for p in &ring.points {
        let d = (radius(p.x, p.y, 25.0) - R).abs();
        assert!(d < 0.05, "point {p} off the circle by {d}");
    }
    assert!((ring.perimeter() - 2.0 * PI * R).abs() < 0.01 * 2.0 * PI * R);
}

#[test]
fn level_inside_the_band_offsets_the_contour() {
    let c = trace(&disc(), &TraceOptions::at_level(-2.0)).unwrap();
    assert_eq!(c.rings.len(), 1);
    let r = R - 2.0;
    let area = -c.rings[0].signed_area();
    assert!((area - PI * r * r).abs() < 1e-3 * PI * r * r, "area {area}");
    // Near the band's edge the clamped samples bend the interpolation: use a wider band.
    let wide = sdf_field(60, 6.0, |x, y| radius(x, y, 30.0) - R);
    let c = trace(&wide, &TraceOptions::at_level(2.5)).unwrap();
    let r = R + 2.5;
    assert!((-c.rings[0].signed_area() - PI * r * r).abs() < 1e-3 * PI * r * r);
}

#[test]
fn bad_levels_are_errors() {
    let f = disc();
    for level in [3.0, -3.0, 7.0] {
        assert!(matches!(
            trace(&f, &TraceOptions::at_level(level)),
            Err(ContourError::LevelOutsideBand {
                lo: -3.0,
                hi: 3.0,
                ..
            })
        ));
    }
    assert_eq!(
        trace(&f, &TraceOptions::at_level(f64::NAN)),
        Err(ContourError::NonFiniteLevel)
    );
    let opts = TraceOptions {
        min_area: -1.0,
        ..TraceOptions::default()
    };
    assert!(matches!(
        trace(&f, &opts),
        Err(ContourError::InvalidMinArea(_))
    ));
    let unbounded = DenseField::new([0, 0], 1, 1, vec![-1.0]).unwrap();
    assert!(trace(&unbounded, &TraceOptions::at_level(1e30)).is_ok());
    let broken = unbounded.with_band(1.0, -1.0);
    assert!(matches!(
        trace(&broken, &TraceOptions::default()),
        Err(ContourError::InvalidBand { .. })
    ));
}

fn annulus(x: f64, y: f64) -> f64 {
    let r = radius(x, y, 30.0);
    (r - 25.0).max(15.0 - r)
}

#[test]
fn annulus_has_clockwise_outer_and_counter_clockwise_hole() {
    let f = sdf_field(61, 3.0, annulus);
    let c = trace(&f, &TraceOptions::default()).unwrap();
    assert_eq!(c.rings.len(), 2);
    check_simple_disjoint(&c.rings).unwrap();
    check_winding_parity(&c.rings).unwrap();
    let polys = assemble_polygons(c.rings);
    assert_eq!(polys.len(), 1);
    assert_eq!(polys[0].holes.len(), 1);
    let want = PI * (25.0f64.powi(2) - 15.0f64.powi(2));
    assert!((polys[0].area() - want).abs() < 2e-3 * want);
    assert!(polys[0].contains(DVec2::new(30.0, 50.0)));
    assert!(!polys[0].contains(DVec2::new(30.0, 30.0)));
}

#[test]
fn disc_inside_annulus_nests() {
    let f = sdf_field(61, 3.0, |x, y| annulus(x, y).min(radius(x, y, 30.0) - 8.0));
    let c = trace(&f, &TraceOptions::default()).unwrap();
    assert_eq!(c.rings.len(), 3);
    check_simple_disjoint(&c.rings).unwrap();
    check_winding_parity(&c.rings).unwrap();
    assert_eq!(c.rings.iter().filter(|r| r.is_clockwise()).count(), 2);
    let mut polys = assemble_polygons(c.rings);
    polys.sort_by(|a, b| a.area().total_cmp(&b.area()));
    assert_eq!(polys.len(), 2);
    assert!(polys[0].holes.is_empty());
    assert!((polys[0].area() - PI * 64.0).abs() < 0.01 * PI * 64.0);
    assert_eq!(polys[1].holes.len(), 1);
}

fn grid(rows: &[&[f32]]) -> DenseField {
    let h = rows.len();
    let w = rows[0].len();
    // rows[0] is the top row (largest j) so the literal reads like the picture.
    let values = rows.iter().rev().flat_map(|r| r.iter().copied()).collect();
    DenseField::new([0, 0], w, h, values).unwrap()
}

#[test]
fn single_saddle_uses_the_centre_value() {
    // Centre (a d - b c) / (a + d - b - c) = 0 → outside: two separate corners.
    let c = trace(
        &grid(&[&[1.0, -1.0], &[-1.0, 1.0]]),
        &TraceOptions::default(),
    )
    .unwrap();
    assert_eq!(c.rings.len(), 2);
    check_simple_disjoint(&c.rings).unwrap();
    // Centre -0.5 → inside: the two corners join.
    let c = trace(
        &grid(&[&[1.0, -2.0], &[-2.0, 1.0]]),
        &TraceOptions::default(),
    )
    .unwrap();
    assert_eq!(c.rings.len(), 1);
    assert!(c.rings[0].is_clockwise());
}

/// Samples exactly at the level are nudged apart by EDGE_MARGIN; at the i32 lattice's edges
/// 1e-9 is below f64's resolution (2^-21 there), and the ring touched itself where two
/// crossings rounded onto one lattice point (found by the tracer's fuzz loop, case 1232, at
/// (2147483612, -2147483645)). The margin grows with the coordinate, so the same field gives a
/// simple ring at every origin.
#[test]
fn level_samples_stay_apart_at_the_lattice_edges() {
    let values = vec![
        -3.989222e-10,
        -2.0,
        1.5,
        0.5,
        0.0,
        -1.0,
        -5.2264966e-31,
        -8.163577e-13,
        -0.5,
        -1.0,
    ];
    let opts = TraceOptions::default().without_corners();
    let (lo, hi) = (i32::MIN + LATTICE_MARGIN, i32::MAX - LATTICE_MARGIN);
    for origin in [
        [0, 0],
        [2_147_483_612, -2_147_483_630],
        [hi - 5, -3],
        [7, lo],
    ] {
        let field = DenseField::new(origin, 5, 2, values.clone()).unwrap();
        let c = trace(&field, &opts).unwrap();
        assert_eq!(c.rings.len(), 1, "origin {origin:?}");
        check_ring_basic(&c.rings[0]).unwrap();
        check_simple_disjoint(&c.rings).unwrap_or_else(|e| panic!("origin {origin:?}: {e}"));
    }
}

#[test]
fn checkerboards() {
    // Crossings on the lattice edges, checked without corners; saddles by the bilinear
    // centre alone (these fields are not distances).
    let plain = TraceOptions {
        distance_unit: None,
        ..TraceOptions::default().without_corners()
    };
    let board = |inside: f32| {
        DenseField::from_fn(
            [0, 0],
            6,
            6,
            |i, j| if (i + j) % 2 == 0 { inside } else { 1.0 },
        )
        .unwrap()
    };
    // Centre exactly 0 → outside: every inside sample is its own diamond.
    let c = trace(&board(-1.0), &plain).unwrap();
    assert_eq!(c.rings.len(), 18);
    assert!(c.rings.iter().all(Ring::is_clockwise));
    check_simple_disjoint(&c.rings).unwrap();
    check_edge_coverage(&board(-1.0), &c.rings, 0.0, [0, 0], [5, 5]).unwrap();
    // Centre negative → inside: one connected region, outside samples become holes.
    let f = board(-1.5);
    let c = trace(&f, &plain).unwrap();
    check_simple_disjoint(&c.rings).unwrap();
    check_winding_parity(&c.rings).unwrap();
    check_edge_coverage(&f, &c.rings, 0.0, [0, 0], [5, 5]).unwrap();
    let polys = assemble_polygons(c.rings);
    assert_eq!(polys.len(), 1);
    // Interior outside samples (1,2)...: those not on the border.
    assert_eq!(polys[0].holes.len(), 8);
}

#[test]
fn ring_through_one_saddle_twice_is_not_cut_short() {
    // Crossings on the lattice edges, checked without corners; saddles by the bilinear
    // centre alone (these fields are not distances).
    let plain = TraceOptions {
        distance_unit: None,
        ..TraceOptions::default().without_corners()
    };
    // A "C" of inside samples whose tips (1,1) and (2,2) meet diagonally in saddle cell (1,1).
    let c_shape = |inside: f32| {
        let ins = [(1, 1), (1, 0), (2, 0), (3, 0), (3, 1), (3, 2), (2, 2)];
        DenseField::from_fn([0, 0], 5, 4, move |i, j| {
            if ins.contains(&(i, j)) {
                inside
            } else {
                1.0
            }
        })
        .unwrap()
    };
    let f = c_shape(-1.0);
    let c = trace(&f, &plain).unwrap();
    assert_eq!(c.rings.len(), 1, "separated saddle: one ring around the C");
    check_simple_disjoint(&c.rings).unwrap();
    check_edge_coverage(&f, &c.rings, 0.0, [0, 0], [4, 3]).unwrap();
    let on_saddle = c.rings[0]
        .points
        .iter()
        .filter(|p| (1.0..=2.0).contains(&p.x) && (1.0..=2.0).contains(&p.y))
        .count();
    assert_eq!(
        on_saddle, 4,
        "the ring crosses all four edges of the saddle cell"
    );
    let f = c_shape(-2.0);
    let c = trace(&f, &plain).unwrap();
    assert_eq!(
        c.rings.len(),
        2,
        "joined saddle: outer ring plus a hole at (2,1)"
    );
    check_winding_parity(&c.rings).unwrap();
}

#[test]
fn exact_zeros_count_as_outside() {
    // A zero sample surrounded by inside ones: a hole of area ~1e-18, dropped as a speck.
    let f = grid(&[&[-1.0, -1.0, -1.0], &[-1.0, 0.0, -1.0], &[-1.0, -1.0, -1.0]]);
    let c = trace(&f, &TraceOptions::default()).unwrap();
    assert_eq!(c.rings.len(), 1);
    assert_eq!(c.dropped_specks, 1);
    let keep_all = TraceOptions {
        min_area: 0.0,
        ..TraceOptions::default()
    };
    let c = trace(&f, &keep_all).unwrap();
    assert_eq!(c.rings.len(), 2);
    check_simple_disjoint(&c.rings).unwrap();
    check_winding_parity(&c.rings).unwrap();
    // Two blobs meeting at one zero sample do not touch.
    let f = grid(&[&[1.0, 1.0, 1.0], &[-1.0, 0.0, -1.0], &[1.0, 1.0, 1.0]]);
    let c = trace(&f, &TraceOptions::default()).unwrap();
    assert_eq!(c.rings.len(), 2);
    check_simple_disjoint(&c.rings).unwrap();
}

#[test]
fn deterministic_and_border_closing() {
    // Crossings on the lattice edges, checked without corners.
    let plain = TraceOptions::default().without_corners();
    // Material touching the domain border closes along the padding.
    let f = DenseField::from_fn([-3, 4], 7, 5, |_, _| -1.0).unwrap();
    let a = trace(&f, &plain).unwrap();
    let b = trace(&f, &plain).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.rings.len(), 1);
    let bb = a.rings[0].bbox();
    assert!(bb.min.x < -3.0 && bb.max.x > 3.0 && bb.min.y < 4.0 && bb.max.y > 8.0);
    check_edge_coverage(&f, &a.rings, 0.0, [-3, 4], [3, 8]).unwrap();
    // Ring starts at the first crossing of the scan: the padding cell (-4, 3), entering
    // through its right edge.
    assert_eq!(a.rings[0].points[0].x, -3.0);
}

/// A narrow-band disc built tile by tile, like an OpenVDB section: dense tiles near the
/// surface, constant inside tiles, nothing outside.
fn narrow_band_disc(r: f64, c: f64, band: f64) -> TiledField {
    let mut f = TiledField::new(Some((-band, band)));
    let n = ((2.0 * c) as i32) / TILE + 1;
    for ty in 0..n {
        for tx in 0..n {
            let mut v = Box::new([0f32; 64]);
            for (k, s) in v.iter_mut().enumerate() {
                let i = tx * TILE + k as i32 % TILE;
                let j = ty * TILE + k as i32 / TILE;
                *s = (radius(f64::from(i), f64::from(j), c) - r).clamp(-band, band) as f32;
            }
            if v.iter().all(|&x| x == band as f32) {
                continue;
            }
            let tile = if v.iter().all(|&x| x == -band as f32) {
                Tile::Constant(-band as f32)
            } else {
                Tile::Dense(v)
            };
            f.insert([tx, ty], tile).unwrap();
        }
    }
    f
}

#[test]
fn tiled_narrow_band_disc() {
    let f = narrow_band_disc(100.0, 120.0, 3.0);
    let c = trace(&f, &TraceOptions::default()).unwrap();
    assert_eq!(c.rings.len(), 1);
    let area = -c.rings[0].signed_area();
    assert!((area - PI * 1e4).abs() < 1e-3 * PI * 1e4);
    let inner = trace(&f, &TraceOptions::at_level(-2.0)).unwrap();
    assert!(
        (-inner.rings[0].signed_area() - PI * 98.0f64.powi(2)).abs() < 1e-3 * PI * 98.0f64.powi(2)
    );
}

#[test]
fn world_mapping_keeps_winding() {
    let c = trace(&disc(), &TraceOptions::default()).unwrap();
    let h = 0.2;
    let origin = DVec2::new(-5.0, 1.0);
    let w = c.rings[0].map(|p| origin + p * h);
    assert!(w.is_clockwise());
    assert!((w.signed_area() - c.rings[0].signed_area() * h * h).abs() < 1e-9);
}

#[test]
fn constant_tiles_alone_are_traced_like_dense_samples() {
    // Inside tiles with no dense tile anywhere: a 2×2 block, a diagonal neighbour touching it
    // at one corner, an isolated tile across a gap, and a tile of another inside value.
    let mut t = TiledField::new(Some((-2.0, 2.0)));
    for key in [[0, 0], [1, 0], [0, 1], [1, 1], [2, 2], [5, 1]] {
        t.insert(key, Tile::Constant(-1.0)).unwrap();
    }
    t.insert([2, 1], Tile::Constant(-0.5)).unwrap();
    t.insert([3, 3], Tile::Constant(2.0)).unwrap(); // same as the outside: no border
                                                    // Borders with absent tiles are no candidates, so surround the tiles with outside ones.
    for ty in -1..=4 {
        for tx in -1..=6 {
            if t.tile([tx, ty]).is_none() {
                t.insert([tx, ty], Tile::Constant(2.0)).unwrap();
            }
        }
    }
    let dense = DenseField::from_fn([-8, -8], 72, 56, |i, j| t.value(i, j) as f32)
        .unwrap()
        .with_band(-2.0, 2.0);
    for level in [0.0, -0.75] {
        let a = trace(&t, &TraceOptions::at_level(level)).unwrap();
        let b = trace(&dense, &TraceOptions::at_level(level)).unwrap();
        assert!(!a.rings.is_empty());
        assert_eq!(canonical(&a.rings), canonical(&b.rings), "level {level}");
        check_simple_disjoint(&a.rings).unwrap();
        check_winding_parity(&a.rings).unwrap();
    }
}

/// Sample (0, 0) flips sign on every read: the walk must notice, not loop or panic.
struct Flicker(std::cell::Cell<u32>);

impl ScalarField for Flicker {
    fn value(&self, i: i32, j: i32) -> f64 {
        if (i, j) != (0, 0) {
            return 1.0;
        }
        let n = self.0.get();
        self.0.set(n + 1);
        if n.is_multiple_of(2) {
            -1.0
        } else {
            1.0
        }
    }

    fn for_each_candidate_cell(&self, f: &mut dyn FnMut(i32, i32)) {
        for j in -1..=0 {
            for i in -1..=0 {
                f(i, j);
            }
        }
    }
}

#[test]
fn inconsistent_fields_are_reported() {
    let plain = TraceOptions::default().without_corners();
    let r = trace(&Flicker(std::cell::Cell::new(0)), &plain);
    assert!(
        matches!(r, Err(ContourError::InconsistentField { .. })),
        "{r:?}"
    );
    // Corners read more samples, so whether the flicker shows depends on the count of reads;
    // either way the walk ends.
    let r = trace(&Flicker(std::cell::Cell::new(0)), &TraceOptions::default());
    assert!(
        r.is_ok() || matches!(r, Err(ContourError::InconsistentField { .. })),
        "{r:?}"
    );
}

#[test]
fn fields_and_results_are_thread_safe() {
    fn send_sync<T: Send + Sync>() {}
    send_sync::<DenseField>();
    send_sync::<TiledField>();
    send_sync::<Contours>();
    send_sync::<Polygon>();
    send_sync::<ContourError>();
}

/// Mean and worst distance from an exact corner to the nearest ring point, and worst distance
/// of a ring point more than 1.5 cells from every corner to the polygon's boundary, over
/// offsets and turns of a 20 × 12 rectangle and a hexagon of circumradius 12.
fn corner_errors(feature: Option<f64>) -> (f64, f64, f64) {
    let (mut sum, mut count, mut worst, mut face) = (0.0, 0.0, 0.0f64, 0.0f64);
    for k in 0..24 {
        let turn = f64::from(k) * 0.13;
        let c = DVec2::new(
            20.0 + 0.37 * f64::from(k % 5),
            20.0 + 0.23 * f64::from(k % 7),
        );
        let poly: Vec<DVec2> = if k % 2 == 0 {
            [(-10.0, -6.0), (10.0, -6.0), (10.0, 6.0), (-10.0, 6.0)]
                .map(|(x, y)| c + DVec2::from_angle(turn).rotate(DVec2::new(x, y)))
                .to_vec()
        } else {
            (0..6)
                .map(|m| c + 12.0 * DVec2::from_angle(turn + PI / 3.0 * f64::from(m)))
                .collect()
        };
        let f = DenseField::from_fn([0, 0], 41, 41, |i, j| {
            convex_sdf(&poly, DVec2::new(f64::from(i), f64::from(j))).clamp(-3.0, 3.0) as f32
        })
        .unwrap()
        .with_band(-3.0, 3.0);
        let opts = TraceOptions {
            feature_angle_deg: feature,
            ..TraceOptions::default()
        };
        let rings = trace(&f, &opts).unwrap().rings;
        assert_eq!(rings.len(), 1);
        for &q in &poly {
            let d = rings[0]
                .points
                .iter()
                .map(|p| p.distance(q))
                .fold(f64::INFINITY, f64::min);
            (sum, count, worst) = (sum + d, count + 1.0, worst.max(d));
        }
        for &p in &rings[0].points {
            if poly.iter().all(|q| q.distance(p) > 1.5) {
                face = face.max(convex_sdf(&poly, p).abs());
            }
        }
    }
    (sum / count, worst, face)
}

#[test]
fn feature_corners_come_closer_to_the_exact_corners() {
    let (plain_mean, plain_worst, plain_face) = corner_errors(None);
    let (mean, worst, face) = corner_errors(Some(DEFAULT_FEATURE_ANGLE_DEG));
    eprintln!(
        "corner error mean/worst (cells): without corners {plain_mean:.3}/{plain_worst:.3}, \
         with {mean:.3}/{worst:.3}; faces {plain_face:.4} / {face:.4}"
    );
    assert!(
        plain_mean > 0.3,
        "marching squares cuts corners: {plain_mean}"
    );
    assert!(
        mean < 0.05 && worst < plain_worst,
        "corners {mean}, {worst}"
    );
    assert!(
        face <= plain_face + 1e-9 && face < 0.01,
        "face error {face} cells"
    );
}

/// Thin wedges (10°-30° tips) at many turns and offsets: the sampling cuts each tip into
/// pieces; with the distance rules every wedge is one ring, as its exact section.
#[test]
fn thin_tips_give_one_ring() {
    let (mut with, mut without, mut cases) = (0, 0, 0);
    for k in 0..40 {
        let deg = [10.0f64, 15.0, 20.0, 30.0][k % 4];
        let turn = 0.37 * k as f64;
        let c = DVec2::new(30.0 + 0.13 * (k % 7) as f64, 30.0 + 0.29 * (k % 5) as f64);
        let dir = DVec2::from_angle(turn);
        let half = (deg / 2.0).to_radians().tan() * 20.0;
        // The tip at c + 20·dir, the base across c − 4·dir.
        let tip = c + 20.0 * dir;
        let base = c - 4.0 * dir;
        let n = dir.perp() * (half * 24.0 / 20.0);
        let poly = [tip, base + n, base - n];
        let f = DenseField::from_fn([0, 0], 61, 61, |i, j| {
            convex_sdf(&poly, DVec2::new(f64::from(i), f64::from(j))).clamp(-3.0, 3.0) as f32
        })
        .unwrap()
        .with_band(-3.0, 3.0);
        let count = |distance_unit| {
            let opts = TraceOptions {
                distance_unit,
                ..TraceOptions::default()
            };
            trace(&f, &opts).unwrap().rings.len()
        };
        with += count(Some(1.0)) - 1;
        without += count(None) - 1;
        cases += 1;
    }
    eprintln!("thin tips: {with} rings too many with the distance rules, {without} without, {cases} wedges");
    assert!(without > 0);
    assert_eq!(with, 0);
}
