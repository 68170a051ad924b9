//! Hybrid-cell queries on real grids: build state volumes, collision verdicts and drops on
//! analytic shapes whose answers are known.

use glam::{DVec2, DVec3, Vec3};
use levelset_grid::levelset_cam::{CheckSettings, Part};
use levelset_grid::{
    Axis, BuildState, CollisionModel, CollisionSettings, CuttingTool, LevelSetGrid, Pose,
    TriangleMesh,
};

fn tool(spec: &str, holder: Option<&str>) -> CuttingTool {
    CuttingTool::new(spec.parse().unwrap(), holder.map(|h| h.parse().unwrap()))
}

#[test]
fn partial_sphere_volumes_follow_the_front_and_end_at_the_whole_part() {
    let r = 5.0;
    let part = LevelSetGrid::sphere(DVec3::ZERO, r, 0.1, 3.0).unwrap();
    let whole = part.measure().unwrap().volume;
    let mut state = BuildState::new(&part, Axis::Z).unwrap();
    assert_eq!(state.partial().active_voxel_count(), 0);
    let mut last = 0.0;
    for i in 1..=25 {
        let z = -r + 0.4 * f64::from(i);
        state.deposit_to(z).unwrap();
        let v = state.partial().measure().unwrap().volume;
        // A spherical cap of height z + r.
        let hgt = (z + r).min(2.0 * r);
        let exact = std::f64::consts::PI * hgt * hgt * (3.0 * r - hgt) / 3.0;
        assert!(
            (v - exact).abs() < 0.01 * exact + 0.5,
            "z {z}: {v} vs {exact}"
        );
        assert!(v > last);
        last = v;
    }
    state.deposit_to(r + 1.0).unwrap();
    let v = state.partial().measure().unwrap().volume;
    assert!((v - whole).abs() < 1e-4 * whole, "{v} vs {whole}");
    assert!((state.built_fraction() - 1.0).abs() < 1e-9);
    assert!(state.deposit_to(f64::NAN).is_err());
}

#[test]
fn volumes_do_not_depend_on_where_a_front_or_a_part_lies_within_the_voxels() {
    let (r, h) = (10.0, 0.2);
    let exact_ball = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
    for c in [DVec3::ZERO, DVec3::new(31.03, -47.01, 83.07)] {
        let part = LevelSetGrid::sphere(c, r, h, 3.0).unwrap();
        let whole = part.measure().unwrap().volume;
        // levelSetMeasure: 3.4e-4 too large.
        assert!(
            ((whole - exact_ball) / exact_ball).abs() < 2e-5,
            "{whole} vs {exact_ball}"
        );
        // Caps whose flat top sits anywhere within one voxel: levelSetMeasure's error swung
        // from 0.11 to 0.28 % (0.65 to 1.9 mm³) over the voxel.
        let errors: Vec<f64> = (0..=10)
            .map(|i| {
                let top = -5.0 + 0.02 * f64::from(i);
                let mut state = BuildState::new(&part, Axis::Z).unwrap();
                state.deposit_to(c.z + top).unwrap();
                let v = state.partial().measure().unwrap().volume;
                let hgt = top + r;
                v - std::f64::consts::PI * hgt * hgt * (3.0 * r - hgt) / 3.0
            })
            .collect();
        let (lo, hi) = errors
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &e| (lo.min(e), hi.max(e)));
        assert!(
            hi - lo < 0.15 && hi.abs() < 0.8,
            "cap volume errors {errors:?}"
        );
    }
}

#[test]
fn volumes_of_parts_with_sharp_edges_carry_no_edge_bias() {
    // Cylinders from meshes: each has two sharp 90° rims. A single smeared Heaviside less a
    // curvature estimate read them 0.02–0.05 % too large (the bias grew with the rims' length).
    let h = 0.2;
    for (r, offset) in [(2.0f32, 0.0f32), (2.0, 0.091), (4.0, 0.037), (4.0, 0.143)] {
        let base = Vec3::new(offset, 2.0 * offset, 3.0 * offset - 0.03);
        let mesh = TriangleMesh::cylinder(base, r, 10.0, 256).unwrap();
        let exact = mesh.volume();
        let part = LevelSetGrid::from_mesh(&mesh, &levelset_grid::BuildSettings::new(h)).unwrap();
        let whole = part.measure().unwrap().volume;
        assert!(
            ((whole - exact) / exact).abs() < 1.5e-4,
            "r {r} offset {offset}: {whole} vs {exact}"
        );
        let mut state = BuildState::new(&part, Axis::Z).unwrap();
        for height in [2.0, 4.0, 7.0] {
            state.deposit_to(f64::from(base.z) + height).unwrap();
            let v = state.partial().measure().unwrap().volume;
            let cut = exact * height / 10.0;
            assert!(
                ((v - cut) / cut).abs() < 1.5e-4,
                "r {r} offset {offset} height {height}: {v} vs {cut}"
            );
        }
    }
}

