//! Inside or outside: how a build decides the sign of its band voxels ([`SignMode`]), what the
//! mesh's topology says about it, and what the build did ([`SignReport`]).
//!
//! OpenVDB's meshToVolume signs the band by a flood fill from the exterior: a gap narrower
//! than about three voxels fills, and the fill leaks through the holes of an open mesh. Here
//! the band's signs are taken again from the mesh: by the angle-weighted pseudonormal of each
//! voxel's closest feature (exact for closed, consistently oriented meshes), or by the
//! generalized winding number (open and broken meshes), and the interior is then made
//! consistent with the band by a signed flood fill.

use std::collections::HashMap;
use std::fmt;
use std::str::FromStr;

use glam::DVec3;

use crate::ffi::{
    NativeGrid, Point3, ProgressSink, SignMethod, SignParams, SignStats, SignTriangle,
};
use crate::{BuildSettings, Error, Result, TriangleMesh};

/// The winding number above which a point counts as inside material in
/// [`SignMode::Winding`]. Higher than ½: beside a stray open sheet the winding number reads
/// about 0.55–0.65 where there is no material, and a sheet must not become material. Between
/// ½ and this, a point is inside only where it reaches material without crossing the mesh
/// (under a hole, see [`SignMode::Winding`]).
pub const WINDING_THRESHOLD: f64 = 0.75;

/// How a build decides which band voxels are inside material.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "lowercase"))]
pub enum SignMode {
    /// The default: [`Exact`](Self::Exact) for a closed, consistently oriented mesh whose
    /// shells do not overlap, else [`Winding`](Self::Winding); the [`SignReport`] says which
    /// and why.
    #[default]
    Auto,
    /// OpenVDB's own flood fill from the exterior, bit for bit `tools::meshToLevelSet`: fills
    /// gaps narrower than about three voxels, and loses the interior of open meshes.
    Flood,
    /// Each band voxel by the angle-weighted pseudonormal of the closest feature of its
    /// closest triangle: every gap that holds a voxel centre stays open. Where that overturns
    /// the flood fill, the closest triangle is searched over the whole mesh, and the band
    /// voxels OpenVDB dropped there are restored ([`SignReport::restored_voxels`]). Needs a
    /// closed, consistently oriented mesh (every edge shared by two triangles in opposite
    /// directions) whose shells do not overlap: inside an overlap the closest feature belongs
    /// to the other shell and says outside (use [`Winding`](Self::Winding) there).
    Exact,
    /// The generalized winding number w (inside where w > [`WINDING_THRESHOLD`]), evaluated
    /// once per leaf, closest patch and side where that decides, and per voxel where not:
    /// for open, non-manifold and self-intersecting meshes, and overlapping shells. Under a
    /// hole in the mesh w falls below the threshold in material the mesh encloses on its
    /// other sides: voxels with w > ½ that reach material through such voxels without
    /// crossing the mesh are inside too, so the material ends at the hole's cap w = ½
    /// ([`SignReport::joined_voxels`]).
    Winding,
}

impl SignMode {
    /// The mode's name as `lsg --sign` takes it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Auto => "auto",
            Self::Flood => "flood",
            Self::Exact => "exact",
            Self::Winding => "winding",
        }
    }
}

impl fmt::Display for SignMode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SignMode {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(Self::Auto),
            "flood" => Ok(Self::Flood),
            "exact" => Ok(Self::Exact),
            "winding" => Ok(Self::Winding),
            _ => Err(Error::param(
                "sign",
                format!("expected auto, flood, exact or winding, got {s:?}"),
            )),
        }
    }
}

/// What a mesh's edges say about its inside: counts over welded vertices.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct MeshTopology {
    /// Edges used by one triangle only (holes, open patches).
    pub boundary_edges: usize,
    /// Edges shared by more than two triangles.
    pub non_manifold_edges: usize,
    /// Edges shared by two triangles that run it in the same direction (inconsistent winding).
    pub misoriented_edges: usize,
    /// Connected components (triangles joined by shared edges).
    pub shells: usize,
}

