//! Triangle meshes: STL (binary and ASCII) and OBJ input and output, vertex welding,
//! validation, volume.

use std::collections::HashMap;
use std::hash::{BuildHasherDefault, Hasher};
use std::io::{BufRead, BufWriter, Read, Write};
use std::path::Path;

use glam::{DVec3, Vec3};

use crate::{Error, Result};

/// Vertices closer than this fraction of the mesh's largest extent are welded into one.
pub const WELD_TOLERANCE: f64 = 1e-6;

/// An indexed triangle mesh in world units (the file's units times any scale applied).
///
/// Vertices are welded: positions within [`WELD_TOLERANCE`] of the extent share one index,
/// so [`TriangleMesh::is_closed`] sees the mesh's real connectivity even for STL files, which
/// repeat every vertex.
///
/// ```
/// use levelset_grid::TriangleMesh;
/// use glam::Vec3;
/// // A tetrahedron, wound with outward normals.
/// let v = vec![Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
/// let mesh = TriangleMesh::new(v, vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]])?;
/// assert!(mesh.is_closed());
/// assert_eq!(mesh.triangle_count(), 4);
/// # Ok::<(), levelset_grid::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct TriangleMesh {
    vertices: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

impl TriangleMesh {
    /// Builds a mesh from vertices (world units) and triangles (indices into `vertices`),
    /// welding duplicate vertices.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidMesh`] on non-finite coordinates, out-of-range indices, or when no
    /// triangle has a non-zero area.
    pub fn new(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Self> {
        Self::checked(vertices, triangles, None)
    }

    fn checked(
        vertices: Vec<Vec3>,
        triangles: Vec<[u32; 3]>,
        source: Option<&str>,
    ) -> Result<Self> {
        Self::validated(&vertices, &triangles, source)?;
        Self::welded(&vertices, &triangles).with_area(source)
    }

    /// A mesher's output: validated and welded as by [`TriangleMesh::new`], then without the
    /// triangles that welding collapsed (two corners in one vertex). Such a triangle has no
    /// area, and its two remaining edges are shared by the neighbours on either side, so
    /// dropping it keeps a closed mesh closed.
    pub(crate) fn welded_surface(vertices: Vec<Vec3>, triangles: Vec<[u32; 3]>) -> Result<Self> {
        Self::validated(&vertices, &triangles, None)?;
        let mut mesh = Self::welded(&vertices, &triangles);
        mesh.triangles
            .retain(|t| t[0] != t[1] && t[1] != t[2] && t[2] != t[0]);
        mesh.with_area(None)
    }

    fn validated(vertices: &[Vec3], triangles: &[[u32; 3]], source: Option<&str>) -> Result<()> {
        let invalid = |reason: String| Error::InvalidMesh {
            file: source.map(str::to_string),
            reason,
        };
        if triangles.is_empty() {
            return Err(invalid("the mesh has no triangles".into()));
        }
        if let Some(i) = vertices.iter().position(|v| !v.is_finite()) {
            return Err(invalid(format!(
                "vertex {i} has a non-finite coordinate {:?}",
                vertices[i]
            )));
        }
        let n = vertices.len();
        if let Some((t, tri)) = triangles
            .iter()
            .enumerate()
            .find(|(_, t)| t.iter().any(|&i| i as usize >= n))
        {
            return Err(invalid(format!(
                "triangle {t} refers to vertex {} but the mesh has {n} vertices",
                tri.iter().max().unwrap_or(&0)
            )));
        }
        Ok(())
    }

    /// The mesh, unless every triangle is degenerate.
    fn with_area(self, source: Option<&str>) -> Result<Self> {
        if self.surface_area() <= 0.0 || !self.triangles.iter().any(|t| self.triangle_area(t) > 0.0)
        {
            return Err(Error::InvalidMesh {
                file: source.map(str::to_string),
                reason: format!(
                    "all {} triangles are degenerate (zero area)",
                    self.triangles.len()
                ),
            });
        }
        Ok(self)
    }

    /// Merges vertices that lie within [`WELD_TOLERANCE`] × the mesh's extent of an earlier
    /// one (per coordinate) into that one. Exporters write shared corners with float noise, so
    /// bit-identical matching alone leaves real edges unshared (featuretype.stl: 2,010 exact
    /// positions, 1,722 welded ones).
    fn welded(vertices: &[Vec3], triangles: &[[u32; 3]]) -> Self {
        let (lo, hi) = vertices
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            });
        let eps = f64::from((hi - lo).max_element()) * WELD_TOLERANCE;
        let cell = |v: Vec3| {
            let c = (v.as_dvec3() / eps).floor();
            (c.x as i64, c.y as i64, c.z as i64)
        };
        // Each cell's output vertices in the order they were added: the first and last in the
        // map, the rest chained through `next` (no allocation per cell).
        const END: u32 = u32::MAX;
        let mut cells: HashMap<(i64, i64, i64), (u32, u32), BuildHasherDefault<CellHasher>> =
            HashMap::with_capacity_and_hasher(vertices.len(), Default::default());
        let mut next: Vec<u32> = Vec::with_capacity(vertices.len());
        let mut out: Vec<Vec3> = Vec::with_capacity(vertices.len());
        let mut remap = Vec::with_capacity(vertices.len());
        for v in vertices {
            let c = cell(*v);
            let near = |w: &Vec3| f64::from((*w - *v).abs().max_element()) <= eps;
            let mut found = None;
            if eps > 0.0 {
                'search: for dx in -1..=1 {
                    for dy in -1..=1 {
                        for dz in -1..=1 {
                            let Some(&(first, _)) = cells.get(&(c.0 + dx, c.1 + dy, c.2 + dz))
                            else {
                                continue;
                            };
                            let mut i = first;
                            while i != END {
                                if near(&out[i as usize]) {
                                    found = Some(i);
                                    break 'search;
                                }
                                i = next[i as usize];
                            }
                        }
                    }
                }
            }
            let i = found.unwrap_or_else(|| {
                out.push(*v + Vec3::ZERO); // -0.0 + 0.0 == +0.0
                next.push(END);
                let i = (out.len() - 1) as u32;
                let entry = cells.entry(c).or_insert((i, i));
                if entry.1 != i {
                    next[entry.1 as usize] = i;
                    entry.1 = i;
                }
                i
            });
            remap.push(i);
        }
        let triangles = triangles
            .iter()
            .map(|t| t.map(|i| remap[i as usize]))
            .collect();
        Self {
            vertices: out,
            triangles,
        }
    }

    /// Reads an STL (binary or ASCII) or OBJ file, chosen by extension (`.stl`, `.obj`).
    ///
    /// # Errors
    ///
    /// [`Error::Io`] when the file cannot be read, [`Error::Format`] for another extension or
    /// malformed content (naming the line for text formats), [`Error::InvalidMesh`] as for
    /// [`TriangleMesh::new`].
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let io = |source| Error::Io {
            path: path.to_path_buf(),
            source,
        };
        match ext.as_deref() {
            Some("stl") => {
                let bytes = std::fs::read(path).map_err(io)?;
                Self::parse_stl(&bytes, path)
            }
            Some("obj") => {
                let file = std::fs::File::open(path).map_err(io)?;
                Self::parse_obj(std::io::BufReader::new(file), path)
            }
            _ => Err(Error::Format {
                path: path.to_path_buf(),
                reason: "unknown mesh format: expected a .stl or .obj file".into(),
            }),
        }
    }

    /// Reads an STL (binary or ASCII) from any reader. `name` is used in error messages.
    ///
    /// # Errors
    ///
    /// As [`TriangleMesh::from_path`], with `name` as the path.
    pub fn from_stl_reader(mut reader: impl Read, name: &str) -> Result<Self> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).map_err(|source| Error::Io {
            path: name.into(),
            source,
        })?;
        Self::parse_stl(&bytes, Path::new(name))
    }

    /// Reads a Wavefront OBJ (all objects merged, polygons triangulated) from any reader.
    /// `name` is used in error messages.
    ///
    /// # Errors
    ///
    /// As [`TriangleMesh::from_path`], with `name` as the path.
    pub fn from_obj_reader(reader: impl BufRead, name: &str) -> Result<Self> {
        Self::parse_obj(reader, Path::new(name))
    }

    fn parse_stl(bytes: &[u8], path: &Path) -> Result<Self> {
        let format = |reason: String| Error::Format {
            path: path.to_path_buf(),
            reason,
        };
        if bytes.is_empty() {
            return Err(format("empty file".into()));
        }
        // Binary STL is recognised by its size (84 + 50 n bytes), never by its header: real
        // binary files do start with "solid" (a known exporter bug).
        let count = bytes
            .get(80..84)
            .map(|c| u64::from(u32::from_le_bytes([c[0], c[1], c[2], c[3]])));
        if let Some(n) = count {
            if 84 + 50 * n == bytes.len() as u64 {
                let (vertices, tris) = binary_stl(&bytes[84..]);
                return Self::checked(vertices, tris, Some(&path.display().to_string()));
            }
        }
        if !bytes.trim_ascii_start().starts_with(b"solid") {
            return Err(format(match count {
                Some(n) => format!(
                    "binary STL header announces {n} triangles ({} bytes) but the file has {} bytes \
                     (truncated or corrupt)",
                    84 + 50 * n,
                    bytes.len()
                ),
                None => format!(
                    "{} bytes: too short for a binary STL (84-byte header) and not ASCII STL",
                    bytes.len()
                ),
            }));
        }
        let (vertices, tris) = crate::mesh_text::parse(bytes)
            .map_err(|(line, msg)| format(format!("ASCII STL line {line}: {msg}")))?;
        Self::checked(vertices, tris, Some(&path.display().to_string()))
    }

    fn parse_obj(mut reader: impl BufRead, path: &Path) -> Result<Self> {
        let mut bytes = Vec::new();
        reader.read_to_end(&mut bytes).map_err(|source| Error::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let text = String::from_utf8(bytes).map_err(|e| Error::Format {
            path: path.to_path_buf(),
            reason: format!(
                "OBJ line {}: not UTF-8 text",
                crate::mesh_text::line_of(e.as_bytes(), e.utf8_error().valid_up_to())
            ),
        })?;
        let opts = tobj::LoadOptions {
            triangulate: true,
            single_index: false,
            ..Default::default()
        };
        let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &opts, |_| {
            Err(tobj::LoadError::OpenFileFailed) // materials are not needed
        })
        .map_err(|e| {
            let where_ = crate::mesh_text::locate_obj_error(&text)
                .map(|(line, what)| format!("line {line}: {what}"))
                .unwrap_or_else(|| e.to_string());
            Error::Format {
                path: path.to_path_buf(),
                reason: format!("OBJ {where_}"),
            }
        })?;
        let mut vertices = Vec::new();
        let mut tris = Vec::new();
        for m in &models {
            let base = vertices.len() as u32;
            vertices.extend(
                m.mesh
                    .positions
                    .chunks_exact(3)
                    .map(|p| Vec3::new(p[0], p[1], p[2])),
            );
            tris.extend(
                m.mesh
                    .indices
                    .chunks_exact(3)
                    .map(|t| [t[0] + base, t[1] + base, t[2] + base]),
            );
        }
        // tobj accepts some bad face indices (its checks are per object); when ours then
        // fail, name the line as for tobj's own errors.
        Self::checked(vertices, tris, Some(&path.display().to_string())).map_err(|e| {
            match (&e, crate::mesh_text::locate_obj_error(&text)) {
                (Error::InvalidMesh { .. }, Some((line, what))) => Error::Format {
                    path: path.to_path_buf(),
                    reason: format!("OBJ line {line}: {what}"),
                },
                _ => e,
            }
        })
    }

    /// A closed cylinder along +z: bottom centre `base`, `radius`, `height` (world units), its
    /// round side approximated by `segments` facets (at least 3).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless radius > 0, height > 0 and segments ≥ 3.
    pub fn cylinder(base: Vec3, radius: f32, height: f32, segments: u32) -> Result<Self> {
        if segments < 3 || !(radius > 0.0 && height > 0.0) {
            return Err(Error::param(
                "cylinder",
                "needs radius > 0, height > 0 and at least 3 segments",
            ));
        }
        let n = segments;
        let mut v = vec![base, base + Vec3::Z * height];
        for i in 0..n {
            let a = std::f32::consts::TAU * i as f32 / n as f32;
            let p = base + Vec3::new(radius * a.cos(), radius * a.sin(), 0.0);
            v.push(p);
            v.push(p + Vec3::Z * height);
        }
        let mut t = Vec::with_capacity(4 * n as usize);
        for i in 0..n {
            let (b0, t0) = (2 + 2 * i, 3 + 2 * i);
            let (b1, t1) = (2 + 2 * ((i + 1) % n), 3 + 2 * ((i + 1) % n));
            t.extend([[0, b1, b0], [1, t0, t1], [b0, b1, t1], [b0, t1, t0]]);
        }
        Self::new(v, t)
    }

    /// Returns the mesh scaled about the origin by `s` (for example 25.4 for inches to mm).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `s` is finite and > 0.
    pub fn scaled(&self, s: f32) -> Result<Self> {
        if !(s.is_finite() && s > 0.0) {
            return Err(Error::param(
                "scale",
                format!("must be finite and > 0, got {s}"),
            ));
        }
        let vertices = self.vertices.iter().map(|v| *v * s).collect();
        Self::checked(vertices, self.triangles.clone(), None)
    }

    /// Returns the mesh moved by `offset` (world units).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `offset` is finite; [`Error::InvalidMesh`] when a
    /// moved vertex overflows f32.
    pub fn translated(&self, offset: Vec3) -> Result<Self> {
        self.transformed(glam::Affine3A::from_translation(offset))
    }

    /// Returns the mesh rotated about the origin by `rotation` (normalized first).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless `rotation` is finite and not zero.
    pub fn rotated(&self, rotation: glam::Quat) -> Result<Self> {
        if !(rotation.is_finite() && rotation.length_squared() > 0.0) {
            return Err(Error::param(
                "rotation",
                format!("must be a finite, non-zero quaternion, got {rotation}"),
            ));
        }
        self.transformed(glam::Affine3A::from_quat(rotation.normalize()))
    }

    /// Returns a Y-up mesh (as many OBJ files and game engines store them) in this crate's
    /// Z-up frame: (x, y, z) → (x, −z, y), a rotation of +90° about x, so that the mesh's
    /// up (+y) becomes +z and its winding, and so its outside, stay as they were.
    ///
    /// # Errors
    ///
    /// None in practice (a rotation keeps finite vertices finite); the `Result` is that of
    /// [`TriangleMesh::transformed`].
    pub fn y_up_to_z_up(&self) -> Result<Self> {
        self.transformed(glam::Affine3A::from_rotation_x(std::f32::consts::FRAC_PI_2))
    }

    /// Returns the mesh under the affine map `m` (world units). A map that mirrors
    /// (negative determinant) would turn the mesh inside out: its triangles are re-wound so
    /// that they stay counter-clockwise seen from outside.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a map that is not finite or is singular (it would
    /// flatten the mesh); [`Error::InvalidMesh`] when the result is degenerate or a vertex
    /// overflows f32.
    pub fn transformed(&self, m: glam::Affine3A) -> Result<Self> {
        let det = m.matrix3.determinant();
        if !(m.is_finite() && det.is_normal()) {
            return Err(Error::param(
                "transform",
                format!("must be finite and invertible, got determinant {det}"),
            ));
        }
        let vertices = self
            .vertices
            .iter()
            .map(|&v| m.transform_point3(v))
            .collect();
        let mut triangles = self.triangles.clone();
        if det < 0.0 {
            for t in &mut triangles {
                t.swap(1, 2);
            }
        }
        Self::checked(vertices, triangles, None)
    }

    /// Welded vertex positions, world units.
    pub fn vertices(&self) -> &[Vec3] {
        &self.vertices
    }

    /// Triangles as vertex indices (counter-clockwise seen from outside for a well-formed mesh).
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    /// Number of triangles.
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// Axis-aligned bounding box `(min, max)` in world units.
    pub fn bbox(&self) -> (Vec3, Vec3) {
        self.vertices
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(*v), hi.max(*v))
            })
    }

    /// Whether every edge is shared by exactly two triangles (a closed, manifold surface).
    pub fn is_closed(&self) -> bool {
        let mut edges: HashMap<(u32, u32), u32> =
            HashMap::with_capacity(self.triangles.len() * 3 / 2);
        for t in &self.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *edges.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        edges.values().all(|&c| c == 2)
    }

    /// Total surface area, world units squared.
    pub fn surface_area(&self) -> f64 {
        self.triangles.iter().map(|t| self.triangle_area(t)).sum()
    }

    /// Enclosed volume, world units³, by the divergence theorem: positive when the triangles
    /// are counter-clockwise seen from outside, negative for an inside-out mesh. Meaningful
    /// for closed meshes.
    ///
    /// ```
    /// use levelset_grid::{TriangleMesh, Vec3};
    /// let cylinder = TriangleMesh::cylinder(Vec3::ZERO, 1.0, 2.0, 6)?; // a hexagonal prism
    /// let hexagon = 1.5 * 3f64.sqrt();
    /// assert!((cylinder.volume() - 2.0 * hexagon).abs() < 1e-6);
    /// # Ok::<(), levelset_grid::Error>(())
    /// ```
    pub fn volume(&self) -> f64 {
        // Tetrahedra from a vertex of the mesh rather than the origin: a part far from the
        // origin would otherwise lose digits to cancellation.
        let o = self.vertices.first().map_or(DVec3::ZERO, |v| v.as_dvec3());
        let six: f64 = self
            .triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize].as_dvec3() - o);
                a.dot(b.cross(c))
            })
            .sum();
        six / 6.0
    }

    /// Writes the mesh as binary STL: an 80-byte header of zeros, the triangle count, then 50
    /// bytes per triangle (the unit facet normal from the winding and three corners, f32,
    /// world units).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] above 2³² − 1 triangles (the format's count field);
    /// [`Error::Io`] when a write fails.
    pub fn write_stl(&self, mut w: impl Write) -> Result<()> {
        if u32::try_from(self.triangles.len()).is_err() {
            return Err(Error::param(
                "mesh",
                format!(
                    "{} triangles do not fit binary STL's 32-bit count",
                    self.triangles.len()
                ),
            ));
        }
        let facets = self.triangles.iter().map(|t| {
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            stl_io::Triangle {
                normal: stl_io::Normal::new((b - a).cross(c - a).normalize_or_zero().to_array()),
                vertices: [a, b, c].map(|p| stl_io::Vertex::new(p.to_array())),
            }
        });
        stl_io::write_stl(&mut w, facets).map_err(crate::atomic::io_err)
    }

    /// Writes the mesh as Wavefront OBJ text: a comment line, one `v x y z` line per vertex
    /// (world units, the shortest decimals that read back exactly), then one `f a b c` line
    /// per triangle (1-based indices, the mesh's winding).
    ///
    /// # Errors
    ///
    /// [`Error::Io`] when a write fails.
    pub fn write_obj(&self, w: impl Write) -> Result<()> {
        let mut w = BufWriter::new(w);
        let mut body = || -> std::io::Result<()> {
            writeln!(
                w,
                "# levelset-grid: {} vertices, {} triangles",
                self.vertices.len(),
                self.triangles.len()
            )?;
            for v in &self.vertices {
                writeln!(w, "v {} {} {}", v.x, v.y, v.z)?;
            }
            for t in &self.triangles {
                writeln!(w, "f {} {} {}", t[0] + 1, t[1] + 1, t[2] + 1)?;
            }
            w.flush()
        };
        body().map_err(crate::atomic::io_err)
    }

    /// Writes the mesh to `path` in the format its extension names (`.stl`: binary STL, as
    /// [`TriangleMesh::write_stl`]; `.obj`: as [`TriangleMesh::write_obj`]), through
    /// [`write_atomically`](crate::write_atomically): the file appears complete or not at all.
    ///
    /// # Errors
    ///
    /// [`Error::Format`] for another extension (nothing is written), [`Error::Io`] naming
    /// `path` when it cannot be written, and the writers' errors.
    pub fn write_to_path(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        match ext.as_deref() {
            Some("stl") => crate::atomic::write_atomically(path, |w| self.write_stl(w)),
            Some("obj") => crate::atomic::write_atomically(path, |w| self.write_obj(w)),
            _ => Err(Error::Format {
                path: path.to_path_buf(),
                reason: "unknown mesh format: expected a .stl or .obj file".into(),
            }),
        }
    }

    fn triangle_area(&self, t: &[u32; 3]) -> f64 {
        let [a, b, c] = t.map(|i| self.vertices[i as usize].as_dvec3());
        0.5 * (b - a).cross(c - a).length()
    }
}

