//! [`ExactDistance`]: unsigned distances to a mesh's triangles through a bounding volume
//! hierarchy (parry), for the places where a grid's values are not exact enough.

use std::cell::Cell;

use glam::DVec3;
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::{CompositeShapeRef, TriMesh};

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
        self.distance_within(p, f64::INFINITY)
            .expect("a mesh with triangles has a nearest one")
    }

    /// The distance from `p` to the nearest triangle if it is at most `max`, world units. A
    /// bound on the answer lets the search skip the parts of the mesh beyond it from the start.
    pub fn distance_within(&self, p: DVec3, max: f64) -> Option<f64> {
        let q = Vector::new(p.x, p.y, p.z);
        let n = self.mesh.indices().len() as u32;
        // Queries come in runs at nearby points (a drop's steps, a column of voxels): the
        // triangle nearest this thread's last query bounds the search from the start, which
        // prunes more of the hierarchy than any bound from the grid.
        let hint = NEAREST.get().min(n - 1);
        let near = self.mesh.triangle(hint).distance_to_local_point(q, false);
        if near > max {
            return self.search(q, max);
        }
        Some(self.search(q, near).unwrap_or(near))
    }

    /// The nearest triangle strictly closer than `max`, remembered for the next query.
    fn search(&self, q: Vector, max: f64) -> Option<f64> {
        let (id, proj) = CompositeShapeRef(&self.mesh).project_local_point(q, max, false)?;
        NEAREST.set(id);
        Some((proj.point - q).length())
    }
}

thread_local! {
    /// The triangle nearest this thread's last query (any triangle's distance bounds the next
    /// one's, so a hint from another mesh is only less useful, never wrong).
    static NEAREST: Cell<u32> = const { Cell::new(0) };
}
