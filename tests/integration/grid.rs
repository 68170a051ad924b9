//! LevelSetGrid: primitives, accessors, clip, CSG, files, threads.

use glam::{DVec3, IVec3};
use levelset_grid::{Error, LevelSetGrid};
use rand::rngs::SmallRng;
use rand::{RngExt, SeedableRng};

use crate::common::{missing, scratch};

/// `n` points spread evenly over a sphere (Fibonacci spiral).
fn sphere_points(centre: DVec3, radius: f64, n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 2.399_963_229_728_653; // golden angle
            let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
            let r = (1.0 - z * z).sqrt();
            centre + DVec3::new(r * t.cos(), r * t.sin(), z) * radius
        })
        .collect()
}

/// World centres of the active voxels with |φ| < `max_abs`.
fn band_points(g: &LevelSetGrid, max_abs: f32) -> Vec<DVec3> {
    let h = g.voxel_size();
    let mut out = Vec::new();
    g.for_each_active_batch(16, |ijk, v| {
        out.extend(
            ijk.iter()
                .zip(v)
                .filter(|(_, v)| v.abs() < max_abs)
                .map(|(c, _)| c.as_dvec3() * h),
        );
    })
    .unwrap();
    out
}

fn worst_gradient_error(g: &LevelSetGrid, pts: &[DVec3]) -> f64 {
    g.gradients(pts)
        .unwrap()
        .iter()
        .map(|d| (d.length() - 1.0).abs())
        .fold(0.0, f64::max)
}

#[test]
fn sphere_centre_is_minus_background_and_surface_is_zero() {
    let h = 0.2;
    let g = LevelSetGrid::sphere(DVec3::ZERO, 5.0, h, 3.0).unwrap();
    assert!((g.background() as f64 - 3.0 * h).abs() < 1e-6);
    assert_eq!(g.values_at(&[IVec3::ZERO]).unwrap()[0], -g.background());
    assert_eq!(g.sample(&[DVec3::ZERO]).unwrap()[0] as f32, -g.background());
    assert_eq!(
        g.sample(&[DVec3::splat(20.0)]).unwrap()[0] as f32,
        g.background()
    );
    let d = g.sample(&sphere_points(DVec3::ZERO, 5.0, 500)).unwrap();
    let worst = d.iter().fold(0f64, |m, v| m.max(v.abs()));
    assert!(worst < 0.05 * h, "max |phi| on the surface {worst}");
    // One voxel outside and inside the surface.
    let d = g
        .sample(&[DVec3::new(5.0 + h, 0.0, 0.0), DVec3::new(0.0, 5.0 - h, 0.0)])
        .unwrap();
    assert!(
        (d[0] - h).abs() < 0.05 * h && (d[1] + h).abs() < 0.05 * h,
        "{d:?}"
    );
}

/// The half width reads back as it was asked for, without the f32 noise of the background
/// (0.6f32 / 0.2 = 3.0000001192092896), from primitives and from meshes.
#[test]
fn half_width_reads_back_exactly() {
    for h in [0.05, 0.1, 0.2, 0.3, 0.7] {
        for w in [1.5, 3.0, 10.0] {
            let g = LevelSetGrid::sphere(DVec3::ZERO, 2.0, h, w).unwrap();
            assert_eq!(g.half_width(), w, "sphere at h = {h}");
            let g = LevelSetGrid::cuboid(DVec3::splat(-1.0), DVec3::splat(1.3), h, w).unwrap();
            assert_eq!(g.half_width(), w, "box at h = {h}");
        }
        // OpenVDB's sphere needs more than one voxel; the wrapper says so before it is asked.
        let e = LevelSetGrid::sphere(DVec3::ZERO, 2.0, h, 1.0).unwrap_err();
        assert!(
            matches!(
                e,
                Error::InvalidParameter {
                    name: "half_width",
                    ..
                }
            ),
            "{e:?}"
        );
    }
    let cube = levelset_grid::TriangleMesh::cylinder(glam::Vec3::ZERO, 1.3, 2.1, 24).unwrap();
    for w in [1.0, 3.0, 4.5] {
        let s = levelset_grid::BuildSettings::new(0.2).half_width(w);
        let g = LevelSetGrid::from_mesh(&cube, &s).unwrap();
        assert_eq!(g.half_width(), w, "cylinder mesh");
    }
}

