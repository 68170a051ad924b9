//! Analytic level sets (sphere, box), CSG, and the built-in demo part.

use glam::DVec3;

use crate::ffi::{CsgOp, NativeGrid};
use crate::grid::{check_memory, check_voxel_size};
use crate::DEFAULT_MEMORY_LIMIT;
use crate::{Error, LevelSetGrid, Result};

fn check_half_width(w: f64) -> Result<()> {
    if w.is_finite() && w >= 1.0 {
        Ok(())
    } else {
        Err(Error::param(
            "half_width",
            format!("must be at least 1 voxel, got {w}"),
        ))
    }
}

impl LevelSetGrid {
    /// A sphere of `radius` (world units) around `center` (OpenVDB `createLevelSetSphere`),
    /// voxel size `h`, band `half_width` voxels.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for a voxel size that is not finite and > 0, a half width
    /// not above 1 (createLevelSetSphere needs more), or a non-finite centre or a radius not
    /// above `h`; [`Error::TooLarge`] when its band would need more than
    /// [`DEFAULT_MEMORY_LIMIT`].
    pub fn sphere(center: DVec3, radius: f64, h: f64, half_width: f64) -> Result<Self> {
        check_voxel_size(h)?;
        check_half_width(half_width)?;
        if half_width == 1.0 {
            return Err(Error::param(
                "half_width",
                "a sphere's band must be more than 1 voxel wide (OpenVDB's createLevelSetSphere)",
            ));
        }
        if !(radius.is_finite() && radius > h && center.is_finite()) {
            return Err(Error::param(
                "radius",
                format!("needs a finite centre and radius > voxel size, got {radius}"),
            ));
        }
        // The band: the sphere's area times the band's thickness, in voxels.
        let shell = 4.0 * std::f64::consts::PI * (radius / h).powi(2) * (2.0 * half_width + 1.0);
        check_memory(shell, DEFAULT_MEMORY_LIMIT)?;
        Self::wrap(NativeGrid::sphere(center, radius, h, half_width))
    }

    /// An axis-aligned box `[min, max]` (world units; OpenVDB `createLevelSetBox`), voxel
    /// size `h`, band `half_width` voxels.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] as for [`LevelSetGrid::sphere`], or for corners that are
    /// not finite or not more than a voxel apart; [`Error::TooLarge`] when its band would need
    /// more than [`DEFAULT_MEMORY_LIMIT`].
    pub fn cuboid(min: DVec3, max: DVec3, h: f64, half_width: f64) -> Result<Self> {
        check_voxel_size(h)?;
        check_half_width(half_width)?;
        if !(min.is_finite() && max.is_finite()) || (max - min).min_element() <= h {
            return Err(Error::param(
                "box",
                format!("needs finite corners more than a voxel apart, got {min} .. {max}"),
            ));
        }
        let e = (max - min) / h;
        let area = 2.0 * (e.x * e.y + e.y * e.z + e.z * e.x);
        check_memory(area * (2.0 * half_width + 1.0), DEFAULT_MEMORY_LIMIT)?;
        Self::wrap(NativeGrid::cuboid(min, max, h, half_width))
    }

    /// Union (material of either), as a new grid. Both grids need the same voxel size.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] (`ValueError`) when the voxel sizes differ.
    pub fn union(&self, other: &Self) -> Result<Self> {
        Self::wrap(self.inner.csg(&other.inner, CsgOp::Union))
    }

    /// Difference (material of `self` not in `other`), as a new grid.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] (`ValueError`) when the voxel sizes differ.
    pub fn difference(&self, other: &Self) -> Result<Self> {
        Self::wrap(self.inner.csg(&other.inner, CsgOp::Difference))
    }

    /// Intersection (material of both), as a new grid.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] (`ValueError`) when the voxel sizes differ.
    pub fn intersection(&self, other: &Self) -> Result<Self> {
        Self::wrap(self.inner.csg(&other.inner, CsgOp::Intersection))
    }

    /// The built-in demo part, generated (not shipped as a file): a 60 × 40 × 8 mm plate with
    /// four through-holes of 8 mm diameter and a dome of radius 14 mm (centre 4 mm above the
    /// bottom) rising 10 mm above the plate; voxel size `h` mm, half width 3. Bottom face at
    /// z = 0, centred on the z axis. The holes are meshed cylinders, so building the part also
    /// exercises the mesh route.
    pub fn demo_part(h: f64) -> Result<Self> {
        Self::demo_part_with_band(h, crate::grid::DEFAULT_HALF_WIDTH)
    }

    /// The [demo part](Self::demo_part) with a half width of `w` voxels (e.g. wide enough for
    /// a [`CollisionModel`](crate::CollisionModel)'s tool).
    ///
    /// # Errors
    /// As [`demo_part`](Self::demo_part), and [`Error::InvalidParameter`] for a half width
    /// below 1.
    pub fn demo_part_with_band(h: f64, w: f64) -> Result<Self> {
        if !(w.is_finite() && w >= 1.0) {
            return Err(Error::param(
                "half width",
                format!("must be at least 1 voxel, got {w}"),
            ));
        }
        let mut part = Self::cuboid(
            DVec3::new(-30.0, -20.0, 0.0),
            DVec3::new(30.0, 20.0, 8.0),
            h,
            w,
        )?;
        let dome = Self::sphere(DVec3::new(0.0, 0.0, 4.0), 14.0, h, w)?;
        let above = Self::cuboid(
            DVec3::new(-15.0, -15.0, 4.0),
            DVec3::new(15.0, 15.0, 19.0),
            h,
            w,
        )?;
        part = part.union(&dome.intersection(&above)?)?;
        let settings = crate::BuildSettings::new(h).half_width(w);
        // The holes reach a band beyond the plate's faces: the difference then holds the
        // distance to the hole's wall all through the plate (with shorter holes it would hold
        // the distance to their caps near the faces, far below the true one).
        let reach = (2.0 + w * h) as f32;
        for (x, y) in [(-20.0, -10.0), (20.0, -10.0), (-20.0, 10.0), (20.0, 10.0)] {
            let base = glam::Vec3::new(x as f32, y as f32, -reach);
            let mesh = crate::TriangleMesh::cylinder(base, 4.0, 8.0 + 2.0 * reach, 96)?;
            part = part.difference(&Self::from_mesh(&mesh, &settings)?)?;
        }
        Ok(part)
    }
}