impl MeshTopology {
    /// Whether every edge is shared by exactly two triangles in opposite directions.
    pub fn closed(&self) -> bool {
        self.boundary_edges == 0 && self.non_manifold_edges == 0 && self.misoriented_edges == 0
    }
}

/// What a build's sign step found and did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SignReport {
    /// The mode the settings asked for.
    pub requested: SignMode,
    /// The mode the build used (differs from `requested` for [`SignMode::Auto`]).
    pub used: SignMode,
    /// The mesh's edges.
    pub topology: MeshTopology,
    /// Active (band) voxels of the grid.
    pub band_voxels: u64,
    /// Band voxels whose sign differs from OpenVDB's flood fill: became inside.
    pub corrected_to_inside: u64,
    /// Band voxels whose sign differs from OpenVDB's flood fill: became outside (filled gaps
    /// opened, stray sheets or leaks undone).
    pub corrected_to_outside: u64,
    /// Band voxels that kept the flood fill's sign for want of a closest triangle.
    pub unindexed_voxels: u64,
    /// Voxels nearer the mesh than the band width that OpenVDB had left out of the band
    /// (its cleanup of self-intersections drops the band inside what its flood fill calls
    /// interior: in filled gaps, and the whole walls of closed cavities), made band voxels
    /// again with their distance and sign next to corrected voxels and from the triangles
    /// left without band. Counted in `band_voxels`, not in the corrections.
    pub restored_voxels: u64,

    /// Winding numbers evaluated (0 unless the winding number was used).
    pub winding_evaluations: u64,
    /// Band voxels decided by a winding number between 0.25 and 0.75: inside or outside is
    /// ambiguous there (beside open sheets, across holes).
    pub ambiguous_voxels: u64,
    /// Of the ambiguous voxels, those called inside: w > ½ there, and they reach material
    /// through such voxels without crossing the mesh. They lie under a hole (an open top, a
    /// slit between patches), whose material ends at the cap w = ½; a stray open sheet's
    /// side meets material only across the mesh, and stays outside.
    pub joined_voxels: u64,
    /// Whether shells of a closed mesh overlap or nest with the same orientation (a solid
    /// inside another, meant as their union): [`SignMode::Auto`] then takes the winding number.
    pub overlapping_shells: bool,
    /// Triangles of a closed mesh that OpenVDB left without band and whose outer side lies
    /// inside the mesh too (a self-intersecting fold, or an overlap of shells the build did
    /// not probe): the exact sign is wrong near them (0 unless the exact sign was used).
    pub buried_triangles: u64,
    /// Readable warnings: where material may be missing or the sign is in doubt.
    pub warnings: Vec<String>,
}

impl SignReport {
    fn add_stats(&mut self, stats: &SignStats) {
        self.band_voxels = stats.band_voxels;
        self.corrected_to_inside = stats.to_inside;
        self.corrected_to_outside = stats.corrected_voxels - stats.to_inside;
        self.unindexed_voxels = stats.unindexed_voxels;
        self.winding_evaluations = stats.winding_evaluations;
        self.ambiguous_voxels = stats.ambiguous_voxels;
        self.joined_voxels = stats.joined_voxels;
        self.restored_voxels = stats.restored_voxels;
        self.buried_triangles = stats.buried_triangles;
    }

    /// Band voxels whose sign was corrected, both ways.
    pub fn corrected_voxels(&self) -> u64 {
        self.corrected_to_inside + self.corrected_to_outside
    }
}