#[test]
fn sphere_gradient_is_unit_in_the_band() {
    let h = 0.2;
    let g = LevelSetGrid::sphere(DVec3::new(1.0, -2.0, 0.5), 5.0, h, 3.0).unwrap();
    let pts = band_points(&g, (1.5 * h) as f32);
    assert!(pts.len() > 5000, "{} band voxels", pts.len());
    let worst = worst_gradient_error(&g, &pts);
    assert!(
        worst < 0.01,
        "max ||grad| - 1| = {worst} over {} voxels",
        pts.len()
    );
}

/// `n` seeded points in the cube ±7 (beyond a sphere of radius 5: band, inside tiles and
/// background), a quarter each free, on a voxel line along x, on one along z, at a voxel centre
/// (up to rounding: the points are k·h in world units).
fn mixed_points(h: f64, n: usize) -> Vec<DVec3> {
    let mut rng = SmallRng::seed_from_u64(7);
    (0..n)
        .map(|i| {
            let p = DVec3::from_array(rng.random()) * 14.0 - 7.0;
            let mut q = (p / h).round() * h;
            match i % 4 {
                0 => p,
                1 => {
                    q.x = p.x;
                    q
                }
                2 => {
                    q.z = p.z;
                    q
                }
                _ => q,
            }
        })
        .collect()
}

/// The sphere the kernel tests read, with `n` of `mixed_points` on its voxel size (0.1 as f32:
/// OpenVDB's sphere takes a float), asserting that the band, the inside tiles and the
/// background each get a fair share of them.
fn kernel_test_sphere(n: usize) -> (LevelSetGrid, Vec<DVec3>) {
    let g = LevelSetGrid::sphere(DVec3::new(0.31, -0.17, 0.05), 5.0, 0.1, 3.0).unwrap();
    let pts = mixed_points(g.voxel_size(), n);
    let bg = g.background() as f64;
    let d = g.sample(&pts).unwrap();
    let inside = d.iter().filter(|&&v| v == -bg).count();
    let outside = d.iter().filter(|&&v| v == bg).count();
    let band = d.len() - inside - outside;
    assert!(
        inside > n / 40 && outside > n / 40 && band > n / 40,
        "{inside} inside, {outside} outside, {band} in the band"
    );
    (g, pts)
}

/// The gradient kernel against its definition, central differences of `sample` one voxel
/// apart, at points of every kind (see `mixed_points`), across leaf boundaries.
#[test]
fn gradients_are_central_differences_of_samples() {
    let (g, pts) = kernel_test_sphere(40_000);
    let h = g.voxel_size();
    let grad = g.gradients(&pts).unwrap();
    let mut shifted = Vec::with_capacity(6 * pts.len());
    for p in &pts {
        for e in [DVec3::X, DVec3::Y, DVec3::Z] {
            shifted.extend([*p + e * h, *p - e * h]);
        }
    }
    let s = g.sample(&shifted).unwrap();
    let mut worst = 0f64;
    for (i, gr) in grad.iter().enumerate() {
        let d = &s[6 * i..6 * i + 6];
        let cd = DVec3::new(d[0] - d[1], d[2] - d[3], d[4] - d[5]) / (2.0 * h);
        worst = worst.max((*gr - cd).abs().max_element());
    }
    assert!(
        worst < 1e-5,
        "max |gradient - central difference| = {worst}"
    );
}

