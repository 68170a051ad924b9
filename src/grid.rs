//! [`LevelSetGrid`]: a narrow-band signed distance grid (OpenVDB `FloatGrid`, level-set class).

use glam::{DVec3, IVec3};

use crate::ffi::{NativeGrid, ProgressSink};
use crate::{Error, Progress, Result, SignMode, SignReport, TriangleMesh};

mod edges;
mod query;

pub use edges::{EdgeNormals, EDGE_ANGLE_DEG, EDGE_UNRELIABLE_DEG};
pub use query::SurfaceNormals;

/// Default narrow-band half width in voxels (OpenVDB's `LEVEL_SET_HALF_WIDTH`).
pub const DEFAULT_HALF_WIDTH: f64 = 3.0;

/// Default memory limit for a build: 16 GiB, leaving room on a 24 GiB machine for OpenVDB's
/// temporary grids during meshToVolume.
pub const DEFAULT_MEMORY_LIMIT: u64 = 16 << 30;

/// How to turn a mesh into a level set.
///
/// ```
/// use levelset_grid::BuildSettings;
/// let s = BuildSettings::new(0.2).half_width(3.0);
/// assert_eq!(s.voxel_size, 0.2);
/// ```
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BuildSettings {
    /// Voxel edge length h, world units (> 0).
    pub voxel_size: f64,
    /// Narrow band outside the surface, in voxels (>= 1).
    pub exterior_width: f64,
    /// Narrow band inside the surface, in voxels (>= 1).
    pub interior_width: f64,
    /// Refuse to build when the estimated memory exceeds this many bytes.
    pub memory_limit: u64,
    /// How the band's signs are decided (default [`SignMode::Auto`]).
    pub sign: SignMode,
    /// Progress reports and cancellation of the build (a run-time hook: not in the serde form).
    #[cfg_attr(feature = "serde", serde(skip))]
    pub progress: Progress,
}

impl BuildSettings {
    /// Settings with voxel size `h` (world units) and the default half width of 3 voxels.
    pub fn new(voxel_size: f64) -> Self {
        Self {
            voxel_size,
            exterior_width: DEFAULT_HALF_WIDTH,
            interior_width: DEFAULT_HALF_WIDTH,
            memory_limit: DEFAULT_MEMORY_LIMIT,
            sign: SignMode::Auto,
            progress: Progress::default(),
        }
    }

    /// Sets both band half widths, in voxels (the paper used 1).
    pub fn half_width(mut self, voxels: f64) -> Self {
        self.exterior_width = voxels;
        self.interior_width = voxels;
        self
    }

    /// Sets the exterior band half width alone, in voxels (collision queries need the tool's
    /// radius). meshToVolume computes the voxels next to the surface exactly and propagates
    /// the rest of a wide band from the neighbours' closest triangles, which can overestimate
    /// a distance (measured: up to 0.84 mm at 1 mm voxels, 0.011 mm at 0.2 mm);
    /// [`DistanceVolume::correct_exterior`](crate::DistanceVolume::correct_exterior) makes
    /// them exact.
    pub fn exterior(mut self, voxels: f64) -> Self {
        self.exterior_width = voxels;
        self
    }

    /// Sets the memory limit in bytes.
    pub fn memory_limit(mut self, bytes: u64) -> Self {
        self.memory_limit = bytes;
        self
    }

    /// Sets how the band's signs are decided.
    pub fn sign(mut self, mode: SignMode) -> Self {
        self.sign = mode;
        self
    }

    /// Sets the build's progress reports and cancellation: OpenVDB's progress through
    /// meshToVolume, then 1.0 when the grid is built and checked; a cancelled token ends the
    /// build with [`Error::Cancelled`].
    pub fn progress(mut self, progress: Progress) -> Self {
        self.progress = progress;
        self
    }

    fn validate(&self) -> Result<()> {
        check_voxel_size(self.voxel_size)?;
        for (name, w) in [
            ("exterior_width", self.exterior_width),
            ("interior_width", self.interior_width),
        ] {
            if !(w.is_finite() && w >= 1.0) {
                return Err(Error::param(
                    name,
                    format!("half width must be at least 1 voxel, got {w}"),
                ));
            }
        }
        Ok(())
    }