impl fmt::Display for SignReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let t = &self.topology;
        writeln!(
            f,
            "mesh:          {} ({} boundary edges, {} non-manifold, {} misoriented, {} shells)",
            if t.closed() {
                "closed"
            } else {
                "open or broken"
            },
            t.boundary_edges,
            t.non_manifold_edges,
            t.misoriented_edges,
            t.shells
        )?;
        let picked = match (self.requested, self.overlapping_shells) {
            (SignMode::Auto, true) => " (picked by auto: closed, but its shells overlap)",
            (SignMode::Auto, false) => " (picked by auto)",
            _ => "",
        };
        writeln!(f, "sign:          {}{picked}", self.used)?;
        writeln!(
            f,
            "corrected:     {} of {} band voxels ({} to inside, {} to outside)",
            self.corrected_voxels(),
            self.band_voxels,
            self.corrected_to_inside,
            self.corrected_to_outside
        )?;
        if self.restored_voxels > 0 {
            writeln!(
                f,
                "restored:      {} band voxels OpenVDB had dropped (in filled gaps, at cavity walls)",
                self.restored_voxels
            )?;
        }
        if self.used == SignMode::Winding {
            writeln!(
                f,
                "winding:       {} evaluations, {} ambiguous voxels (0.25 < w < 0.75), {} of \
                 them joined to the material",
                self.winding_evaluations, self.ambiguous_voxels, self.joined_voxels
            )?;
        }
        for w in &self.warnings {
            writeln!(f, "warning:       {w}")?;
        }
        Ok(())
    }
}

/// Per-triangle features and per-vertex pseudonormals for the sign step, with the topology.
struct Features {
    triangles: Vec<SignTriangle>,
    vertex_normals: Vec<DVec3>,
    topology: MeshTopology,
    /// Each triangle's shell, numbered from 0.
    shell_of: Vec<u32>,
}

/// Edge and vertex pseudonormals (Bærentzen and Aanæs: edges by the sum of the adjacent unit
/// face normals, vertices by their sum weighted by the incident angles), which features are
/// open or non-manifold, and the shells. `flip` negates every normal (an inside-out mesh).
fn features(mesh: &TriangleMesh, flip: bool) -> Features {
    let v = mesh.vertices();
    let tris = mesh.triangles();
    let sign = if flip { -1.0 } else { 1.0 };
    let unit_normals: Vec<DVec3> = tris
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| v[i as usize].as_dvec3());
            sign * (b - a).cross(c - a).normalize_or_zero()
        })
        .collect();
    let mut edges: HashMap<(u32, u32), Vec<EdgeUse>> = HashMap::with_capacity(tris.len() * 3 / 2);
    for (ti, t) in tris.iter().enumerate() {
        for e in 0..3 {
            let (a, b) = (t[e], t[(e + 1) % 3]);
            edges
                .entry((a.min(b), a.max(b)))
                .or_default()
                .push((ti as u32, e as u8, a < b));
        }
    }
    let mut out = vec![SignTriangle::default(); tris.len()];
    let mut vertex_uncertain = vec![false; v.len()];
    let mut shells = UnionFind::new(tris.len());
    let mut patches = UnionFind::new(tris.len());
    let mut topology = MeshTopology::default();
    for (&(a, b), uses) in &edges {
        let certain = uses.len() == 2 && uses[0].2 != uses[1].2;
        match uses.len() {
            1 => topology.boundary_edges += 1,
            2 if !certain => topology.misoriented_edges += 1,
            2 => {}
            _ => topology.non_manifold_edges += 1,
        }
        let normal = uses
            .iter()
            .fold(DVec3::ZERO, |s, u| s + unit_normals[u.0 as usize]);
        for &(t, e, _) in uses {
            out[t as usize].edge_normals[e as usize] = Point3::from(normal);
            out[t as usize].uncertain_edges[e as usize] = !certain;
            shells.union(t as usize, uses[0].0 as usize);
            if certain {
                patches.union(t as usize, uses[0].0 as usize);
            }
        }
        if !certain {
            vertex_uncertain[a as usize] = true;
            vertex_uncertain[b as usize] = true;
        }
    }
    let mut vertex_normals = vec![DVec3::ZERO; v.len()];
    for (ti, t) in tris.iter().enumerate() {
        for c in 0..3 {
            let p = v[t[c] as usize].as_dvec3();
            let e1 = v[t[(c + 1) % 3] as usize].as_dvec3() - p;
            let e2 = v[t[(c + 2) % 3] as usize].as_dvec3() - p;
            let angle = e1.angle_between(e2);
            if angle.is_finite() {
                vertex_normals[t[c] as usize] += angle * unit_normals[ti];
            }
        }
    }
    let mut roots = HashMap::new();
    let mut patch_roots = HashMap::new();
    let mut shell_of = Vec::with_capacity(tris.len());
    for (ti, t) in tris.iter().enumerate() {
        let next = roots.len() as u32;
        shell_of.push(*roots.entry(shells.find(ti)).or_insert(next));
        let next = patch_roots.len() as u32;
        let f = &mut out[ti];
        f.patch = *patch_roots.entry(patches.find(ti)).or_insert(next);
        for c in 0..3 {
            f.uncertain_vertices[c] = vertex_uncertain[t[c] as usize];
        }
    }
    topology.shells = roots.len();
    Features {
        triangles: out,
        vertex_normals,
        topology,
        shell_of,
    }
}