#[test]
fn layer_deposits_fill_interior_tiles_as_one_deposit_does() {
    // A box wide enough to hold tiles above the leaf level (128-voxel regions) inside: deposits
    // visit only the nodes of their slab, and must meet these tiles as they meet leaves.
    let (lo, hi) = (
        DVec3::new(-150.0, -140.0, -130.0),
        DVec3::new(150.0, 140.0, 130.0),
    );
    let part = LevelSetGrid::cuboid(lo, hi, 1.0, 3.0).unwrap();
    let probes: Vec<DVec3> = (0..=20)
        .flat_map(|i| (0..=20).map(move |j| (i, j)))
        .flat_map(|(i, j)| (0..=20).map(move |k| DVec3::new(i as f64, j as f64, k as f64)))
        .map(|t| lo - 10.0 + (hi - lo + 20.0) * t / 20.0)
        .collect();
    for axis in [Axis::X, Axis::Y, Axis::Z] {
        let a = axis.index();
        let mut layers = BuildState::new(&part, axis).unwrap();
        let mut once = BuildState::new(&part, axis).unwrap();
        let mid = 0.5 * (lo[a] + hi[a]) + 7.3;
        let mut h = lo[a] - 2.0;
        while h < mid {
            h = (h + 1.0).min(mid);
            layers.deposit_to(h).unwrap();
        }
        once.deposit_to(mid).unwrap();
        assert!(
            layers.partial().identical(once.partial()).unwrap(),
            "{axis}"
        );
        // The inactive values (the inside's sign) agree too, and the front is where it was asked.
        let (l, o) = (layers.partial(), once.partial());
        assert_eq!(
            l.sample(&probes).unwrap(),
            o.sample(&probes).unwrap(),
            "{axis}"
        );
        let mut size = hi - lo;
        size[a] = mid - lo[a];
        let exact = size.x * size.y * size.z;
        let v = l.measure().unwrap().volume;
        assert!((v - exact).abs() < 2e-3 * exact, "{axis}: {v} vs {exact}");
        // Layer by layer to the top: the part itself.
        while h < hi[a] + 4.0 {
            h += 1.0;
            layers.deposit_to(h).unwrap();
        }
        assert!(layers.partial().identical(&part).unwrap(), "{axis}");
        assert_eq!(
            layers.partial().sample(&probes).unwrap(),
            part.sample(&probes).unwrap()
        );
    }
}

#[test]
fn partial_part_slices_and_is_closed_at_the_front() {
    let part = LevelSetGrid::sphere(DVec3::ZERO, 5.0, 0.1, 3.0).unwrap();
    let mut state = BuildState::new(&part, Axis::Z).unwrap();
    state.deposit_layer(2.0).unwrap(); // from the bottom at z = -5 up to -3
    assert!((state.front() + 3.0).abs() < 0.06);
    let d = state
        .partial()
        .sample(&[
            DVec3::new(0.0, 0.0, -4.0),
            DVec3::new(0.0, 0.0, -2.9),
            DVec3::new(0.0, 0.0, 0.0),
        ])
        .unwrap();
    assert!(d[0] < -0.29 && d[1] > 0.0 && d[2] > 0.0, "{d:?}");
}