    /// Estimated number of voxels the build of `mesh` touches: meshToVolume visits the voxels
    /// within the band (half width + 1 voxel) of each triangle. Their union is bounded by the sum
    /// of each triangle's band (area·2r + perimeter·πr²/2 + 4/3·πr³: right for slivers, which
    /// reach far) and by the band around the mesh's bounding box (right for tiny triangles and
    /// wide bands, whose bands overlap); the estimate is the smaller bound.
    fn estimate(&self, mesh: &TriangleMesh) -> f64 {
        let h = self.voxel_size;
        let r = self.exterior_width.max(self.interior_width) + 1.0;
        let pi = std::f64::consts::PI;
        let per_triangle: f64 = mesh
            .triangles()
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| mesh.vertices()[i as usize].as_dvec3() / h);
                let area = 0.5 * (b - a).cross(c - a).length();
                let perimeter = (b - a).length() + (c - b).length() + (a - c).length();
                area * 2.0 * r + perimeter * pi * r * r / 2.0 + 4.0 / 3.0 * pi * r.powi(3)
            })
            .sum();
        let (lo, hi) = mesh.bbox();
        let boxed = ((hi - lo).as_dvec3() / h + 2.0 * r + 1.0).element_product();
        per_triangle.min(boxed)
    }
}

/// Refuses work that touches about `voxels` voxels when their memory would exceed `limit`
/// bytes ([`Error::TooLarge`]).
pub(crate) fn check_memory(voxels: f64, limit: u64) -> Result<()> {
    let bytes = voxels * BYTES_PER_VOXEL;
    if bytes <= limit as f64 {
        return Ok(());
    }
    Err(Error::TooLarge {
        estimated_voxels: voxels.min(u64::MAX as f64) as u64,
        estimated_bytes: bytes.min(u64::MAX as f64) as u64,
        limit_bytes: limit,
    })
}

/// How far from the origin (in voxels) a mesh may reach: 2²⁰, where f32 voxel indices (the
/// mesh's points in meshToVolume) are 1/8 voxel apart. Beyond, OpenVDB silently builds a wrong
/// grid (a 10 mm cube at 10⁸ mm came out "open") or does not finish (at 10⁹ mm).
const MAX_INDEX: f64 = (1u32 << 20) as f64;

/// Peak memory of a build per voxel it touches, leaf overhead and meshToVolume's temporary
/// grids included (measured: a sliver touching 5·10⁸ voxels reached 23 GB).
const BYTES_PER_VOXEL: f64 = 48.0;

pub(crate) fn check_voxel_size(h: f64) -> Result<()> {
    if h.is_finite() && h > 0.0 {
        Ok(())
    } else {
        Err(Error::param(
            "voxel_size",
            format!("must be finite and > 0, got {h}"),
        ))
    }
}

/// Area and volume of a level set's zero surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measures {
    /// Surface area, world units² (mm²).
    pub area: f64,
    /// Enclosed volume, world units³ (mm³).
    pub volume: f64,
}

/// An axis-aligned box of voxel indices, both corners inclusive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct IndexBox {
    /// Lowest voxel index on each axis.
    pub min: IVec3,
    /// Highest voxel index on each axis (inclusive).
    pub max: IVec3,
}

/// A narrow-band signed distance grid: negative inside material, positive outside, in world
/// units; voxel (i, j, k) is centred at world (i·h, j·h, k·h). Inactive voxels carry
/// ±background with the correct sign.
///
/// Grids are immutable: every operation (CSG, clip) returns a new grid.
///
/// ```
/// use levelset_grid::LevelSetGrid;
/// use glam::DVec3;
/// let g = LevelSetGrid::sphere(DVec3::ZERO, 2.0, 0.1, 3.0)?;
/// let d = g.sample(&[DVec3::new(2.0, 0.0, 0.0), DVec3::ZERO])?;
/// assert!(d[0].abs() < 0.005);               // on the surface
/// assert_eq!(d[1] as f32, -g.background());  // deep inside: -background
/// # Ok::<(), levelset_grid::Error>(())
/// ```
pub struct LevelSetGrid {
    pub(crate) inner: NativeGrid,
}

impl std::fmt::Debug for LevelSetGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LevelSetGrid")
            .field("voxel_size", &self.voxel_size())
            .field("active_voxels", &self.active_voxel_count())
            .finish()
    }
}

