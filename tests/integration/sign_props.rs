//! Sign modes as properties (issue 14): random scenes of two to four disjoint closed shapes,
//! axis-aligned boxes and UV spheres, each placed against a box face across a slot 0.3 to 2
//! voxels wide, where inside and outside are known exactly: a point is inside iff it is
//! strictly inside one box or one sphere's polyhedron (convex: its quads are planar
//! trapezoids). Exact, Auto and Winding must sign every band voxel off the surface as the
//! scene does, and every voxel beyond the band too, and may change the flood fill's band only
//! where its sign was wrong; Flood must stay OpenVDB's plain build.

use std::collections::HashMap;
use std::f64::consts::TAU;
use std::fmt;

use glam::{DVec3, IVec3, Vec3};
use levelset_grid::{reference, BuildSettings, LevelSetGrid, SignMode, SignReport, TriangleMesh};
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{TriMesh, TriMeshFlags};
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

use crate::common::{cuboid, uv_sphere};
use crate::sign::band;

/// Slots narrower than this (voxels) between any two shapes are not placed: below it the two
/// walls are nearly one surface in OpenVDB's f32 index arithmetic.
const MIN_CLEARANCE: f64 = 0.25;

/// Pairs of shapes closer than this (voxels) are listed as slots in a scene's description.
const NEAR: f64 = 3.0;

/// How a shape is attached to a box face of the scene built so far.
#[derive(Debug, Clone)]
struct Attach {
    /// Index into the scene's boxes so far (modulo their count).
    parent: usize,
    axis: usize,
    positive: bool,
    /// The slot's width, voxels.
    gap: f64,
    /// The shape's centre across the face, in halves of the parent's extent from its centre.
    lateral: [f64; 2],
    kind: AttachKind,
}

#[derive(Debug, Clone)]
enum AttachKind {
    /// Box extents, mm.
    Box([f64; 3]),
    Sphere {
        radius: f64,
        stacks: u32,
        slices: u32,
        /// The axis of the poles.
        pole: usize,
        /// Turn about the poles, in slices.
        twist: f64,
    },
}

/// One closed shape of a scene: its mesh (f32, as the build sees it) and bounding box.
#[derive(Clone)]
struct Shape {
    what: String,
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
    lo: DVec3,
    hi: DVec3,
    is_box: bool,
}

impl Shape {
    fn new(what: String, vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>, is_box: bool) -> Self {
        let lo = vertices
            .iter()
            .fold(DVec3::INFINITY, |m, v| m.min(v.as_dvec3()));
        let hi = vertices
            .iter()
            .fold(DVec3::NEG_INFINITY, |m, v| m.max(v.as_dvec3()));
        Self {
            what,
            vertices,
            triangles,
            lo,
            hi,
            is_box,
        }
    }

    /// The gaps between the bounding boxes of `self` and `o` along each axis (negative where
    /// they overlap on it): the shapes are disjoint when one is positive.
    fn separation(&self, o: &Shape) -> DVec3 {
        (self.lo - o.hi).max(o.lo - self.hi)
    }
}

/// Where a scene's box walls lie.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Snap {
    /// Anywhere.
    Off,
    /// On multiples of h/2: on voxel centres (on the surface, either sign right) or midway.
    Half,
    /// This many voxels off multiples of h/2: centres just beyond the surface margin.
    Jittered(f64),
}

/// A scene: voxel size, shapes, and what its generation did.
#[derive(Clone)]
struct Scene {
    h: f64,
    snap: Snap,
    shapes: Vec<Shape>,
    /// Attachments dropped because the shape would have come nearer another than
    /// [`MIN_CLEARANCE`].
    dropped: usize,
}

