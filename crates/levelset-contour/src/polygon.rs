//! Polygons with holes, assembled from rings by containment.

use glam::DVec2;

use crate::ring::{BBox, Ring};
use crate::simplify::simplify_rings;

/// A polygon with holes in the tracer's winding: outer clockwise, holes counter-clockwise
/// (material on the right of travel). [`to_ccw_outer`](Self::to_ccw_outer) gives the GIS
/// convention.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Polygon {
    /// Outer boundary (clockwise).
    pub outer: Ring,
    /// Holes (counter-clockwise), each inside `outer`.
    pub holes: Vec<Ring>,
}

impl Polygon {
    /// Enclosed area: |outer| minus the holes' areas (positive).
    pub fn area(&self) -> f64 {
        self.outer.signed_area().abs()
            - self
                .holes
                .iter()
                .map(|h| h.signed_area().abs())
                .sum::<f64>()
    }

    /// Total boundary length, holes included.
    pub fn perimeter(&self) -> f64 {
        self.outer.perimeter() + self.holes.iter().map(Ring::perimeter).sum::<f64>()
    }

    /// Bounding box of the outer boundary.
    pub fn bbox(&self) -> BBox {
        self.outer.bbox()
    }

    /// Whether `p` is in the material: inside the outer boundary and in no hole.
    pub fn contains(&self, p: DVec2) -> bool {
        self.outer.contains(p) && !self.holes.iter().any(|h| h.contains(p))
    }

    /// The same polygon in GIS orientation: outer counter-clockwise, holes clockwise.
    pub fn to_ccw_outer(&self) -> Polygon {
        Polygon {
            outer: self.outer.reversed(),
            holes: self.holes.iter().map(Ring::reversed).collect(),
        }
    }

    /// Simplifies outer and holes together with [`simplify_rings`] (tolerance in the rings'
    /// units), so they stay simple, disjoint and keep their winding.
    pub fn simplify(&self, tol: f64) -> Polygon {
        let mut rings = Vec::with_capacity(1 + self.holes.len());
        rings.push(self.outer.clone());
        rings.extend(self.holes.iter().cloned());
        let mut out = simplify_rings(&rings, tol).into_iter();
        Polygon {
            outer: out.next().unwrap_or_default(),
            holes: out.collect(),
        }
    }

    /// The outer boundary, then the holes.
    pub fn rings(&self) -> impl Iterator<Item = &Ring> + '_ {
        std::iter::once(&self.outer).chain(&self.holes)
    }
}

/// A one-line summary: area, hole count, vertex count and perimeter (section units).
impl std::fmt::Display for Polygon {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let holes = self.holes.len();
        write!(
            f,
            "polygon of area {}, {holes} hole{}, {} points, perimeter {}",
            self.area(),
            if holes == 1 { "" } else { "s" },
            self.rings().map(Ring::len).sum::<usize>(),
            self.perimeter()
        )
    }
}

/// Groups disjoint, non-crossing rings (e.g. [`Contours::rings`](crate::Contours::rings)) into
/// polygons by containment: a ring nested inside an even number of rings is an outer
/// boundary, otherwise a hole of the smallest outer containing it. Rings are re-oriented if
/// needed (outer clockwise, holes counter-clockwise). Polygons come in the order of their
/// outer rings in the input, holes in input order. Rings with fewer than 3 points are ignored.
///
/// Containment is decided with one vertex per ring after a bounding-box prefilter, which is
/// exact for rings that do not touch.
pub fn assemble_polygons(rings: Vec<Ring>) -> Vec<Polygon> {
    let rings: Vec<Ring> = rings.into_iter().filter(|r| r.len() >= 3).collect();
    let area: Vec<f64> = rings.iter().map(|r| r.signed_area().abs()).collect();
    let bbox: Vec<BBox> = rings.iter().map(Ring::bbox).collect();
    // Larger rings first: a ring's container is then the last earlier ring holding it.
    let mut order: Vec<usize> = (0..rings.len()).collect();
    order.sort_by(|&a, &b| area[b].total_cmp(&area[a]).then(a.cmp(&b)));
    let mut parent = vec![None; rings.len()];
    let mut depth = vec![0usize; rings.len()];
    for (k, &r) in order.iter().enumerate() {
        let probe = rings[r].points[0];
        let container = order[..k]
            .iter()
            .rev()
            .copied()
            .find(|&c| bbox[c].contains_box(&bbox[r]) && rings[c].contains(probe));
        if let Some(c) = container {
            parent[r] = Some(c);
            depth[r] = depth[c] + 1;
        }
    }
    let mut slot = vec![usize::MAX; rings.len()];
    let mut polygons = Vec::new();
    for r in (0..rings.len()).filter(|&r| depth[r].is_multiple_of(2)) {
        slot[r] = polygons.len();
        polygons.push(Polygon::default());
    }
    for (r, mut ring) in rings.into_iter().enumerate() {
        let outer = depth[r].is_multiple_of(2);
        if ring.is_clockwise() != outer {
            ring.reverse();
        }
        if outer {
            polygons[slot[r]].outer = ring;
        } else if let Some(p) = parent[r] {
            polygons[slot[p]].holes.push(ring);
        }
    }
    polygons
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square(c: f64, half: f64, clockwise: bool) -> Ring {
        let mut r = Ring::new(vec![
            DVec2::new(c - half, c - half),
            DVec2::new(c + half, c - half),
            DVec2::new(c + half, c + half),
            DVec2::new(c - half, c + half),
        ]);
        if clockwise {
            r.reverse();
        }
        r
    }

    #[test]
    fn rings_and_display() {
        let p = Polygon {
            outer: square(0.0, 2.0, true),
            holes: vec![square(0.0, 1.0, false)],
        };
        assert_eq!(p.rings().count(), 2);
        assert_eq!(
            p.to_string(),
            "polygon of area 12, 1 hole, 8 points, perimeter 24"
        );
    }

    #[test]
    fn nesting_by_parity() {
        // Island in a hole of a big square, plus a separate square; windings deliberately wrong.
        let rings = vec![
            square(0.0, 1.0, false),
            square(0.0, 10.0, false),
            square(30.0, 2.0, true),
            square(0.0, 5.0, true),
        ];
        let polys = assemble_polygons(rings);
        assert_eq!(polys.len(), 3);
        assert_eq!(polys[0].outer.signed_area(), -4.0);
        assert!(polys[0].holes.is_empty());
        assert_eq!(polys[1].outer.signed_area(), -400.0);
        assert_eq!(polys[1].holes.len(), 1);
        assert_eq!(polys[1].holes[0].signed_area(), 100.0);
        assert_eq!(polys[1].area(), 300.0);
        assert_eq!(polys[1].perimeter(), 80.0 + 40.0);
        assert!(polys[1].contains(DVec2::new(7.0, 0.0)));
        assert!(!polys[1].contains(DVec2::new(3.0, 0.0)));
        assert!(polys[0].contains(DVec2::new(0.5, 0.0)));
        assert_eq!(polys[2].bbox().min, DVec2::new(28.0, 28.0));
        let gis = polys[1].to_ccw_outer();
        assert!(!gis.outer.is_clockwise() && gis.holes[0].is_clockwise());
        assert_eq!(gis.area(), 300.0);
    }
}