/// FxHash's multiply-rotate hash for the welding cells' integer keys: a weld looks up 27 cells
/// per vertex (meshing spot, 0.5 M vertices, took 2.0 s with std's SipHash, 0.40 s with this).
#[derive(Default)]
struct CellHasher(u64);

impl Hasher for CellHasher {
    fn write(&mut self, bytes: &[u8]) {
        for &b in bytes {
            self.write_u64(u64::from(b));
        }
    }

    fn write_u64(&mut self, x: u64) {
        self.0 = (self.0.rotate_left(5) ^ x).wrapping_mul(0x51_7c_c1_b7_27_22_0a_95);
    }

    fn write_i64(&mut self, x: i64) {
        self.write_u64(x as u64);
    }

    fn finish(&self) -> u64 {
        self.0
    }
}

/// The triangles of a binary STL body (50-byte records: normal, 3 corners, attribute), three
/// vertices each; welding follows in [`TriangleMesh::checked`].
fn binary_stl(body: &[u8]) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let f = |b: &[u8]| f32::from_le_bytes([b[0], b[1], b[2], b[3]]);
    let vertices: Vec<Vec3> = body
        .chunks_exact(50)
        .flat_map(|r| (0..3).map(move |c| &r[12 + 12 * c..24 + 12 * c]))
        .map(|p| Vec3::new(f(&p[0..4]), f(&p[4..8]), f(&p[8..12])))
        .collect();
    let tris = (0..vertices.len() as u32 / 3)
        .map(|t| [3 * t, 3 * t + 1, 3 * t + 2])
        .collect();
    (vertices, tris)
}