impl Scene {
    fn new(h: f64, snap: Snap, lo: [f64; 3], size: [f64; 3], attach: &[Attach]) -> Self {
        let q = |x: f64| match snap {
            Snap::Off => x,
            Snap::Half => (x / (h / 2.0)).round() * (h / 2.0),
            Snap::Jittered(j) => ((x / h - j) * 2.0).round() * (h / 2.0) + j * h,
        };
        let lo = DVec3::from(lo).map(q);
        let hi = (lo + DVec3::from(size)).map(q);
        let mut scene = Self {
            h,
            snap,
            shapes: vec![cuboid_shape(lo, hi, "box".into())],
            dropped: 0,
        };
        for a in attach {
            let boxes: Vec<usize> = (0..scene.shapes.len())
                .filter(|&i| scene.shapes[i].is_box)
                .collect();
            let pi = boxes[a.parent % boxes.len()];
            let p = &scene.shapes[pi];
            let (ax, s) = (a.axis, if a.positive { 1.0 } else { -1.0 });
            let gap = if snap != Snap::Off {
                (a.gap * 2.0).round().max(1.0) * h / 2.0
            } else {
                a.gap * h
            };
            let face = if a.positive { p.hi[ax] } else { p.lo[ax] };
            let mut centre = (p.lo + p.hi) / 2.0;
            for (k, l) in [(ax + 1) % 3, (ax + 2) % 3].into_iter().enumerate() {
                centre[l] += a.lateral[k] * (p.hi[l] - p.lo[l]) / 2.0;
            }
            let side = format!(
                "{}{} of shape {pi} across {:.4} voxels",
                if a.positive { '+' } else { '-' },
                ['x', 'y', 'z'][ax],
                gap / h
            );
            let shape = match &a.kind {
                AttachKind::Box(size) => {
                    let size = DVec3::from(*size);
                    let (mut lo, mut hi) = (centre - size / 2.0, centre + size / 2.0);
                    let near = face + s * gap;
                    lo[ax] = near.min(near + s * size[ax]);
                    hi[ax] = near.max(near + s * size[ax]);
                    cuboid_shape(lo.map(q), hi.map(q), format!("box at {side}"))
                }
                &AttachKind::Sphere {
                    radius,
                    stacks,
                    slices,
                    pole,
                    twist,
                } => {
                    let (v, t) = uv_sphere(radius as f32, stacks, slices);
                    let turn = twist * TAU / f64::from(slices);
                    let (sin, cos) = turn.sin_cos();
                    // Turned about z, then z taken to the pole axis by a cyclic permutation
                    // (which keeps the winding outward).
                    let v: Vec<DVec3> = v
                        .iter()
                        .map(|v| {
                            let v = v.as_dvec3();
                            let r = DVec3::new(cos * v.x - sin * v.y, sin * v.x + cos * v.y, v.z);
                            match pole {
                                0 => DVec3::new(r.z, r.x, r.y),
                                1 => DVec3::new(r.y, r.z, r.x),
                                _ => r,
                            }
                        })
                        .collect();
                    // Its nearest vertex `gap` from the face.
                    let reach = if a.positive {
                        -v.iter().map(|v| v[ax]).fold(f64::INFINITY, f64::min)
                    } else {
                        v.iter().map(|v| v[ax]).fold(f64::NEG_INFINITY, f64::max)
                    };
                    centre[ax] = face + s * (gap + reach);
                    let v = v.iter().map(|v| (*v + centre).as_vec3()).collect();
                    Shape::new(
                        format!(
                            "sphere r {radius:.4} mm, {stacks} × {slices} facets, poles along \
                             {}, at {side}",
                            ['x', 'y', 'z'][pole]
                        ),
                        v,
                        t,
                        false,
                    )
                }
            };
            if scene
                .shapes
                .iter()
                .all(|o| shape.separation(o).max_element() >= MIN_CLEARANCE * h)
            {
                scene.shapes.push(shape);
            } else {
                scene.dropped += 1;
            }
        }
        scene
    }

    fn mesh(&self) -> TriangleMesh {
        let (mut v, mut t) = (Vec::new(), Vec::new());
        for s in &self.shapes {
            let o = v.len() as u32;
            v.extend_from_slice(&s.vertices);
            t.extend(s.triangles.iter().map(|tri| tri.map(|i| i + o)));
        }
        TriangleMesh::new(v, t).unwrap()
    }
}

fn cuboid_shape(lo: DVec3, hi: DVec3, what: String) -> Shape {
    let (v, t) = cuboid(lo.as_vec3(), hi.as_vec3());
    Shape::new(what, v, t, true)
}

/// The scene as a failure shows it: every coordinate as the mesh holds it (f32, mm) and in
/// voxels, and the slots between near shapes.
impl fmt::Debug for Scene {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let h = self.h;
        writeln!(
            f,
            "h = {h:?} mm, box walls {:?}, {} shapes ({} dropped as too near):",
            self.snap,
            self.shapes.len(),
            self.dropped
        )?;
        for (i, s) in self.shapes.iter().enumerate() {
            writeln!(
                f,
                "  {i}: {}: {:?} to {:?} mm = {:.4} to {:.4} voxels",
                s.what,
                s.lo.as_vec3().to_array(),
                s.hi.as_vec3().to_array(),
                s.lo / h,
                s.hi / h
            )?;
        }
        for i in 0..self.shapes.len() {
            for j in i + 1..self.shapes.len() {
                let sep = self.shapes[i].separation(&self.shapes[j]);
                let ax = (0..3).max_by(|&a, &b| sep[a].total_cmp(&sep[b])).unwrap();
                if sep[ax] < NEAR * h {
                    writeln!(
                        f,
                        "  slot {i}|{j} across {}: {:.6} mm = {:.4} voxels (bounding boxes)",
                        ['x', 'y', 'z'][ax],
                        sep[ax],
                        sep[ax] / h
                    )?;
                }
            }
        }
        Ok(())
    }
}