/// Batches go eight points at a time through the AVX-512 kernels where the CPU has it, single
/// points through the scalar ones: gradients, normals and samples get the same bits. On the
/// sphere's surface every chunk of eight is vectored; among `mixed_points` many hold a point
/// off the leaf table and fall back to the scalar kernel, point by point.
#[test]
fn batches_and_single_points_agree_bit_for_bit() {
    let (g, mut pts) = kernel_test_sphere(4_000);
    // A golden-angle spiral on the sphere, in order: coherent runs, as along a contour.
    let centre = DVec3::new(0.31, -0.17, 0.05);
    let m = 4_000;
    pts.extend((0..m).map(|i| {
        let z = 1.0 - 2.0 * (i as f64 + 0.5) / m as f64;
        let r = (1.0 - z * z).sqrt();
        let a = i as f64 * 2.399_963_229_728_653;
        centre + 5.0 * DVec3::new(r * a.cos(), r * a.sin(), z)
    }));
    assert_batch_is_single_points(&g, &pts);
}

/// The same deep inside a sphere whose interior holds a 128³ tile (the cube from the origin,
/// its far corner 111 voxels from the centre of a sphere of 120): the vector kernels' leaf
/// table takes such tiles from the tree's internal nodes, the scalar kernels from look-ups.
#[test]
fn batches_read_inside_tiles_like_single_points() {
    let centre = DVec3::splat(6.4);
    let g = LevelSetGrid::sphere(centre, 12.0, 0.1, 3.0).unwrap();
    let mut rng = SmallRng::seed_from_u64(3);
    let pts: Vec<DVec3> = (0..8_000)
        .map(|_| centre + (DVec3::from_array(rng.random()) * 2.0 - 1.0) * 12.5)
        .collect();
    let inside = g
        .sample(&pts)
        .unwrap()
        .iter()
        .filter(|&&d| d == -g.background() as f64)
        .count();
    assert!(inside > 1_000, "{inside} points in inside tiles");
    assert_batch_is_single_points(&g, &pts);
}

/// Gradients, normals and samples of `pts` as one batch against one call per point, bit for bit.
fn assert_batch_is_single_points(g: &LevelSetGrid, pts: &[DVec3]) {
    let bits = |v: DVec3| v.to_array().map(f64::to_bits);
    let grad = g.gradients(pts).unwrap();
    let levelset_grid::SurfaceNormals {
        normals: n,
        magnitudes: mag,
    } = g.normals(pts).unwrap();
    let s = g.sample(pts).unwrap();
    for (i, p) in pts.iter().enumerate() {
        let one = std::slice::from_ref(p);
        assert_eq!(
            s[i].to_bits(),
            g.sample(one).unwrap()[0].to_bits(),
            "sample at {p}"
        );
        let levelset_grid::SurfaceNormals {
            normals: n1,
            magnitudes: m1,
        } = g.normals(one).unwrap();
        assert_eq!(
            bits(grad[i]),
            bits(g.gradients(one).unwrap()[0]),
            "gradient at {p}"
        );
        assert_eq!(bits(n[i]), bits(n1[0]), "normal at {p}");
        assert_eq!(mag[i].to_bits(), m1[0].to_bits(), "magnitude at {p}");
    }
}

/// `sample` is OpenVDB's BoxSampler, bit for bit: its trilinearInterpolation (f32 lerps with
/// f64 weights, z then y then x) of the eight stored corner values.
#[test]
fn samples_are_box_sampler_trilinear_bit_for_bit() {
    let (g, pts) = kernel_test_sphere(20_000);
    let h = g.voxel_size();
    let ours = g.sample(&pts).unwrap();
    let lerp = |a: f32, b: f32, w: f64| a + (f64::from(b - a) * w) as f32;
    for (p, &s) in pts.iter().zip(&ours) {
        let q = *p * (1.0 / h);
        let c = q.floor();
        let f = q - c;
        let corners: Vec<IVec3> = (0..8)
            .map(|n| c.as_ivec3() + IVec3::new(n >> 2 & 1, n >> 1 & 1, n & 1))
            .collect();
        let v = g.values_at(&corners).unwrap();
        let x0 = lerp(lerp(v[0], v[1], f.z), lerp(v[2], v[3], f.z), f.y);
        let x1 = lerp(lerp(v[4], v[5], f.z), lerp(v[6], v[7], f.z), f.y);
        let expected = lerp(x0, x1, f.x);
        assert_eq!(s.to_bits(), f64::from(expected).to_bits(), "at {p}");
    }
}