/// Most vertices [`shells_overlap`] probes; beyond, every k-th of the vertices it would probe.
const OVERLAP_PROBES: usize = 20_000;

/// Whether a shell of a closed mesh lies partly inside another one with the same
/// orientation (overlapping or nested solids, meant as their union), where the closest
/// feature's pseudonormal is wrong. Probed at the vertices of shells whose bounding boxes meet
/// another's, a small step off the surface along their pseudonormal, by the winding number
/// of the whole mesh there: inside a cavity (an inner shell wound inwards) it reads 0, inside
/// an overlap 1. It is summed shell by shell: the probe's own shell contributes exactly 0, or
/// -1 (+1 when `flip` negated the pseudonormals) for a shell wound against them, and another
/// closed shell exactly 0 outside its bounding box; only the other shells whose boxes hold a
/// probe are evaluated, one batch each. Evaluating the whole mesh instead costs most near the
/// probe's own triangles, 1e-3 voxel away.
fn shells_overlap(mesh: &TriangleMesh, f: &Features, step: f64, flip: bool) -> Result<bool> {
    let shells = f.topology.shells;
    if shells < 2 {
        return Ok(false);
    }
    let v = mesh.vertices();
    let mut bbox = vec![(DVec3::splat(f64::MAX), DVec3::splat(f64::MIN)); shells];
    let mut volume = vec![0.0f64; shells];
    let mut triangles_of: Vec<Vec<[u32; 3]>> = vec![Vec::new(); shells];
    let mut vertex_shell = vec![u32::MAX; v.len()];
    for (t, &s) in mesh.triangles().iter().zip(&f.shell_of) {
        let [a, b, c] = t.map(|i| v[i as usize].as_dvec3());
        volume[s as usize] += a.dot(b.cross(c)) / 6.0;
        triangles_of[s as usize].push(*t);
        for (&i, p) in t.iter().zip([a, b, c]) {
            let b = &mut bbox[s as usize];
            *b = (b.0.min(p), b.1.max(p));
            vertex_shell[i as usize] = s;
        }
    }
    let meets = |a: usize, b: usize| {
        let (p, q) = (bbox[a], bbox[b]);
        p.0.cmple(q.1).all() && q.0.cmple(p.1).all()
    };
    // Shells whose boxes meet another's (pairwise: the boxes are few next to the vertices).
    let met: Vec<bool> = (0..shells)
        .map(|a| (0..shells).any(|b| a != b && meets(a, b)))
        .collect();
    let probed: Vec<usize> = (0..v.len())
        .filter(|&i| vertex_shell[i] != u32::MAX && met[vertex_shell[i] as usize])
        .collect();
    let every = probed.len().div_ceil(OVERLAP_PROBES).max(1);
    let probes: Vec<(DVec3, usize)> = probed
        .iter()
        .step_by(every)
        .filter_map(|&i| {
            let n = f.vertex_normals[i].try_normalize()?;
            Some((v[i].as_dvec3() + step * n, vertex_shell[i] as usize))
        })
        .collect();
    // The own shell's winding number at its probes: 0 outside it, -1 (+1 flipped) where it
    // is wound against the pseudonormals and the probe lies in the region it encloses.
    let own = |s: usize| match (volume[s] < 0.0, flip) {
        (true, false) => -1.0,
        (false, true) => 1.0,
        _ => 0.0,
    };
    let mut w: Vec<f64> = probes.iter().map(|&(_, s)| own(s)).collect();
    for (b, tris) in triangles_of.iter().enumerate() {
        let (lo, hi) = bbox[b];
        let held: Vec<usize> = (0..probes.len())
            .filter(|&k| {
                let (p, s) = probes[k];
                s != b && p.cmpge(lo).all() && p.cmple(hi).all()
            })
            .collect();
        if held.is_empty() {
            continue;
        }
        // The shell alone, its vertices renumbered.
        let mut local = HashMap::new();
        let mut vertices = Vec::new();
        let triangles: Vec<[u32; 3]> = tris
            .iter()
            .map(|t| {
                t.map(|i| {
                    *local.entry(i).or_insert_with(|| {
                        vertices.push(v[i as usize]);
                        (vertices.len() - 1) as u32
                    })
                })
            })
            .collect();
        let points: Vec<DVec3> = held.iter().map(|&k| probes[k].0).collect();
        let wb = crate::ffi::winding_numbers(&vertices, &triangles, &points)?;
        for (&k, x) in held.iter().zip(wb) {
            w[k] += x;
        }
    }
    Ok(w.iter().any(|w| w.abs() > 0.5))
}