/// A one-line summary: voxel size (world units), half width (voxels), active voxels and the
/// active voxels' world bounding box.
///
/// ```
/// use levelset_grid::{DVec3, LevelSetGrid};
/// let g = LevelSetGrid::cuboid(DVec3::ZERO, DVec3::splat(2.0), 0.5, 3.0)?;
/// assert!(g.to_string().starts_with("level set, voxel 0.5, half width 3 voxels, "));
/// # Ok::<(), levelset_grid::Error>(())
/// ```
impl std::fmt::Display for LevelSetGrid {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "level set, voxel {}, half width {} voxels, {} active voxels",
            self.voxel_size(),
            self.half_width(),
            self.active_voxel_count()
        )?;
        match self.world_bbox() {
            Ok(Some((lo, hi))) => write!(f, ", bbox {lo} .. {hi}"),
            Ok(None) => f.write_str(", empty"),
            Err(e) => write!(f, ", bbox unavailable ({e})"),
        }
    }
}

impl LevelSetGrid {
    pub(crate) fn wrap(r: Result<NativeGrid>) -> Result<Self> {
        r.map(|inner| Self { inner })
    }

    /// Builds the level set of a mesh with OpenVDB's meshToVolume (the routine behind
    /// `tools::meshToLevelSet`), after checking the settings and the estimated memory, its
    /// band signed as [`BuildSettings::sign`] says (see [`from_mesh_with_report`](Self::from_mesh_with_report)).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a bad voxel size or half width,
    /// [`Error::TooLarge`] above the memory limit, [`Error::Cancelled`] if
    /// [`BuildSettings::progress`] was cancelled, and [`Error::InvalidMesh`] when OpenVDB silently produced a wrong grid: empty (the
    /// mesh is smaller than a voxel), or without any interior (with [`SignMode::Flood`], an
    /// open mesh whose holes are wider than about 2.5 voxels lets the flood fill leak
    /// everywhere; with the winding number, a mesh that encloses nothing); also when the
    /// mesh reaches more than 2²⁰ voxels from the origin, beyond what OpenVDB's f32 voxel
    /// indices resolve.
    pub fn from_mesh(mesh: &TriangleMesh, settings: &BuildSettings) -> Result<Self> {
        Ok(Self::from_mesh_with_report(mesh, settings)?.0)
    }

    /// As [`from_mesh`](Self::from_mesh), with what the sign step found and did: the mesh's
    /// topology, the mode used, the band voxels whose sign was corrected, ambiguous voxels and
    /// warnings where material may be missing.
    ///
    /// # Errors
    ///
    /// As [`from_mesh`](Self::from_mesh); also [`Error::InvalidParameter`] for
    /// [`SignMode::Exact`] on a mesh that is not closed and consistently oriented.
    pub fn from_mesh_with_report(
        mesh: &TriangleMesh,
        settings: &BuildSettings,
    ) -> Result<(Self, SignReport)> {
        settings.validate()?;
        let (lo, hi) = mesh.bbox();
        let h = settings.voxel_size;
        let reach = lo.abs().max(hi.abs()).max_element();
        if f64::from(reach) / h > MAX_INDEX {
            return Err(Error::InvalidMesh {
                file: None,
                reason: format!(
                    "the part reaches {reach} from the origin, {:.3e} voxels of {h}; OpenVDB builds \
                     in f32 voxel indices, which resolve 1/8 voxel only within {MAX_INDEX} voxels \
                     ({} world units here): move the part nearer the origin or use a larger voxel \
                     size",
                    f64::from(reach) / h,
                    MAX_INDEX * h
                ),
            });
        }
        check_memory(settings.estimate(mesh), settings.memory_limit)?;
        // The sign correction after meshToVolume is not reported: OpenVDB's share ends at 0.9.
        let sink = ProgressSink::new(&settings.progress, 0.9);
        let (result, report) = crate::sign::build(mesh, settings, &sink)?;
        // OpenVDB returns the partial grid of an interrupted build without an error.
        if sink.cancelled() {
            return Err(Error::Cancelled);
        }
        let grid = Self::wrap(result)?;
        let across = f64::from((hi - lo).min_element()) / h;
        grid.check_built(report.used, across)?;
        settings.progress.report(1.0);
        Ok((grid, report))
    }