/// Points off the voxel grid's range: non-finite ones give NaN, far finite ones the
/// background (a zero gradient, no normal).
#[test]
fn non_finite_and_far_points() {
    let g = LevelSetGrid::sphere(DVec3::ZERO, 2.0, 0.1, 3.0).unwrap();
    let pts = [
        DVec3::new(f64::NAN, 0.0, 0.0),
        DVec3::new(0.0, f64::INFINITY, 0.0),
        DVec3::splat(1e300),
        DVec3::new(-1e12, 0.0, 3.0),
    ];
    let s = g.sample(&pts).unwrap();
    let grad = g.gradients(&pts).unwrap();
    let levelset_grid::SurfaceNormals {
        normals: n,
        magnitudes: mag,
    } = g.normals(&pts).unwrap();
    for i in 0..2 {
        assert!(s[i].is_nan() && grad[i].is_nan() && n[i].is_nan() && mag[i].is_nan());
    }
    for i in 2..4 {
        assert_eq!(s[i], g.background() as f64);
        assert_eq!((grad[i], n[i], mag[i]), (DVec3::ZERO, DVec3::ZERO, 0.0));
    }
}

#[test]
fn box_centre_faces_and_gradient() {
    let h = 0.2;
    let (lo, hi) = (DVec3::new(-5.0, -4.0, -3.0), DVec3::new(5.0, 4.0, 3.0));
    let g = LevelSetGrid::cuboid(lo, hi, h, 3.0).unwrap();
    assert_eq!(g.values_at(&[IVec3::ZERO]).unwrap()[0], -g.background());
    // Points on each face, at least 1 mm from its edges.
    let mut face_pts = Vec::new();
    for axis in 0..3 {
        let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
        for side in [lo[axis], hi[axis]] {
            for a in 0..=10 {
                for b in 0..=10 {
                    let mut p = DVec3::ZERO;
                    p[axis] = side;
                    p[u] = lo[u] + 1.0 + (hi[u] - lo[u] - 2.0) * a as f64 / 10.0 + 0.013;
                    p[v] = lo[v] + 1.0 + (hi[v] - lo[v] - 2.0) * b as f64 / 10.0 - 0.007;
                    face_pts.push(p);
                }
            }
        }
    }
    let d = g.sample(&face_pts).unwrap();
    let worst = d.iter().fold(0f64, |m, v| m.max(v.abs()));
    assert!(worst < 0.05 * h, "max |phi| on the faces {worst}");
    // Band voxels near a face and at least 5 voxels from every edge and corner.
    let margin = 5.0 * h;
    let pts: Vec<DVec3> = band_points(&g, (1.5 * h) as f32)
        .into_iter()
        .filter(|p| {
            (0..3)
                .filter(|&a| p[a] > lo[a] + margin && p[a] < hi[a] - margin)
                .count()
                == 2
        })
        .collect();
    assert!(
        pts.len() > 2000,
        "{} band voxels away from edges",
        pts.len()
    );
    let worst = worst_gradient_error(&g, &pts);
    assert!(worst < 0.01, "max ||grad| - 1| = {worst}");
    // Outward normals on the faces.
    let n = g
        .gradients(&[DVec3::new(5.0, 0.0, 0.0), DVec3::new(0.0, 0.0, -3.0)])
        .unwrap();
    assert!(
        n[0].dot(DVec3::X) > 0.99 && n[1].dot(-DVec3::Z) > 0.99,
        "{n:?}"
    );
}

