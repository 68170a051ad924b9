//! Stock to machine from, and offset surfaces (machining allowances).

use glam::{DVec3, Vec3};

use crate::{Axis, BuildSettings, Error, LevelSetGrid, Result, TriangleMesh};

/// The shape of a stock around a part.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StockShape {
    /// The part's axis-aligned bounding box, grown by the margin on every side.
    Box,
    /// A cylinder along the axis around the part's bounding box (its cross-section's
    /// circumscribed circle), grown by the margin radially and at both ends.
    Cylinder(Axis),
}

/// Facets of a stock cylinder: the polygon circumscribes the circle, so the stock never cuts
/// into the margin.
const CYLINDER_SEGMENTS: u32 = 256;

impl LevelSetGrid {
    /// The zero surface moved `distance` outward along its normals (negative: inward), world
    /// units, on the same voxels and half width: a machining allowance (`offset(0.5)` is the
    /// part with 0.5 mm more material everywhere). The band is first widened to reach the new
    /// surface, so the result is a true distance field there, not a shifted narrow band.
    ///
    /// ```
    /// use levelset_grid::{DVec3, LevelSetGrid};
    /// let g = LevelSetGrid::sphere(DVec3::ZERO, 5.0, 0.1, 3.0)?;
    /// let grown = g.offset(1.5)?;
    /// let d = grown.sample(&[DVec3::new(6.5, 0.0, 0.0), DVec3::new(7.0, 0.0, 0.0)])?;
    /// assert!(d[0].abs() < 0.01 && (d[1] - 0.3).abs() < 0.01);
    /// # Ok::<(), levelset_grid::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a non-finite distance or one past 60 voxels (widen the
    /// band in steps, or use a coarser grid); errors of [`widened`](Self::widened).
    pub fn offset(&self, distance: f64) -> Result<Self> {
        let h = self.voxel_size();
        let hw = self.half_width();
        if !distance.is_finite() || distance.abs() > 60.0 * h {
            return Err(Error::param(
                "offset distance",
                format!(
                    "must be finite and within 60 voxels ({} world units), got {distance}",
                    60.0 * h
                ),
            ));
        }
        let mut out = self.widened((hw + distance.abs() / h + 1.0).min(64.0))?;
        out.inner.shift(distance, hw)?;
        Ok(out)
    }

    /// A stock around `part`: its surface's bounding box (or a cylinder around it) grown by
    /// `margin` (world units), on the part's voxel size and half width. Deposits on a stock
    /// go through [`BuildState::on_base`](crate::BuildState::on_base); removals through
    /// [`remove_swept`](Self::remove_swept).
    ///
    /// ```
    /// use levelset_grid::{Axis, DVec3, LevelSetGrid, StockShape};
    /// let part = LevelSetGrid::sphere(DVec3::ZERO, 5.0, 0.2, 3.0)?;
    /// let stock = LevelSetGrid::stock(&part, StockShape::Cylinder(Axis::Z), 1.0)?;
    /// assert_eq!(stock.uncovered_volume(&part)?, 0.0);
    /// let v = stock.measure()?.volume; // r = 5√2 + 1, 12 mm high
    /// let r = 5.0 * 2f64.sqrt() + 1.0;
    /// assert!((v - std::f64::consts::PI * r * r * 12.0).abs() < 0.01 * v);
    /// # Ok::<(), levelset_grid::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a margin that is not finite and ≥ 0, or a part without a
    /// surface; errors of the grid constructors.
    pub fn stock(part: &LevelSetGrid, shape: StockShape, margin: f64) -> Result<Self> {
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(Error::param(
                "stock margin",
                format!("must be finite and >= 0, got {margin}"),
            ));
        }
        let mut lo = DVec3::ZERO;
        let mut hi = DVec3::ZERO;
        for axis in [Axis::X, Axis::Y, Axis::Z] {
            let (a, b) = part.surface_extent(axis)?.ok_or_else(|| {
                Error::param(
                    "stock",
                    "the part grid has no surface to put a stock around",
                )
            })?;
            lo[axis.index()] = a;
            hi[axis.index()] = b;
        }
        let (h, hw) = (part.voxel_size(), part.half_width());
        match shape {
            StockShape::Box => Self::cuboid(lo - margin, hi + margin, h, hw),
            StockShape::Cylinder(axis) => {
                let a = axis.index();
                let (u, v) = ((a + 1) % 3, (a + 2) % 3);
                let half = 0.5 * DVec3::new(hi[u] - lo[u], hi[v] - lo[v], 0.0);
                let radius = (half.length() + margin)
                    / (std::f64::consts::PI / f64::from(CYLINDER_SEGMENTS)).cos();
                let height = hi[a] - lo[a] + 2.0 * margin;
                // Built along z, then turned onto the axis by a cyclic permutation of the
                // coordinates (which keeps the facets' orientation).
                let mesh = TriangleMesh::cylinder(
                    Vec3::new(0.0, 0.0, 0.0),
                    radius as f32,
                    height as f32,
                    CYLINDER_SEGMENTS,
                )?;
                let mut centre = DVec3::ZERO;
                centre[u] = 0.5 * (lo[u] + hi[u]);
                centre[v] = 0.5 * (lo[v] + hi[v]);
                centre[a] = lo[a] - margin;
                let vertices = mesh
                    .vertices()
                    .iter()
                    .map(|p| {
                        let mut q = DVec3::ZERO;
                        q[u] = f64::from(p.x);
                        q[v] = f64::from(p.y);
                        q[a] = f64::from(p.z);
                        (q + centre).as_vec3()
                    })
                    .collect();
                let mesh = TriangleMesh::new(vertices, mesh.triangles().to_vec())?;
                Self::from_mesh(&mesh, &BuildSettings::new(h).half_width(hw))
            }
        }
    }

    /// The volume of `part` outside this grid (world units³): zero when this stock contains
    /// the part, up to the grids' resolution.
    ///
    /// # Errors
    /// As [`difference`](Self::difference) and [`measure`](Self::measure).
    pub fn uncovered_volume(&self, part: &LevelSetGrid) -> Result<f64> {
        let outside = part.difference(self)?;
        if outside.active_voxel_count() == 0 {
            return Ok(0.0);
        }
        Ok(outside.measure()?.volume.max(0.0))
    }
}