#[test]
fn collision_verdicts_and_drops_on_a_cylinder_are_exact() {
    // A cylinder of radius 10 from z = 0 to 10.
    let mesh = TriangleMesh::cylinder(Vec3::ZERO, 10.0, 10.0, 256).unwrap();
    let t = tool("ball:6:30", Some("20:40"));
    let model = CollisionModel::for_tool(&mesh, &t, &CollisionSettings::new(0.2)).unwrap();
    let s = CheckSettings {
        clearance_accuracy: 0.1,
        ..CheckSettings::default()
    };
    let poses: Vec<Pose> = [0.3, 0.05, -0.05, -1.0]
        .iter()
        .map(|dz| Pose::new(DVec3::new(1.0, 2.0, 10.0 + dz), DVec3::Z).unwrap())
        .collect();
    let v = model.check(&t, &poses, &s).unwrap();
    assert!(
        !v[0].collides && (v[0].clearance - 0.3).abs() < 0.035,
        "{:?}",
        v[0]
    );
    assert!(!v[1].collides);
    assert!(v[2].collides && v[2].part == Part::Cutter);
    assert!(v[3].collides);
    // Beside the cylinder, 1 mm from its wall, the holder (radius 10) overlaps the top.
    let side = Pose::new(DVec3::new(14.0, 0.0, -25.0), DVec3::Z).unwrap();
    let v = model.check(&t, &[side], &s).unwrap();
    assert_eq!((v[0].collides, v[0].part), (true, Part::Holder));
    // Drops: on the top face, the tip rests at 10; outside, it reaches the floor.
    let d = model
        .drop(
            &t,
            &[
                DVec2::new(0.0, 0.0),
                DVec2::new(5.0, 3.0),
                DVec2::new(30.0, 0.0),
            ],
            20.0,
            -5.0,
            &s,
        )
        .unwrap();
    for r in &d[..2] {
        assert!(
            r.contact && r.tip.z >= 10.0 - 0.006 && r.tip.z < 10.0 + 0.01,
            "{r:?}"
        );
    }
    assert!(!d[2].contact && (d[2].tip.z + 5.0).abs() < 1e-9);
    // A ball over the rim: its centre rests 3 from the rim's edge.
    let d = model
        .drop(&t, &[DVec2::new(11.0, 0.0)], 20.0, -5.0, &s)
        .unwrap();
    let exact = 10.0 + (9.0f64 - 1.0).sqrt() - 3.0;
    assert!(
        (d[0].tip.z - exact).abs() < 0.02,
        "{} vs {exact}",
        d[0].tip.z
    );
}

#[test]
fn narrow_bands_are_refused_for_tools() {
    let part = LevelSetGrid::sphere(DVec3::ZERO, 5.0, 0.2, 3.0).unwrap();
    let model = CollisionModel::from_grids(&part, None).unwrap();
    let t = tool("ball:6:30", None);
    let err = model
        .check(
            &t,
            &[Pose::new(DVec3::new(0.0, 0.0, 9.0), DVec3::Z).unwrap()],
            &CheckSettings::default(),
        )
        .unwrap_err();
    assert!(
        err.to_string().contains("distances up to 0.600 mm"),
        "{err}"
    );
}

#[test]
fn avoided_path_over_a_cylinder_is_clear() {
    let mesh = TriangleMesh::cylinder(Vec3::ZERO, 10.0, 10.0, 256).unwrap();
    let t = tool("ball:6:30", Some("20:40"));
    let model = CollisionModel::for_tool(&mesh, &t, &CollisionSettings::new(0.2)).unwrap();
    let path = [DVec3::new(-20.0, 0.0, 5.0), DVec3::new(20.0, 0.0, 5.0)];
    let s = levelset_grid::levelset_cam::AvoidSettings::new(0.5, 60.0);
    let out = model
        .avoid(&t, &path, DVec3::Z, &CheckSettings::default(), &s)
        .unwrap();
    assert!(out.all_clear && out.colliding_moves == 1, "{out:?}");
    let top = out.points.iter().map(|p| p.z).fold(f64::MIN, f64::max);
    assert!((top - 10.5).abs() < 0.05, "{top}");
}

#[test]
fn distance_volume_samples_are_the_grids_bit_for_bit() {
    use levelset_grid::DistanceVolume;
    let grid = LevelSetGrid::sphere(DVec3::new(0.3, -0.2, 0.1), 4.0, 0.1, 3.0).unwrap();
    let v = DistanceVolume::new(&grid).unwrap();
    // A spiral through the band, the inside and far outside, across leaf boundaries.
    let points: Vec<DVec3> = (0..20_000)
        .map(|i| {
            let t = f64::from(i) * 0.013;
            let r = 3.0 + 2.5 * (t * 0.37).sin();
            DVec3::new(r * t.cos(), r * t.sin(), 4.5 * (t * 0.11).sin())
        })
        .chain([DVec3::ZERO, DVec3::splat(100.0)])
        .collect();
    let expected = grid.sample(&points).unwrap();
    for (p, e) in points.iter().zip(expected) {
        assert_eq!(v.sample(*p).to_bits(), e.to_bits(), "at {p}");
    }
}