    /// Catches the grids OpenVDB gets silently wrong; the advice depends on the sign mode used
    /// and on the part's smallest extent `across` in voxels (a larger voxel only helps a part
    /// that stays several voxels across).
    fn check_built(&self, used: SignMode, across: f64) -> Result<()> {
        let invalid = |reason: String| Err(Error::InvalidMesh { file: None, reason });
        if self.active_voxel_count() == 0 {
            return invalid("OpenVDB produced an empty grid: the mesh is degenerate or smaller than a voxel; use a smaller voxel size".into());
        }
        // A leaked fill leaves an unsigned field whose only negative values are rounding noise
        // on the surface (about -1e-7), so "inside" needs a margin, not just a sign. Inactive
        // values count: at half width 1 the voxels inside faces on voxel planes are all
        // clamped to -background and inactive.
        if self
            .inner
            .has_value_below((-0.01 * self.voxel_size()) as f32)
        {
            return Ok(());
        }
        let reason = match used {
            SignMode::Flood => {
                // Twice the voxel must still leave the part 5 voxels across.
                let coarser = if across >= 10.0 {
                    ", or try a larger voxel size (holes narrower than ~2.5 voxels do not leak)"
                } else {
                    ""
                };
                format!(
                    "OpenVDB produced a grid with no interior (no voxel inside material): the mesh \
                     is open (holes wider than ~2.5 voxels let the inside/outside fill leak) or \
                     inside-out; build with SignMode::Auto or SignMode::Winding (lsg --sign auto), \
                     which keep an open mesh's interior, or close the mesh's holes{coarser}"
                )
            }
            _ => format!(
                "the grid has no interior (no voxel inside material) with the {} sign: the \
                 mesh encloses nothing (an open sheet, or surfaces that cancel out)",
                used.name()
            ),
        };
        invalid(reason)
    }