fn attach() -> impl Strategy<Value = Attach> {
    let kind = prop_oneof![
        3 => prop::array::uniform3(0.3f64..2.4).prop_map(AttachKind::Box),
        1 => (0.4f64..1.2, 3u32..10, 6u32..16, 0usize..3, 0f64..1.0).prop_map(
            |(radius, stacks, slices, pole, twist)| AttachKind::Sphere {
                radius,
                stacks,
                slices,
                pole,
                twist
            }
        ),
    ];
    (
        0usize..4,
        0usize..3,
        any::<bool>(),
        0.3f64..2.0,
        prop::array::uniform2(-0.8f64..0.8),
        kind,
    )
        .prop_map(|(parent, axis, positive, gap, lateral, kind)| Attach {
            parent,
            axis,
            positive,
            gap,
            lateral,
            kind,
        })
}

/// Scenes of a box and one to three shapes attached to box faces (fewer where one would come
/// too near another); half of them with walls on or just off multiples of h/2.
fn scenes() -> impl Strategy<Value = Scene> {
    (
        0.15f64..0.25,
        prop_oneof![
            2 => Just(Snap::Off),
            1 => Just(Snap::Half),
            1 => (0.0005f64..0.01, any::<bool>())
                .prop_map(|(j, neg)| Snap::Jittered(if neg { -j } else { j })),
        ],
        prop::array::uniform3(-1.0f64..1.0),
        prop::array::uniform3(0.3f64..2.4),
        prop::collection::vec(attach(), 1..=3),
    )
        .prop_map(|(h, snap, lo, size, attach)| Scene::new(h, snap, lo, size, &attach))
}

/// The scene's exact inside: boxes analytically, spheres by the half-spaces of their
/// (convex) polyhedra and distances to them by parry.
struct Truth {
    solids: Vec<Solid>,
}

enum Solid {
    Box(DVec3, DVec3),
    Convex {
        lo: DVec3,
        hi: DVec3,
        /// A corner and the (unnormalized) outward normal of each triangle.
        planes: Vec<(DVec3, DVec3)>,
        mesh: Box<TriMesh>,
    },
}

impl Truth {
    fn new(scene: &Scene) -> Self {
        let solids = scene
            .shapes
            .iter()
            .map(|s| {
                if s.is_box {
                    return Solid::Box(s.lo, s.hi);
                }
                let v: Vec<DVec3> = s.vertices.iter().map(|v| v.as_dvec3()).collect();
                let planes = s
                    .triangles
                    .iter()
                    .map(|t| {
                        let [a, b, c] = t.map(|i| v[i as usize]);
                        (a, (b - a).cross(c - a))
                    })
                    .collect();
                let pv = v.iter().map(|p| Vector::new(p.x, p.y, p.z)).collect();
                let mesh = Box::new(
                    TriMesh::with_flags(pv, s.triangles.clone(), TriMeshFlags::empty()).unwrap(),
                );
                Solid::Convex {
                    lo: s.lo,
                    hi: s.hi,
                    planes,
                    mesh,
                }
            })
            .collect();
        Self { solids }
    }

    fn inside(&self, p: DVec3) -> bool {
        self.solids.iter().any(|s| match s {
            Solid::Box(lo, hi) => p.cmpgt(*lo).all() && p.cmplt(*hi).all(),
            Solid::Convex { lo, hi, planes, .. } => {
                p.cmpgt(*lo).all()
                    && p.cmplt(*hi).all()
                    && planes.iter().all(|(a, n)| (p - *a).dot(*n) < 0.0)
            }
        })
    }

    /// The distance from `p` to the nearest surface and which shape's it is.
    fn distance(&self, p: DVec3) -> (f64, usize) {
        self.solids
            .iter()
            .map(|s| match s {
                Solid::Box(lo, hi) => {
                    let out = (*lo - p).max(p - *hi);
                    if out.max_element() < 0.0 {
                        -out.max_element()
                    } else {
                        out.max(DVec3::ZERO).length()
                    }
                }
                Solid::Convex { mesh, .. } => {
                    let q = Vector::new(p.x, p.y, p.z);
                    (mesh.project_local_point(q, false).point - q).length()
                }
            })
            .enumerate()
            .map(|(i, d)| (d, i))
            .min_by(|a, b| a.0.total_cmp(&b.0))
            .unwrap()
    }
}