#[test]
fn distance_volume_gradients_are_the_interpolants() {
    use levelset_grid::levelset_cam::DistanceField;
    use levelset_grid::DistanceVolume;
    let (c, r, h) = (DVec3::new(0.3, -0.2, 0.1), 4.0, 0.1);
    let v = DistanceVolume::new(&LevelSetGrid::sphere(c, r, h, 3.0).unwrap()).unwrap();
    for i in 0..5_000 {
        let t = f64::from(i);
        let dir = DVec3::new((t * 0.7).cos(), (t * 0.7).sin(), (t * 0.013).cos()).normalize();
        let p = c + dir * (r - 0.2 + 0.4 * (t * 0.37).fract());
        // Central differences well inside the voxel the point lies in (on a voxel's face the
        // interpolant has two one-sided gradients).
        let f = (p / h).fract_gl();
        if f.min_element() < 0.01 || f.max_element() > 0.99 {
            continue;
        }
        let e = 1e-3 * h;
        let d = |u: DVec3| (v.sample(p + u * e) - v.sample(p - u * e)) / (2.0 * e);
        let numeric = DVec3::new(d(DVec3::X), d(DVec3::Y), d(DVec3::Z));
        let g = v.gradient(p);
        assert!((g - numeric).length() < 1e-2, "{g} vs {numeric} at {p}");
        assert!(
            (g.normalize() - dir).length() < 0.05,
            "{g} not along the normal {dir}"
        );
    }
}

#[test]
fn exact_distances_within_a_bound_are_the_full_searchs() {
    use levelset_grid::ExactDistance;
    let mesh = TriangleMesh::cylinder(Vec3::ZERO, 10.0, 10.0, 64).unwrap();
    let exact = ExactDistance::new(&mesh).unwrap();
    for i in 0..2_000 {
        let t = f64::from(i);
        let p = DVec3::new(
            14.0 * (t * 0.37).sin(),
            14.0 * (t * 0.61).cos(),
            5.0 + 8.0 * (t * 0.11).sin(),
        );
        let d = exact.distance(p);
        let within = exact.distance_within(p, d * (1.0 + 1e-9) + 1e-12);
        assert!(
            within.is_some_and(|w| (w - d).abs() < 1e-9),
            "{within:?} vs {d} at {p}"
        );
        if d > 1e-6 {
            assert_eq!(
                exact.distance_within(p, 0.99 * d),
                None,
                "beyond the bound at {p}"
            );
        }
    }
}

/// Every triangle's distance, the slow way: the answer the hierarchy's search, started from
/// whatever triangle the last query left behind, must equal.
fn nearest_by_brute_force(mesh: &TriangleMesh, p: DVec3) -> f64 {
    use parry3d_f64::math::Vector;
    use parry3d_f64::query::PointQuery;
    let v = |i: u32| {
        let v = mesh.vertices()[i as usize];
        Vector::new(f64::from(v.x), f64::from(v.y), f64::from(v.z))
    };
    let q = Vector::new(p.x, p.y, p.z);
    mesh.triangles()
        .iter()
        .map(|t| {
            parry3d_f64::shape::Triangle::new(v(t[0]), v(t[1]), v(t[2]))
                .distance_to_local_point(q, false)
        })
        .fold(f64::INFINITY, f64::min)
}