    /// A deep copy.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn try_clone(&self) -> Result<Self> {
        Self::wrap(self.inner.deep_copy())
    }

    /// Voxel edge length h, world units.
    pub fn voxel_size(&self) -> f64 {
        self.inner.voxel_size()
    }

    /// Background value: the distance (world units) carried by inactive voxels, positive
    /// outside and negated inside. For a level set built with half width w: w·h.
    pub fn background(&self) -> f32 {
        self.inner.background()
    }

    /// Exterior narrow-band half width in voxels (background / h). Computed in f32, the
    /// precision the background is stored in, so that a band built 3 voxels wide reads 3.0
    /// rather than 3.0000001 (0.6f32 / 0.2).
    pub fn half_width(&self) -> f64 {
        f64::from(self.background() / self.voxel_size() as f32)
    }

    /// Number of active (narrow-band) voxels.
    pub fn active_voxel_count(&self) -> u64 {
        self.inner.active_voxel_count()
    }

    /// Number of leaf nodes (8×8×8 voxel blocks).
    pub fn leaf_count(&self) -> u64 {
        self.inner.leaf_count()
    }

    /// Memory used by the grid's tree, bytes.
    pub fn memory_usage(&self) -> u64 {
        self.inner.memory_usage()
    }

    /// Bounding box of the active voxels in index space, or `None` for an empty grid.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn index_bbox(&self) -> Result<Option<IndexBox>> {
        Ok(self
            .inner
            .index_bounds()?
            .map(|(min, max)| IndexBox { min, max }))
    }

    /// Bounding box of the active voxel centres in world units `(min, max)`, or `None` for an
    /// empty grid.
    ///
    /// # Errors
    ///
    /// As [`LevelSetGrid::index_bbox`].
    pub fn world_bbox(&self) -> Result<Option<(DVec3, DVec3)>> {
        let h = self.voxel_size();
        Ok(self
            .index_bbox()?
            .map(|b| (b.min.as_dvec3() * h, b.max.as_dvec3() * h)))
    }

    /// The grid's name (stored in .vdb files).
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn name(&self) -> Result<String> {
        self.inner.name()
    }

    /// Sets the grid's name.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn set_name(&mut self, name: &str) -> Result<()> {
        self.inner.set_name(name)
    }

    /// A new grid holding only the part of this one inside the world box `[min, max]`
    /// (OpenVDB `tools::clip`). Note that clip floors both corners to index space: a plane at
    /// z = 0.19 with h = 0.2 selects index 0, so pass k·h + h/2 to select index plane k.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless both corners are finite and `min <= max`;
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn clip(&self, min: DVec3, max: DVec3) -> Result<Self> {
        if !(min.is_finite() && max.is_finite()) || min.cmpgt(max).any() {
            return Err(Error::param(
                "clip box",
                format!("needs finite min <= max, got {min} .. {max}"),
            ));
        }
        Self::wrap(self.inner.clip(min, max))
    }

    /// A new grid with the narrow band widened to `half_width_voxels` on both sides
    /// (OpenVDB `tools::dilateSdf`: fast sweeping outwards from the existing band; the zero
    /// level set moves by at most ~0.003·h, measured on a sphere), background
    /// `half_width_voxels`·h.
    /// A grid whose band is already at least that wide is returned as a copy.
    ///
    /// [`LevelSetGrid::surface_paths`] uses it automatically for normals when the grid's
    /// half width is below [`NORMALS_MIN_HALF_WIDTH`](crate::NORMALS_MIN_HALF_WIDTH) (3 voxels): at the paper's half width of
    /// 1 the central differences would read clamped background values (measured on a sphere of
    /// R = 50 h at the contour points: 1.27° mean, 5.1° max error; on the widened grid 0.019°
    /// mean, 0.086° max; at a true half width of 3: 0.002° mean, 0.005° max).
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] unless 1 ≤ `half_width_voxels` ≤ 64; [`Error::TooLarge`]
    /// when the widened band would need more than
    /// [`DEFAULT_MEMORY_LIMIT`](crate::DEFAULT_MEMORY_LIMIT).
    pub fn widened(&self, half_width_voxels: f64) -> Result<LevelSetGrid> {
        if !(half_width_voxels.is_finite() && (1.0..=64.0).contains(&half_width_voxels)) {
            return Err(Error::param(
                "half width",
                format!("must be in [1, 64] voxels, got {half_width_voxels}"),
            ));
        }
        let now = self.half_width();
        let dilation = (half_width_voxels - now - 1e-6).ceil();
        if dilation < 1.0 {
            return self.try_clone();
        }
        // The band grows about in proportion to its width (both sides).
        check_memory(
            self.active_voxel_count() as f64 * (1.0 + dilation / now.max(1.0)),
            crate::DEFAULT_MEMORY_LIMIT,
        )?;
        Self::wrap(self.inner.widened(dilation as i32, half_width_voxels))
    }

    /// Area (world units²) and enclosed volume (world units³) of the zero surface. The area is
    /// OpenVDB's levelSetMeasure (a smeared Dirac delta over the narrow band). The volume sums
    /// smeared Heavisides over the voxels instead of levelSetMeasure's divergence sum, whose
    /// error on a flat face depends on where the face lies within a voxel (a build front's
    /// volume swung by a percent as it rose): two kernels, 3 and 6 voxels wide, weighted so
    /// that their second moments cancel. A single kernel's sum exceeds the volume by its second
    /// moment times the total mean curvature, and at a sharp edge by more than a curvature
    /// estimate catches; the pair leaves neither bias, and flat faces exact. A band narrower
    /// than 3 voxels gets kernels 2 and 4 voxels wide (under 2 voxels, one kernel as wide as
    /// the band). Parts or layers thinner than 6 voxels read up to 0.06 voxels too thin.
    ///
    /// # Errors
    /// [`Error::OpenVdb`] if OpenVDB rejects the grid (not a level set).
    pub fn measure(&self) -> Result<Measures> {
        let (area, volume) = self.inner.measure()?;
        Ok(Measures { area, volume })
    }

    /// Whether both grids have the same transform, background, active voxels and values,
    /// bit for bit.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn identical(&self, other: &Self) -> Result<bool> {
        self.inner.identical(&other.inner)
    }
}

impl Clone for LevelSetGrid {
    /// Deep copy. Panics only if memory runs out; use [`LevelSetGrid::try_clone`] to handle that.
    fn clone(&self) -> Self {
        self.try_clone()
            .expect("out of memory copying a LevelSetGrid")
    }
}