/// A voxel where a property fails.
#[derive(Clone, Copy)]
struct Offender {
    ijk: IVec3,
    value: f32,
    /// The flood fill's value there (NaN beyond the band, where it is not compared).
    flood: f32,
    /// The truth.
    inside: bool,
    distance: f64,
    nearest: usize,
}

fn offenders(what: &str, scene: &Scene, list: &[Offender]) -> Result<(), TestCaseError> {
    if list.is_empty() {
        return Ok(());
    }
    let h = scene.h;
    let mut msg = format!("{what}: {} voxels\n{scene:?}", list.len());
    for o in list.iter().take(12) {
        msg += &format!(
            "  voxel {} at {:?} mm: value {:?}, flood {:?}, truly {} at {:.6} mm = {:.4} voxels \
             from shape {}\n",
            o.ijk,
            (o.ijk.as_dvec3() * h).to_array(),
            o.value,
            o.flood,
            if o.inside { "inside" } else { "outside" },
            o.distance,
            o.distance / h,
            o.nearest
        );
    }
    Err(TestCaseError::fail(msg))
}

fn build(mesh: &TriangleMesh, h: f64, mode: SignMode) -> (LevelSetGrid, SignReport) {
    LevelSetGrid::from_mesh_with_report(mesh, &BuildSettings::new(h).sign(mode)).unwrap()
}

/// `mode` builds the scene with every sign right ([`judge`]), reporting that it used the
/// exact sign (Auto, Exact) or the winding number, on a closed mesh of one shell per shape.
fn signs_are_exact(scene: &Scene, mode: SignMode) -> Result<(), TestCaseError> {
    let mesh = scene.mesh();
    let (flood, _) = build(&mesh, scene.h, SignMode::Flood);
    let (grid, report) = build(&mesh, scene.h, mode);
    let used = if mode == SignMode::Winding {
        SignMode::Winding
    } else {
        SignMode::Exact
    };
    prop_assert_eq!(report.used, used, "{:?}{}", scene, report);
    prop_assert!(report.topology.closed(), "{:?}{}", scene, report);
    prop_assert_eq!(report.topology.shells, scene.shapes.len(), "{:?}", scene);
    judge(scene, &grid, &flood, &mode.to_string())
}