#[test]
fn exact_distances_are_the_nearest_triangles_whatever_the_last_query_was() {
    use levelset_grid::ExactDistance;
    // Two meshes queried in turn, at points that jump across and away from them: each query
    // starts from the triangle the other mesh's query left (an index past the smaller mesh's
    // end, or a triangle far from the point).
    let fine = TriangleMesh::cylinder(Vec3::ZERO, 10.0, 10.0, 64).unwrap();
    let coarse = TriangleMesh::cylinder(Vec3::new(30.0, 0.0, 0.0), 3.0, 20.0, 5).unwrap();
    let exact = [&fine, &coarse].map(|m| ExactDistance::new(m).unwrap());
    for i in 0..1_500_u32 {
        let t = f64::from(i);
        let k = (i % 2) as usize;
        let p = DVec3::new(
            40.0 * (t * 0.73).sin() + 15.0,
            25.0 * (t * 1.91).cos(),
            10.0 + 30.0 * (t * 0.29).sin(),
        );
        let mesh = [&fine, &coarse][k];
        let want = nearest_by_brute_force(mesh, p);
        let got = exact[k].distance(p);
        assert!((got - want).abs() < 1e-9, "{got} vs {want} at {p}");
        let within = exact[k].distance_within(p, want * 1.01 + 1e-9);
        assert!(within.is_some_and(|w| (w - want).abs() < 1e-9));
    }
}

#[test]
fn distance_volume_bounds_hold_and_stay_within_two_voxels_near_the_surface() {
    use levelset_grid::levelset_cam::DistanceField;
    use levelset_grid::DistanceVolume;
    let (c, r, h) = (DVec3::new(0.3, -0.2, 0.1), 4.0, 0.1);
    let grid = LevelSetGrid::sphere(c, r, h, 3.0).unwrap();
    let v = DistanceVolume::new(&grid).unwrap();
    let mut loosest: f64 = 0.0;
    // Points from the surface out to the band's edge, where a cell's nearest corner can lie
    // just beyond the cell's radius (the curvature bound's weak case).
    for i in 0..40_000 {
        let t = f64::from(i);
        let dir = DVec3::new(
            (t * 0.7).cos() * (t * 0.013).sin(),
            (t * 0.7).sin() * (t * 0.013).sin(),
            (t * 0.013).cos(),
        );
        let d = 0.25 * (t * 0.000_25).fract();
        let p = c + dir.normalize() * (r + d);
        let exact = (p - c).length() - r;
        let lb = v.lower_bound(p, 0.0);
        let ub = v.upper_bound(p);
        assert!(
            lb <= exact + 1e-4 && exact <= ub + 1e-4,
            "{lb} <= {exact} <= {ub} at {p}"
        );
        loosest = loosest.max(exact - lb);
    }
    assert!(
        loosest < 1.8 * h,
        "a lower bound {loosest} below the distance"
    );
}

#[test]
fn a_bead_builds_the_voxels_it_traverses() {
    let part = LevelSetGrid::sphere(DVec3::ZERO, 5.0, 0.05, 3.0).unwrap();
    let mut state = BuildState::new(&part, Axis::Z).unwrap();
    // A bead 1 mm wide and 0.5 mm high whose top runs along x at z = 0.5.
    let path = [DVec3::new(-6.0, 0.0, 0.5), DVec3::new(6.0, 0.0, 0.5)];
    state.deposit_path(&path, 1.0, 0.5).unwrap();
    // Exact: the sphere within |y| <= 0.5, 0 <= z <= 0.5.
    let n = 200;
    let mut exact = 0.0;
    for i in 0..n {
        for j in 0..n {
            let y = -0.5 + (f64::from(i) + 0.5) / f64::from(n);
            let z = 0.5 * (f64::from(j) + 0.5) / f64::from(n);
            exact += 2.0 * (25.0 - y * y - z * z).sqrt() * 0.5 / f64::from(n * n);
        }
    }
    let v = state.partial().measure().unwrap().volume;
    assert!((v - exact).abs() < 0.03 * exact, "{v} vs {exact}");
    let d = state
        .partial()
        .sample(&[
            DVec3::new(2.0, 0.0, 0.25),
            DVec3::new(2.0, 1.0, 0.25),
            DVec3::new(2.0, 0.0, -0.5),
        ])
        .unwrap();
    assert!(d[0] < 0.0 && d[1] > 0.0 && d[2] > 0.0, "{d:?}");
    // Layers below it keep it: after a deposit up to z = -1 the bead is still built.
    state.deposit_to(-1.0).unwrap();
    let d = state
        .partial()
        .sample(&[DVec3::new(2.0, 0.0, 0.25), DVec3::new(0.0, 0.0, -2.0)])
        .unwrap();
    assert!(d[0] < 0.0 && d[1] < 0.0, "{d:?}");
    assert!(state.deposit_path(&path[..1], 1.0, 0.5).is_err());
    assert!(state.deposit_path(&path, 0.0, 0.5).is_err());
}