#[cfg(test)]
mod tests {
    use glam::{Affine3A, Quat, Vec3};

    use super::TriangleMesh;
    use crate::Error;

    fn cylinder() -> TriangleMesh {
        TriangleMesh::cylinder(Vec3::new(1.0, 2.0, 0.5), 3.0, 4.0, 48).unwrap()
    }

    fn close(a: Vec3, b: Vec3) -> bool {
        (a - b).abs().max_element() < 1e-4
    }

    #[test]
    fn rigid_motions_keep_volume_closure_and_outside() {
        let m = cylinder();
        let v = m.volume();
        assert!(v > 0.0);
        let moved = m.translated(Vec3::new(-1.0, 0.5, 10.0)).unwrap();
        let (lo, hi) = moved.bbox();
        assert!(close(lo, m.bbox().0 + Vec3::new(-1.0, 0.5, 10.0)), "{lo}");
        assert!(close(hi, m.bbox().1 + Vec3::new(-1.0, 0.5, 10.0)), "{hi}");
        let turned = m
            .rotated(Quat::from_rotation_z(0.7) * Quat::from_rotation_x(0.3))
            .unwrap();
        for t in [&moved, &turned] {
            assert!(t.is_closed());
            assert!((t.volume() - v).abs() < 1e-4 * v, "{} vs {v}", t.volume());
        }
    }

