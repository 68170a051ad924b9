//! A grid's zero surface (or another iso surface inside its band) as a closed triangle mesh.

use crate::{Error, LevelSetGrid, Result, TriangleMesh};

/// How [`LevelSetGrid::to_mesh`] meshes a grid.
///
/// ```
/// use levelset_grid::{DVec3, LevelSetGrid, MeshSettings};
/// let grid = LevelSetGrid::sphere(DVec3::ZERO, 3.0, 0.2, 3.0)?;
/// let fine = grid.to_mesh(&MeshSettings::default())?;
/// let coarse = grid.to_mesh(&MeshSettings { adaptivity: 0.5, ..MeshSettings::default() })?;
/// assert!(fine.is_closed() && coarse.is_closed());
/// assert!(coarse.triangle_count() < fine.triangle_count());
/// let exact = 4.0 / 3.0 * std::f64::consts::PI * 27.0;
/// assert!((fine.volume() - exact).abs() < 0.01 * exact);
/// # Ok::<(), levelset_grid::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MeshSettings {
    /// OpenVDB's adaptivity, in [0, 1] (no unit): 0 places one vertex in every voxel the
    /// surface crosses; larger values merge voxels where the surface is flat enough into
    /// fewer, larger triangles. Default 0.
    pub adaptivity: f64,
    /// The iso level meshed, world units: 0 is the surface, negative values lie inside it.
    /// Its magnitude must stay below the grid's background (the band). Default 0.
    pub isovalue: f64,
}

impl Default for MeshSettings {
    fn default() -> Self {
        Self {
            adaptivity: 0.0,
            isovalue: 0.0,
        }
    }
}

impl LevelSetGrid {
    /// The iso surface as a triangle mesh (OpenVDB's volumeToMesh; its quads are split along
    /// their shorter diagonal), vertices in world units, triangles counter-clockwise seen from
    /// outside: the convention [`LevelSetGrid::from_mesh`] reads, so grid → mesh → grid round
    /// trips. For a closed level set the mesh is closed (every edge shared by two triangles
    /// of opposite orientation) and [`TriangleMesh::volume`] is the enclosed volume.
    ///
    /// The vertices are welded as in every [`TriangleMesh`], and the triangles that this
    /// collapses are dropped: where a face lies on a voxel plane its voxels hold values
    /// within float noise of zero, and volumeToMesh places points of neighbouring cells
    /// within noise of each other (a cylinder's caps: 208 of 14,296). Without that, STL,
    /// which stores positions only, would read back with those edges shared by more than two
    /// triangles.
    ///
    /// # Errors
    ///
    /// [`Error::InvalidParameter`] for an adaptivity outside [0, 1], a non-finite isovalue or
    /// one outside the band (|isovalue| ≥ background), an empty grid or one without a surface
    /// at that level; [`Error::OpenVdb`] (`ValueError`) when the grid holds NaN or infinite
    /// values (a damaged .vdb), or when OpenVDB throws (out of memory).
    pub fn to_mesh(&self, settings: &MeshSettings) -> Result<TriangleMesh> {
        let MeshSettings {
            adaptivity,
            isovalue,
        } = *settings;
        if !(0.0..=1.0).contains(&adaptivity) {
            return Err(Error::param(
                "adaptivity",
                format!("must be in [0, 1], got {adaptivity}"),
            ));
        }
        let bg = f64::from(self.background());
        if !(isovalue.is_finite() && isovalue.abs() < bg) {
            return Err(Error::param(
                "isovalue",
                format!("must be finite and within the band (|isovalue| < {bg}), got {isovalue}"),
            ));
        }
        if self.active_voxel_count() == 0 {
            return Err(Error::param(
                "grid",
                "the grid is empty (no active voxels): it has no surface to mesh",
            ));
        }
        let (vertices, triangles) = self.inner.surface_mesh(isovalue, adaptivity)?;
        if triangles.is_empty() {
            return Err(Error::param(
                "grid",
                format!(
                    "the grid has no surface at level {isovalue}: no values of its band cross it"
                ),
            ));
        }
        TriangleMesh::welded_surface(vertices, triangles)
    }
}