#[test]
fn moves_are_checked_and_zero_length_moves_refused() {
    let mesh = TriangleMesh::cylinder(Vec3::ZERO, 10.0, 10.0, 128).unwrap();
    let t = tool("ball:6:30", None);
    let model = CollisionModel::for_tool(&mesh, &t, &CollisionSettings::new(0.25)).unwrap();
    let s = CheckSettings::default();
    let start = Pose::new(DVec3::new(-20.0, 0.0, 5.0), DVec3::Z).unwrap();
    let moves = [
        (start, DVec3::new(20.0, 0.0, 5.0)),
        (start, DVec3::new(-20.0, 0.0, 30.0)),
    ];
    let v = model.check_moves(&t, &moves, &s).unwrap();
    // The ball reaches the wall at x = -10 when its centre is 3 from it.
    let u = v[0].first_hit.unwrap();
    assert!(v[0].collides && (u * 40.0 - 7.0).abs() < 0.02, "{:?}", v[0]);
    assert!(!v[1].collides);
    assert!(model.check_moves(&t, &[(start, start.tip)], &s).is_err());
}

#[test]
fn removals_stay_removed_through_later_deposits_and_machine_the_base_too() {
    let r = 5.0;
    let part = LevelSetGrid::sphere(DVec3::ZERO, r, 0.1, 3.0).unwrap();
    let whole = part.measure().unwrap().volume;
    let plate = LevelSetGrid::cuboid(
        DVec3::new(-12.0, -12.0, -7.0),
        DVec3::new(12.0, 12.0, -4.0),
        0.1,
        3.0,
    )
    .unwrap();
    let plate_volume = plate.measure().unwrap().volume;
    let mut state = BuildState::on_base(&part, &plate, Axis::Z).unwrap();
    state.deposit_to(0.0).unwrap();
    let flat: levelset_grid::Cutter = "flat:4:20".parse().unwrap();
    // A plunge 2 mm below the front at the centre: a hole of π·2²·2.
    let hole = std::f64::consts::PI * 8.0;
    let plunge = Pose::new(DVec3::new(0.0, 0.0, 6.0), DVec3::Z).unwrap();
    let cut = state
        .remove(&flat, &[(plunge, DVec3::new(0.0, 0.0, -2.0))])
        .unwrap();
    assert!((cut.volume - hole).abs() < 0.01 * hole, "{}", cut.volume);
    // A cut in the air above the front removes nothing, now or later.
    let air = Pose::new(DVec3::new(-2.0, 0.0, 1.0), DVec3::Z).unwrap();
    let none = state
        .remove(&flat, &[(air, DVec3::new(2.0, 0.0, 1.0))])
        .unwrap();
    assert_eq!(none.volume, 0.0);
    // A groove across the plate clear of the part: 1 mm deep, 4 mm wide, 24 mm long.
    let groove = Pose::new(DVec3::new(-14.0, 9.0, -5.0), DVec3::Z).unwrap();
    let cut = state
        .remove(&flat, &[(groove, DVec3::new(14.0, 9.0, -5.0))])
        .unwrap();
    assert!((cut.volume - 96.0).abs() < 0.02 * 96.0, "{}", cut.volume);
    state.deposit_to(r + 1.0).unwrap();
    let d = state
        .partial()
        .sample(&[
            DVec3::new(0.0, 0.0, -1.0), // in the hole
            DVec3::new(0.0, 0.0, 1.0),  // built after the plunge
            DVec3::new(-2.0, 0.0, 1.5), // where the air cut went
            DVec3::new(0.0, 9.0, -4.5), // in the groove
        ])
        .unwrap();
    assert!(
        d[0] > 0.0 && d[1] < 0.0 && d[2] < 0.0 && d[3] > 0.0,
        "{d:?}"
    );
    let v = state.partial().measure().unwrap().volume;
    // The sphere dips 1 mm into the plate: that cap is counted once.
    let cap = std::f64::consts::PI * (3.0 * r - 1.0) / 3.0;
    let exact = whole + plate_volume - cap - hole - 96.0;
    assert!((v - exact).abs() < 0.01 * exact, "{v} vs {exact}");
    assert!(state.base().is_some());
}