#[test]
fn eight_threads_sample_exactly_like_one() {
    let g = LevelSetGrid::sphere(DVec3::ZERO, 5.0, 0.1, 3.0).unwrap();
    let mut pts = sphere_points(DVec3::ZERO, 5.0, 20_000);
    pts.extend(sphere_points(DVec3::ZERO, 5.13, 20_000));
    pts.extend(sphere_points(DVec3::new(0.05, 0.0, 0.0), 4.91, 20_000));
    let one = g.sample(&pts).unwrap();
    let one_grad = g.gradients(&pts[..5000]).unwrap();
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    std::thread::scope(|s| {
        let handles: Vec<_> = (0..8)
            .map(|t| {
                let (g, pts) = (&g, &pts);
                s.spawn(move || {
                    let mut out = Vec::new();
                    // Different chunkings per thread, repeated, so the calls overlap.
                    for _ in 0..3 {
                        out.clear();
                        for c in pts.chunks(997 + 512 * t) {
                            out.extend(g.sample(c).unwrap());
                        }
                    }
                    (out, g.gradients(&pts[..5000]).unwrap())
                })
            })
            .collect();
        for h in handles {
            let (vals, grads) = h.join().unwrap();
            assert_eq!(bits(&vals), bits(&one));
            assert_eq!(grads, one_grad);
        }
    });
}

#[test]
fn clip_floors_both_corners_to_index_space() {
    let h = 0.2;
    let g = LevelSetGrid::sphere(DVec3::ZERO, 3.0, h, 3.0).unwrap();
    let slab = g
        .clip(DVec3::new(-10.0, -10.0, 0.19), DVec3::new(10.0, 10.0, 0.19))
        .unwrap();
    let b = slab.index_bbox().unwrap().unwrap();
    assert_eq!((b.min.z, b.max.z), (0, 0), "{b:?}");
    let mut n = 0;
    slab.for_each_active_batch(8, |ijk, v| {
        assert!(ijk.iter().all(|c| c.z == 0));
        assert_eq!(g.values_at(ijk).unwrap(), v);
        n += ijk.len();
    })
    .unwrap();
    assert!(n > 100 && n as u64 == slab.active_voxel_count());
    // k·h + h/2 selects index plane k.
    let slab = g
        .clip(DVec3::new(-10.0, -10.0, 0.3), DVec3::new(10.0, 10.0, 0.3))
        .unwrap();
    let b = slab.index_bbox().unwrap().unwrap();
    assert_eq!((b.min.z, b.max.z), (1, 1), "{b:?}");
    assert!(g.clip(DVec3::ONE, DVec3::ZERO).is_err());
}

#[test]
fn csg_union_difference_intersection() {
    let h = 0.25;
    let a = LevelSetGrid::sphere(DVec3::new(-2.0, 0.0, 0.0), 3.0, h, 3.0).unwrap();
    let b = LevelSetGrid::sphere(DVec3::new(2.0, 0.0, 0.0), 3.0, h, 3.0).unwrap();
    let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    let pts = [
        p(-4.0, 0.0, 0.0),
        p(0.0, 0.0, 0.0),
        p(4.0, 0.0, 0.0),
        p(0.0, 0.0, 2.5),
        p(8.0, 0.0, 0.0),
    ];

    let u = a.union(&b).unwrap();
    assert_eq!(u.is_inside(&pts).unwrap(), [true, true, true, false, false]);
    // Surface of A far from B, and of B far from A.
    let d = u
        .sample(&[p(-5.0, 0.0, 0.0), p(5.0, 0.0, 0.0), p(-2.0, 3.0, 0.0)])
        .unwrap();
    assert!(d.iter().all(|v| v.abs() < 0.01), "{d:?}");

    let diff = a.difference(&b).unwrap();
    assert_eq!(
        diff.is_inside(&pts).unwrap(),
        [true, false, false, false, false]
    );
    // The new surface is B's, inside A: φ = -φ_B = 0 at x = -1.
    let d = diff
        .sample(&[
            p(-1.0, 0.0, 0.0),
            p(-1.0 - h, 0.0, 0.0),
            p(-1.0 + h, 0.0, 0.0),
        ])
        .unwrap();
    assert!(
        d[0].abs() < 0.01 && (d[1] + h).abs() < 0.01 && (d[2] - h).abs() < 0.01,
        "{d:?}"
    );

    let i = a.intersection(&b).unwrap();
    assert_eq!(
        i.is_inside(&pts).unwrap(),
        [false, true, false, false, false]
    );
    let d = i
        .sample(&[p(1.0, 0.0, 0.0), p(-1.0, 0.0, 0.0), p(0.0, 0.0, 0.0)])
        .unwrap();
    assert!(
        d[0].abs() < 0.01 && d[1].abs() < 0.01 && d[2] as f32 == -i.background(),
        "{d:?}"
    );

    // The inputs are unchanged (every operation returns a new grid).
    assert!(
        a.is_inside(&[p(-4.0, 0.0, 0.0)]).unwrap()[0]
            && !a.is_inside(&[p(4.0, 0.0, 0.0)]).unwrap()[0]
    );
    // Different voxel sizes are refused.
    let c = LevelSetGrid::sphere(DVec3::ZERO, 3.0, 0.3, 3.0).unwrap();
    let e = a.union(&c).unwrap_err();
    assert!(
        matches!(e, Error::OpenVdb { .. }) && e.to_string().contains("same transform"),
        "{e}"
    );
}

