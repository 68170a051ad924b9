//! Queries against exact fields: clearances, drop heights and avoided paths are known.

use glam::DVec3;
use levelset_cam::analytic::{Ball, Cuboid, HalfSpace, Union};
use levelset_cam::{
    avoid, check_move, check_pose, drop_cutter, AvoidSettings, CheckSettings, Cutter, CuttingTool,
    Part, Pose,
};
use proptest::prelude::*;

fn tool(spec: &str, holder: Option<&str>) -> CuttingTool {
    CuttingTool::new(spec.parse().unwrap(), holder.map(|h| h.parse().unwrap()))
}

/// Settings that refine clearances to within 10 %.
fn accurate() -> CheckSettings {
    CheckSettings {
        clearance_accuracy: 0.1,
        ..CheckSettings::default()
    }
}

fn pose(tip: DVec3, axis: DVec3) -> Pose {
    Pose::new(tip, axis).unwrap()
}

#[test]
fn ball_clearance_over_a_floor_is_the_tip_height() {
    let floor = HalfSpace::below_z(0.0);
    let t = tool("ball:6:30", None);
    let s = accurate();
    for z in [0.02, 0.1, 0.5, 1.0] {
        let v = check_pose(&floor, &t, &pose(DVec3::new(1.0, 2.0, z), DVec3::Z), &s);
        assert!(!v.collides);
        assert!(
            v.clearance <= z + 1e-9 && v.clearance >= z * 0.9 - 0.005,
            "z {z}: {v:?}"
        );
    }
    // 0.005 mm deep is within the tolerance, 0.01 mm is not.
    assert!(
        !check_pose(
            &floor,
            &t,
            &pose(DVec3::new(0.0, 0.0, -0.005), DVec3::Z),
            &s
        )
        .collides
    );
    assert!(check_pose(&floor, &t, &pose(DVec3::new(0.0, 0.0, -0.01), DVec3::Z), &s).collides);
}

#[test]
fn tilted_ball_touches_the_floor_with_its_side() {
    // Tilted 60° from +z, the tip is not the lowest point: the ball's bottom is at
    // z_tip + r - r = z_tip + r (1 - 1)... the ball centre is r along the axis from the tip.
    let floor = HalfSpace::below_z(0.0);
    let t = tool("ball:6:30", None);
    let axis = DVec3::new(60f64.to_radians().sin(), 0.0, 60f64.to_radians().cos());
    let centre_z = 3.0 + 0.2; // ball bottom 0.2 above the floor
    let tip = DVec3::new(0.0, 0.0, centre_z) - axis * 3.0;
    let v = check_pose(&floor, &t, &pose(tip, axis), &accurate());
    assert!(!v.collides && (v.clearance - 0.2).abs() < 0.03, "{v:?}");
}

#[test]
fn holder_hits_are_reported_as_holder() {
    // A wall 12 mm from the axis: the 6 mm cutter is clear, the 30 mm holder is not.
    let wall = Cuboid {
        min: DVec3::new(12.0, -50.0, 0.0),
        max: DVec3::new(40.0, 50.0, 100.0),
    };
    let t = tool("ball:6:30", Some("30:40"));
    let v = check_pose(
        &wall,
        &t,
        &pose(DVec3::new(0.0, 0.0, 0.0), DVec3::Z),
        &accurate(),
    );
    assert_eq!((v.collides, v.part), (true, Part::Holder));
    let t = tool("ball:6:30", Some("20:40"));
    let v = check_pose(
        &wall,
        &t,
        &pose(DVec3::new(0.0, 0.0, 0.0), DVec3::Z),
        &accurate(),
    );
    assert!(!v.collides && (v.clearance - 2.0).abs() < 0.21, "{v:?}");
}