/// One use of an edge (min, max): its triangle, edge slot, and whether it runs from min to max.
type EdgeUse = (u32, u8, bool);

struct UnionFind(Vec<usize>);

impl UnionFind {
    fn new(n: usize) -> Self {
        Self((0..n).collect())
    }

    fn find(&mut self, mut i: usize) -> usize {
        while self.0[i] != i {
            self.0[i] = self.0[self.0[i]];
            i = self.0[i];
        }
        i
    }

    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        self.0[ra] = rb;
    }
}

/// Builds the grid of `mesh` with the sign mode of `settings`.
///
/// # Errors
///
/// [`Error::InvalidParameter`] for [`SignMode::Exact`] on a mesh that is not closed and
/// consistently oriented (its pseudonormals do not define an inside).
pub(crate) fn build(
    mesh: &TriangleMesh,
    settings: &BuildSettings,
    sink: &ProgressSink,
) -> Result<(Result<NativeGrid>, SignReport)> {
    let mut report = SignReport {
        requested: settings.sign,
        ..SignReport::default()
    };
    if settings.sign == SignMode::Flood {
        let f = features(mesh, false);
        report.used = SignMode::Flood;
        report.topology = f.topology;
        if !f.topology.closed() {
            report.warnings.push(format!(
                "the mesh is not closed ({} boundary, {} non-manifold, {} misoriented edges): \
                 OpenVDB's flood fill may lose its interior; material may be missing (use --sign auto)",
                f.topology.boundary_edges, f.topology.non_manifold_edges, f.topology.misoriented_edges
            ));
        }
        let result = NativeGrid::from_mesh(
            mesh.vertices(),
            mesh.triangles(),
            settings.voxel_size,
            (settings.exterior_width, settings.interior_width),
            sink,
        );
        return Ok((result, report));
    }
    // An inside-out closed mesh (negative volume) has inward pseudonormals.
    let flip = mesh.volume() < 0.0;
    let f = features(mesh, flip);
    report.topology = f.topology;
    // Overlapping shells are probed only where the exact sign would be taken.
    let overlap = settings.sign != SignMode::Winding
        && f.topology.closed()
        && shells_overlap(mesh, &f, 1e-3 * settings.voxel_size, flip)?;
    report.overlapping_shells = overlap;
    let used = match settings.sign {
        SignMode::Auto if f.topology.closed() && !overlap => SignMode::Exact,
        SignMode::Auto => SignMode::Winding,
        SignMode::Exact if !f.topology.closed() => {
            return Err(Error::param(
                "sign",
                format!(
                    "exact needs a closed, consistently oriented mesh; this one has {} boundary, \
                     {} non-manifold and {} misoriented edges (use winding or auto)",
                    f.topology.boundary_edges,
                    f.topology.non_manifold_edges,
                    f.topology.misoriented_edges
                ),
            ))
        }
        other => other,
    };
    report.used = used;
    if overlap && used == SignMode::Exact {
        report.warnings.push(
            "shells of the mesh overlap or nest with the same orientation: the exact sign calls \
             the inside of one shell outside near another's surface (use winding or auto)"
                .into(),
        );
    }
    let params = SignParams {
        voxel_size: settings.voxel_size,
        // meshToVolume takes its band widths as float.
        exterior_width: settings.exterior_width as f32,
        interior_width: settings.interior_width as f32,
        method: if used == SignMode::Exact {
            SignMethod::Exact
        } else {
            SignMethod::Winding
        },
        threshold: WINDING_THRESHOLD,
    };
    let (result, stats) = match NativeGrid::from_mesh_signed(
        mesh.vertices(),
        mesh.triangles(),
        &f.triangles,
        &f.vertex_normals,
        &params,
        sink,
    ) {
        Ok((grid, stats)) => (Ok(grid), stats),
        Err(e) => return Ok((Err(e), report)),
    };
    report.add_stats(&stats);
    if report.ambiguous_voxels > 0 {
        report.warnings.push(format!(
            "{} band voxels lie where the winding number is between 0.25 and 0.75 (beside open \
             sheets or holes): {} of them reach the material without crossing the mesh and were \
             called inside (under a hole's cap), the others outside, so material may be missing \
             there",
            report.ambiguous_voxels, report.joined_voxels
        ));
    }
    if report.buried_triangles > 0 && !report.overlapping_shells {
        report.warnings.push(format!(
            "{} triangles lie inside the mesh's own material (a self-intersecting fold or an \
             overlap): the exact sign may be wrong near them (use winding)",
            report.buried_triangles
        ));
    }
    if report.unindexed_voxels > 0 {
        report.warnings.push(format!(
            "{} band voxels had no closest triangle from OpenVDB and kept the flood fill's sign",
            report.unindexed_voxels
        ));
    }
    Ok((result, report))
}