#[test]
fn vdb_round_trip_is_identical() {
    let dir = scratch("grid-vdb");
    let mut g = LevelSetGrid::cuboid(
        DVec3::new(-1.0, -2.0, -3.0),
        DVec3::new(2.0, 1.0, 0.5),
        0.1,
        3.0,
    )
    .unwrap();
    g.set_name("part").unwrap();
    let path = dir.join("part.vdb");
    g.write_vdb(&path).unwrap();
    assert!(!path.with_extension("vdb.partial").exists());
    let back = LevelSetGrid::read_vdb(&path, None).unwrap();
    assert!(back.identical(&g).unwrap());
    assert_eq!(back.name().unwrap(), "part");
    assert_eq!(back.voxel_size(), g.voxel_size());
    let named = LevelSetGrid::read_vdb(&path, Some("part")).unwrap();
    assert!(named.identical(&g).unwrap());
    let e = LevelSetGrid::read_vdb(&path, Some("other")).unwrap_err();
    assert!(
        matches!(e, Error::Format { .. }) && e.to_string().contains("no grid named 'other'"),
        "{e}"
    );
    // A different grid is not identical.
    let other = LevelSetGrid::cuboid(
        DVec3::new(-1.0, -2.0, -3.0),
        DVec3::new(2.0, 1.0, 0.6),
        0.1,
        3.0,
    )
    .unwrap();
    assert!(!other.identical(&g).unwrap());
    // Overwriting an existing file replaces it.
    other.write_vdb(&path).unwrap();
    assert!(LevelSetGrid::read_vdb(&path, None)
        .unwrap()
        .identical(&other)
        .unwrap());
}

#[test]
fn try_clone_is_identical_and_independent() {
    let mut g = LevelSetGrid::sphere(DVec3::new(0.5, 0.0, 0.0), 2.0, 0.1, 3.0).unwrap();
    g.set_name("original").unwrap();
    let mut c = g.try_clone().unwrap();
    assert!(c.identical(&g).unwrap());
    assert_eq!(c.name().unwrap(), "original");
    c.set_name("copy").unwrap();
    assert_eq!(g.name().unwrap(), "original");
    let probe = [DVec3::new(2.5, 0.0, 0.0), DVec3::ZERO];
    let before = g.sample(&probe).unwrap();
    drop(g);
    assert_eq!(c.sample(&probe).unwrap(), before);
    assert!(c.clone().identical(&c).unwrap());
}