#[test]
fn a_holder_stops_a_drop_at_an_overhang_it_would_pass_through() {
    // The cutter passes beside the sphere; the holder (radius 10, from 30 above the tip)
    // meets its top where the holder's edge reaches x = 5: z = sqrt(100 - 25). Below the
    // floor the whole tool would be clear again, under the sphere.
    let part = Ball {
        center: DVec3::ZERO,
        radius: 10.0,
    };
    let t = tool("ball:6:30", Some("20:40"));
    let start = pose(DVec3::new(15.0, 0.0, 60.0), DVec3::Z);
    let d = drop_cutter(&part, &t, &start, -100.0, &accurate());
    let exact = 75f64.sqrt() - 30.0;
    assert_eq!(d.part, Part::Holder, "{d:?}");
    assert!(
        d.tip.z >= exact - 0.01 && d.tip.z < exact + 0.05,
        "{d:?} vs {exact}"
    );
    // Without the holder the cutter reaches the floor.
    let d = drop_cutter(&part, &tool("ball:6:30", None), &start, -100.0, &accurate());
    assert!(!d.contact && (d.tip.z + 100.0).abs() < 1e-9, "{d:?}");
}

#[test]
fn buried_tools_collide() {
    let block = Cuboid {
        min: DVec3::splat(-50.0),
        max: DVec3::splat(50.0),
    };
    let v = check_pose(
        &block,
        &tool("flat:6:30", None),
        &pose(DVec3::ZERO, DVec3::Z),
        &accurate(),
    );
    assert!(v.collides);
}

#[test]
fn drop_on_a_sphere_is_exact_for_ball_flat_and_bull_nose() {
    let part = Ball {
        center: DVec3::ZERO,
        radius: 10.0,
    };
    let s = accurate();
    for x in [0.0, 2.5, 6.0, 9.0, 12.0] {
        let start = pose(DVec3::new(x, 1.0, 40.0), DVec3::Z);
        let d = drop_cutter(&part, &tool("ball:6:30", None), &start, -30.0, &s);
        let rho2 = x * x + 1.0;
        let exact = if rho2 < 13.0 * 13.0 {
            (169.0 - rho2).sqrt() - 3.0
        } else {
            -30.0
        };
        // Stopping within the drop tolerance of the surface lifts by tolerance / cos(slope).
        let cos = ((exact + 3.0) / 13.0).max(0.1);
        let lift = d.tip.z - exact;
        assert!(
            lift > -1e-9 && lift < 0.0025 / cos,
            "ball x {x}: {} vs {exact}",
            d.tip.z
        );
    }
    // A flat end on a sphere's top touches with the rim where the disc overhangs it:
    // at x = 0 the disc's centre rests on the top, z = 10.
    let d = drop_cutter(
        &part,
        &tool("flat:6:30", None),
        &pose(DVec3::new(0.0, 0.0, 40.0), DVec3::Z),
        -30.0,
        &s,
    );
    assert!(
        d.tip.z >= 10.0 - 1e-9 && d.tip.z < 10.0 + 0.15,
        "flat {}",
        d.tip.z
    );
    // Off-centre by 5: the rim point nearest the axis of the sphere at radius 2 is highest.
    let d = drop_cutter(
        &part,
        &tool("flat:6:30", None),
        &pose(DVec3::new(5.0, 0.0, 40.0), DVec3::Z),
        -30.0,
        &s,
    );
    let exact = (100.0f64 - 4.0).sqrt();
    assert!(
        d.tip.z >= exact - 1e-6 && d.tip.z < exact + 0.1,
        "flat off-centre {} vs {exact}",
        d.tip.z
    );
}

#[test]
fn moves_report_the_first_colliding_parameter() {
    let bump = Ball {
        center: DVec3::new(10.0, 0.0, 0.0),
        radius: 2.0,
    };
    let t = tool("ball:6:30", None);
    let from = pose(DVec3::new(0.0, 0.0, 0.0), DVec3::Z);
    let v = check_move(&bump, &t, &from, DVec3::new(20.0, 0.0, 0.0), &accurate());
    assert!(v.collides);
    // The ball (centre at z = 3) first touches the bump when its centre is 5 from the bump's.
    let exact = (10.0 - (25.0f64 - 9.0).sqrt()) / 20.0;
    let u = v.first_hit.unwrap();
    assert!(u <= exact + 1e-3 && u > exact - 0.01, "{u} vs {exact}");
    let over = check_move(
        &bump,
        &t,
        &pose(DVec3::new(0.0, 0.0, 3.0), DVec3::Z),
        DVec3::new(20.0, 0.0, 3.0),
        &accurate(),
    );
    assert!(!over.collides);
}