/// spot (from LSG_MODELS, as MODELS scales it) and its collision model for `t` at 0.2 mm;
/// `None` without the models.
fn spot_for(t: &CuttingTool) -> Option<(TriangleMesh, CollisionModel)> {
    let dir = crate::common::models_dir()?;
    let spot = crate::common::MODELS
        .iter()
        .find(|m| m.file == "spot.obj")
        .unwrap();
    let mesh = crate::common::load(&dir, spot);
    let model = CollisionModel::for_tool(&mesh, t, &CollisionSettings::new(0.2)).unwrap();
    Some((mesh, model))
}

/// examples/partial_part's rounds 6 and 7 on spot, where avoided paths failed their re-check:
/// a retract beside the built part whose holder cells a too-low distance bound could not
/// clear, and planned points just inside the tolerance that the pose and move checks judged
/// differently.
#[test]
fn avoided_paths_on_spot_as_it_is_built_re_check_clear() {
    use levelset_grid::levelset_cam::analytic::{HalfSpace, Intersection};
    use levelset_grid::levelset_cam::{self, AvoidSettings};
    use levelset_grid::{BuildSettings, LayerPlan, PathSettings, Tool};
    let t = tool("ball:6:30", Some("20:40"));
    let Some((mesh, model)) = spot_for(&t) else {
        return;
    };
    let grid = LevelSetGrid::from_mesh(&mesh, &BuildSettings::new(0.2)).unwrap();
    let mut state = BuildState::new(&grid, Axis::Z).unwrap();
    let (z0, z1) = state.extent();
    let check = CheckSettings::default();
    let avoid = AvoidSettings::new(0.5, z1 + t.length() + 1.0);
    let (lo, hi) = mesh.bbox();
    let mut paths_checked = 0;
    for round in [6, 7] {
        state.deposit_to(z0 + 12.0 * f64::from(round)).unwrap();
        let mut s = PathSettings::new(
            Axis::Y,
            LayerPlan::EveryNthPlane(10),
            Tool::new(DVec3::Z, 80.0).unwrap(),
        );
        s.extent = Some((f64::from(lo.y), f64::from(hi.y)));
        let built = Intersection(&model, HalfSpace::below_z(state.front()));
        for p in state
            .surface_paths(&s)
            .unwrap()
            .iter()
            .flat_map(|l| &l.paths)
            .filter(|p| p.points.len() > 1)
        {
            let a = levelset_cam::avoid(&built, &t, &p.points, DVec3::Z, &check, &avoid).unwrap();
            assert!(
                a.all_clear,
                "round {round}: a path of {} points",
                p.points.len()
            );
            paths_checked += 1;
        }
    }
    assert!(paths_checked > 50, "{paths_checked} paths");
}

#[test]
fn a_line_across_spot_is_avoided_with_the_holder_and_re_checks_clear() {
    use levelset_grid::levelset_cam::{self, AvoidSettings};
    let t = tool("ball:6:30", Some("20:40"));
    let Some((mesh, model)) = spot_for(&t) else {
        return;
    };
    let (lo, hi) = mesh.bbox();
    let (lo, hi) = (lo.as_dvec3(), hi.as_dvec3());
    // Through the body at 30 % of its height: the holder meets the back where the cutter is
    // lifted over it, so lifts follow holder-aware drops.
    let (y, z) = (0.5 * (lo.y + hi.y), lo.z + 0.3 * (hi.z - lo.z));
    let path: Vec<DVec3> = (0..)
        .map(|i| lo.x - 10.0 + f64::from(i))
        .take_while(|&x| x <= hi.x + 10.0)
        .map(|x| DVec3::new(x, y, z))
        .collect();
    let s = AvoidSettings::new(0.5, hi.z + t.length() + 1.0);
    let a =
        levelset_cam::avoid(&model, &t, &path, DVec3::Z, &CheckSettings::default(), &s).unwrap();
    assert!(a.colliding_moves > 10 && a.lifted.iter().any(|&l| l));
    assert!(
        a.all_clear && a.retracts == 0,
        "{} retracts, clear {}",
        a.retracts,
        a.all_clear
    );
}