#[test]
fn demo_part_has_material_holes_and_dome() {
    let h = 0.5;
    let g = LevelSetGrid::demo_part(h).unwrap();
    let p = |x: f64, y: f64, z: f64| DVec3::new(x, y, z);
    let inside = [
        p(25.0, 0.0, 4.0),
        p(-25.0, -15.0, 2.0),
        p(0.0, 0.0, 4.0),
        p(0.0, 0.0, 17.0),
        p(0.0, -17.0, 7.0),
    ];
    let outside = [
        p(20.0, 10.0, 4.0),
        p(-20.0, 10.0, 4.0),
        p(20.0, -10.0, 4.0),
        p(-20.0, -10.0, 4.0),
        p(0.0, 0.0, 19.0),
        p(0.0, 0.0, -1.0),
        p(35.0, 0.0, 4.0),
        p(25.0, 0.0, 9.0),
    ];
    assert!(
        g.is_inside(&inside).unwrap().iter().all(|&b| b),
        "{:?}",
        g.sample(&inside).unwrap()
    );
    assert!(
        g.is_inside(&outside).unwrap().iter().all(|&b| !b),
        "{:?}",
        g.sample(&outside).unwrap()
    );
    // The dome's top at z = 4 + 14 = 18, the plate's top at z = 8, the hole wall at r = 4.
    let d = g
        .sample(&[p(0.0, 0.0, 18.0), p(25.0, 0.0, 8.0), p(24.0, 10.0, 4.0)])
        .unwrap();
    assert!(d.iter().all(|v| v.abs() < 0.1 * h), "{d:?}");
    let d = g
        .sample(&[p(0.0, 0.0, 18.0 + h), p(0.0, 0.0, 18.0 - h)])
        .unwrap();
    assert!(
        (d[0] - h).abs() < 0.1 * h && (d[1] + h).abs() < 0.1 * h,
        "{d:?}"
    );
}

#[test]
fn pyopenvdb_reads_our_files() {
    let probe = std::process::Command::new("/usr/bin/python3")
        .args(["-c", "import pyopenvdb"])
        .output();
    if !probe.as_ref().is_ok_and(|o| o.status.success()) {
        missing("python3 with pyopenvdb is not available (Debian: python3-openvdb)");
        return;
    }
    let mut g = LevelSetGrid::sphere(DVec3::new(0.3, -0.2, 0.1), 3.0, 0.15, 3.0).unwrap();
    g.set_name("sphere").unwrap();
    let path = scratch("pyopenvdb").join("sphere.vdb");
    g.write_vdb(&path).unwrap();
    let ijk = [
        IVec3::ZERO,
        IVec3::new(20, 0, 0),
        IVec3::new(-1, 21, 2),
        IVec3::new(0, 0, -19),
        IVec3::new(100, 0, 0),
    ];
    let coords: Vec<[i32; 3]> = ijk.iter().map(|c| c.to_array()).collect();
    let script = format!(
        "import json, sys, pyopenvdb as vdb\n\
         g = vdb.read(sys.argv[1], 'sphere')\n\
         a = g.getConstAccessor()\n\
         print(json.dumps({{'active': g.activeVoxelCount(), 'voxel': list(g.transform.voxelSize()),\n\
           'level_set': g.gridClass == vdb.GridClass.LEVEL_SET, 'type': type(g).__name__,\n\
           'values': [a.getValue(tuple(c)) for c in {coords:?}]}}))\n"
    );
    let out = std::process::Command::new("/usr/bin/python3")
        .args(["-c", &script, path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "python: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["active"].as_u64().unwrap(), g.active_voxel_count());
    for s in v["voxel"].as_array().unwrap() {
        assert!((s.as_f64().unwrap() - g.voxel_size()).abs() < 1e-12, "{v}");
    }
    assert_eq!(v["level_set"], serde_json::Value::Bool(true), "{v}");
    assert_eq!(v["type"], "FloatGrid");
    let ours = g.values_at(&ijk).unwrap();
    let theirs: Vec<f32> = v["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() as f32)
        .collect();
    assert_eq!(theirs, ours);
    assert!(
        ours.iter().any(|x| x.abs() < g.background()),
        "some probes are in the band: {ours:?}"
    );
}