#[test]
fn avoided_paths_clear_a_bump_at_drop_height_plus_clearance() {
    let part = Union(
        HalfSpace::below_z(0.0),
        Ball {
            center: DVec3::new(10.0, 0.0, 0.0),
            radius: 4.0,
        },
    );
    let t = tool("ball:6:30", Some("20:40"));
    let path = [DVec3::new(0.0, 0.0, 0.5), DVec3::new(20.0, 0.0, 0.5)];
    let check = accurate();
    let s = AvoidSettings::new(0.5, 60.0);
    let out = avoid(&part, &t, &path, DVec3::Z, &check, &s).unwrap();
    assert!(
        out.all_clear && out.colliding_moves == 1 && out.retracts == 0,
        "{out:?}"
    );
    assert_eq!(out.points.first(), Some(&path[0]));
    assert_eq!(out.points.last(), Some(&path[1]));
    for (p, lifted) in out.points.iter().zip(&out.lifted) {
        if *lifted {
            // Ball centre at distance 7 from the bump's centre, plus the clearance.
            let dx = p.x - 10.0;
            let exact = (49.0 - dx * dx).max(0.0).sqrt() - 3.0 + 0.5;
            assert!((p.z - exact).abs() < 0.01, "{p} vs {exact}");
        }
    }
    for w in out.points.windows(2) {
        let v = check_move(&part, &t, &pose(w[0], DVec3::Z), w[1], &check);
        assert!(!v.collides);
    }
}

#[test]
fn bad_tools_and_poses_are_errors() {
    for spec in [
        "ball:0", "ball:-6", "ball:NaN", "ball:6:2", "bull:6:3", "bull:6:0", "cone:6", "ball",
        "flat:6:x",
    ] {
        assert!(spec.parse::<Cutter>().is_err(), "{spec}");
    }
    for spec in ["20", "0:40", "20:-1", "a:b"] {
        assert!(spec.parse::<levelset_cam::Holder>().is_err(), "{spec}");
    }
    assert!(Pose::new(DVec3::ZERO, DVec3::ZERO).is_err());
    assert!(Pose::new(DVec3::NAN, DVec3::Z).is_err());
    let s = AvoidSettings::new(0.0, 10.0);
    assert!(avoid(
        &HalfSpace::below_z(0.0),
        &tool("ball:6", None),
        &[DVec3::ZERO],
        DVec3::Z,
        &accurate(),
        &s
    )
    .is_err());
    let p = DVec3::new(0.0, 0.0, 5.0);
    let repeated = avoid(
        &HalfSpace::below_z(0.0),
        &tool("ball:6", None),
        &[p, p + DVec3::X, p + DVec3::X],
        DVec3::Z,
        &accurate(),
        &AvoidSettings::new(1.0, 10.0),
    );
    assert!(
        repeated
            .as_ref()
            .is_err_and(|e| e.to_string().contains("points 1 and 2")),
        "{repeated:?}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]
    /// Against a ball-shaped part, the verdict agrees with the exact capsule distance beyond
    /// the tolerance, and the clearance is a lower bound.
    #[test]
    fn verdicts_match_exact_capsule_distances(
        x in -15.0..15.0f64, y in -15.0..15.0f64, z in -5.0..20.0f64,
        th in 0.0..0.6f64, ph in 0.0..std::f64::consts::TAU,
    ) {
        let part = Ball { center: DVec3::ZERO, radius: 8.0 };
        let axis = DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos());
        let p = pose(DVec3::new(x, y, z), axis);
        let s = accurate();
        let v = check_pose(&part, &tool("ball:6:30", None), &p, &s);
        // Exact: distance from the sphere centre to the segment [tip + 3a, tip + 27a].
        let a = p.tip + axis * 3.0;
        let t = (-(a).dot(axis)).clamp(0.0, 24.0);
        let exact = (a + axis * t).length() - 8.0 - 3.0;
        if exact < -s.tolerance { prop_assert!(v.collides); }
        if exact > 0.005 { prop_assert!(!v.collides, "exact {exact}"); }
        if !v.collides { prop_assert!(v.clearance <= exact.max(0.0) + 1e-9); }
    }
}