    #[test]
    fn y_up_becomes_z_up() {
        // A Y-up cylinder: its axis along +y.
        let y_up = cylinder().transformed(Affine3A::from_rotation_x(-std::f32::consts::FRAC_PI_2));
        let y_up = y_up.unwrap();
        let (lo, hi) = y_up.bbox();
        assert!((hi.y - lo.y - 4.0).abs() < 1e-4, "{lo} {hi}");
        let z_up = y_up.y_up_to_z_up().unwrap();
        let (lo, hi) = z_up.bbox();
        assert!((hi.z - lo.z - 4.0).abs() < 1e-4, "{lo} {hi}");
        assert!(close(lo, cylinder().bbox().0) && close(hi, cylinder().bbox().1));
        assert!(z_up.volume() > 0.0);
    }

    #[test]
    fn a_mirror_is_rewound_and_bad_maps_are_refused() {
        let m = cylinder();
        let mirrored = m
            .transformed(Affine3A::from_scale(Vec3::new(-1.0, 1.0, 1.0)))
            .unwrap();
        assert!(mirrored.is_closed());
        assert!((mirrored.volume() - m.volume()).abs() < 1e-4 * m.volume());
        for bad in [
            Affine3A::from_scale(Vec3::new(1.0, 0.0, 1.0)),
            Affine3A::from_translation(Vec3::new(f32::NAN, 0.0, 0.0)),
        ] {
            let e = m.transformed(bad).unwrap_err();
            assert!(
                matches!(
                    e,
                    Error::InvalidParameter {
                        name: "transform",
                        ..
                    }
                ),
                "{e:?}"
            );
        }
        let e = m.rotated(Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)).unwrap_err();
        assert!(
            matches!(
                e,
                Error::InvalidParameter {
                    name: "rotation",
                    ..
                }
            ),
            "{e:?}"
        );
    }
}