impl TriangleMesh {
    /// Generalized winding numbers of the mesh at world points (Jacobson et al. 2013: the
    /// solid angle the triangles subtend, over 4π): 1 inside and 0 outside a closed mesh
    /// wound counter-clockwise seen from outside, fractional beside holes and open sheets.
    /// Evaluated hierarchically (Barill et al. 2018: triangle groups far from the point count
    /// as one dipole; within about 0.01 of the exact sum), in parallel, one FFI call.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when the C++ side throws (out of memory).
    pub fn winding_numbers(&self, points: &[DVec3]) -> Result<Vec<f64>> {
        crate::ffi::winding_numbers(self.vertices(), self.triangles(), points)
    }

    /// The mesh's edges: boundary, non-manifold and misoriented edge counts and shells.
    pub fn topology(&self) -> MeshTopology {
        features(self, false).topology
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn cube() -> TriangleMesh {
        let v: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
            .collect();
        let t = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        TriangleMesh::new(v, t).unwrap()
    }

    #[test]
    fn a_cube_is_closed_and_its_pseudonormals_point_out() {
        let m = cube();
        assert!(m.volume() > 0.0);
        let f = features(&m, false);
        assert!(f.topology.closed());
        assert_eq!(f.topology.shells, 1);
        // Vertex 7 = (1, 1, 1): its pseudonormal is along (1, 1, 1).
        let n = f.vertex_normals[7];
        let n = DVec3::new(n.x, n.y, n.z).normalize();
        assert!((n - DVec3::splat(1.0 / 3f64.sqrt())).length() < 1e-9, "{n}");
    }

    #[test]
    fn an_open_box_has_boundary_edges_and_uncertain_features() {
        let m = cube();
        let open = TriangleMesh::new(m.vertices().to_vec(), m.triangles()[2..].to_vec()).unwrap();
        let f = features(&open, false);
        assert_eq!(f.topology.boundary_edges, 4);
        assert!(!f.topology.closed());
        assert!(f
            .triangles
            .iter()
            .any(|t| t.uncertain_edges.iter().any(|&u| u)));
    }

    #[test]
    fn sign_modes_parse_and_print() {
        for m in [
            SignMode::Auto,
            SignMode::Flood,
            SignMode::Exact,
            SignMode::Winding,
        ] {
            assert_eq!(m.name().parse::<SignMode>().unwrap(), m);
        }
        assert!("fill".parse::<SignMode>().is_err());
    }
}