/// Every sign of `grid` is the scene's: the band voxels off the surface (nearer than 1e-3
/// voxel either sign is right), and the voxels beyond the band over the scene's bounding box
/// and five voxels around it; and `grid`'s band differs from the flood fill's (`flood`) only
/// where the flood fill's sign is wrong.
fn judge(
    scene: &Scene,
    grid: &LevelSetGrid,
    flood: &LevelSetGrid,
    what: &str,
) -> Result<(), TestCaseError> {
    let h = scene.h;
    let on_surface = 1e-3 * h;
    let truth = Truth::new(scene);
    let (b_flood, b_grid) = (band(flood), band(grid));
    // The band may grow (voxels OpenVDB dropped beside filled slots, restored), never shrink.
    prop_assert!(
        b_flood.keys().all(|k| b_grid.contains_key(k)),
        "{what} dropped band voxels\n{scene:?}"
    );
    let restored: Vec<IVec3> = b_grid
        .keys()
        .filter(|k| !b_flood.contains_key(k))
        .copied()
        .collect();
    let restored_from: HashMap<IVec3, f32> = restored
        .iter()
        .copied()
        .zip(flood.values_at(&restored).unwrap())
        .collect();
    let mut voxels: Vec<Offender> = b_grid
        .iter()
        .map(|(ijk, value)| {
            let p = ijk.as_dvec3() * h;
            let (distance, nearest) = truth.distance(p);
            Offender {
                ijk: *ijk,
                value: *value,
                flood: b_flood
                    .get(ijk)
                    .copied()
                    .unwrap_or_else(|| restored_from[ijk]),
                inside: truth.inside(p),
                distance,
                nearest,
            }
        })
        .collect();
    voxels.sort_by_key(|o| (o.ijk.x, o.ijk.y, o.ijk.z));
    let wrong: Vec<Offender> = voxels
        .iter()
        .filter(|o| o.distance > on_surface && (o.value < 0.0) != o.inside)
        .copied()
        .collect();
    offenders(
        &format!("{what}: band voxels of the wrong sign"),
        scene,
        &wrong,
    )?;
    // Restored voxels carry the exact distance to the mesh.
    let misplaced: Vec<Offender> = voxels
        .iter()
        .filter(|o| !b_flood.contains_key(&o.ijk))
        .filter(|o| (f64::from(o.value.abs()) - o.distance).abs() > 1e-3 * h)
        .copied()
        .collect();
    offenders(
        &format!("{what}: restored band voxels off the exact distance"),
        scene,
        &misplaced,
    )?;
    let not_corrections: Vec<Offender> = voxels
        .into_iter()
        .filter(|o| b_flood.contains_key(&o.ijk))
        .filter(|o| o.value.to_bits() != o.flood.to_bits())
        .filter(|o| {
            o.distance <= on_surface || (o.value < 0.0) != o.inside || (o.flood < 0.0) == o.inside
        })
        .collect();
    offenders(
        &format!("{what}: band voxels changed where the flood fill was right"),
        scene,
        &not_corrections,
    )?;
    let (lo, hi) = scene
        .shapes
        .iter()
        .fold((DVec3::INFINITY, DVec3::NEG_INFINITY), |(l, u), s| {
            (l.min(s.lo), u.max(s.hi))
        });
    let (lo, hi) = (
        (lo / h).floor().as_ivec3() - 5,
        (hi / h).ceil().as_ivec3() + 5,
    );
    let beyond: Vec<IVec3> = (lo.x..=hi.x)
        .flat_map(|x| (lo.y..=hi.y).flat_map(move |y| (lo.z..=hi.z).map(move |z| (x, y, z))))
        .map(IVec3::from)
        .filter(|k| !b_grid.contains_key(k))
        .collect();
    let values = grid.values_at(&beyond).unwrap();
    let wrong: Vec<Offender> = beyond
        .iter()
        .zip(&values)
        .filter_map(|(k, v)| {
            let p = k.as_dvec3() * h;
            let inside = truth.inside(p);
            let (distance, nearest) = truth.distance(p);
            ((*v < 0.0) != inside).then_some(Offender {
                ijk: *k,
                value: *v,
                flood: f32::NAN,
                inside,
                distance,
                nearest,
            })
        })
        .collect();
    offenders(
        &format!("{what}: voxels beyond the band of the wrong sign"),
        scene,
        &wrong,
    )
}

/// Cases per property: `LSG_SIGN_PROP_CASES` if set (to search longer), else `default`.
fn cases(default: u32) -> u32 {
    std::env::var("LSG_SIGN_PROP_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// The judge fails the flood fill on a slot it fills (a box 1 voxel from another), so a pass
/// of the properties above means something.
#[test]
fn judge_catches_a_filled_slot() {
    let gap = Attach {
        parent: 0,
        axis: 0,
        positive: true,
        gap: 1.0,
        lateral: [0.1, -0.2],
        kind: AttachKind::Box([1.5, 1.2, 1.3]),
    };
    let scene = Scene::new(
        0.2,
        Snap::Off,
        [-1.03, -0.61, -0.77],
        [1.5, 1.2, 1.3],
        &[gap],
    );
    assert_eq!(scene.shapes.len(), 2);
    let (flood, _) = build(&scene.mesh(), scene.h, SignMode::Flood);
    let err = judge(&scene, &flood, &flood, "flood").unwrap_err();
    assert!(
        err.to_string().contains("band voxels of the wrong sign"),
        "{err}"
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(64)))]

    /// Auto takes the exact sign on these closed scenes, and both sign as the scene does.
    #[test]
    fn exact_and_auto_sign_every_voxel_as_the_scene(scene in scenes()) {
        signs_are_exact(&scene, SignMode::Auto)?;
        signs_are_exact(&scene, SignMode::Exact)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(48)))]

    /// Closed scenes have winding numbers 0 and 1 only: the winding number is as exact.
    #[test]
    fn winding_signs_closed_scenes_as_exactly(scene in scenes()) {
        signs_are_exact(&scene, SignMode::Winding)?;
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(cases(24)))]

    /// Flood is OpenVDB's plain build, slots filled or not.
    #[test]
    fn flood_is_the_plain_build(scene in scenes()) {
        let mesh = scene.mesh();
        let (flood, report) = build(&mesh, scene.h, SignMode::Flood);
        let plain = reference::mesh_to_level_set(&mesh, scene.h, 3.0).unwrap();
        prop_assert!(flood.identical(&plain).unwrap(), "{:?}", scene);
        prop_assert_eq!(report.corrected_voxels(), 0);
    }
}
