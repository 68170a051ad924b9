//! [`ExactDistance`]: unsigned distances to a mesh's triangles through a bounding volume
//! hierarchy (parry), for the places where a grid's values are not exact enough.

use glam::DVec3;
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::TriMesh;

use crate::{Error, Result, TriangleMesh};

/// Exact unsigned distances to a mesh, world units.
pub struct ExactDistance {
    mesh: TriMesh,
}

impl std::fmt::Debug for ExactDistance {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExactDistance")
            .field("triangles", &self.mesh.indices().len())
            .finish()
    }
}

impl ExactDistance {
    /// Builds the hierarchy over the mesh's triangles.
    ///
    /// # Errors
    /// [`Error::InvalidMesh`] when the mesh has no triangles.
    pub fn new(mesh: &TriangleMesh) -> Result<Self> {
        let vertices = mesh
            .vertices()
            .iter()
            .map(|v| Vector::new(f64::from(v.x), f64::from(v.y), f64::from(v.z)))
            .collect();
        let mesh =
            TriMesh::new(vertices, mesh.triangles().to_vec()).map_err(|e| Error::InvalidMesh {
                file: None,
                reason: format!("no distance hierarchy: {e}"),
            })?;
        Ok(Self { mesh })
    }

    /// The distance from `p` to the nearest triangle, world units.
    pub fn distance(&self, p: DVec3) -> f64 {
        self.mesh
            .distance_to_local_point(Vector::new(p.x, p.y, p.z), false)
    }

    /// The distance from `p` to the nearest triangle if it is at most `max`, world units. A
    /// bound on the answer lets the search skip the parts of the mesh beyond it from the start.
    pub fn distance_within(&self, p: DVec3, max: f64) -> Option<f64> {
        let q = Vector::new(p.x, p.y, p.z);
        self.mesh
            .project_local_point_with_max_dist(q, false, max)
            .map(|proj| (proj.point - q).length())
    }
}
