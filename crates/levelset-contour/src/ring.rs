//! Closed rings of points and their axis-aligned bounding boxes.

use glam::DVec2;

/// Axis-aligned bounding box.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BBox {
    /// Lower-left corner.
    pub min: DVec2,
    /// Upper-right corner.
    pub max: DVec2,
}

impl BBox {
    /// The empty box (min = +∞, max = −∞): the identity of [`union`](Self::union).
    pub const EMPTY: BBox = BBox {
        min: DVec2::INFINITY,
        max: DVec2::NEG_INFINITY,
    };

    /// Smallest box holding all `points` ([`EMPTY`](Self::EMPTY) for none).
    pub fn of(points: &[DVec2]) -> BBox {
        points.iter().fold(BBox::EMPTY, |b, &p| BBox {
            min: b.min.min(p),
            max: b.max.max(p),
        })
    }

    /// Smallest box holding both.
    pub fn union(self, other: BBox) -> BBox {
        BBox {
            min: self.min.min(other.min),
            max: self.max.max(other.max),
        }
    }

    /// Whether `p` lies in the closed box.
    pub fn contains_point(&self, p: DVec2) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Whether `other` lies in the closed box.
    pub fn contains_box(&self, other: &BBox) -> bool {
        other.min.cmpge(self.min).all() && other.max.cmple(self.max).all()
    }

    /// Whether the closed boxes share a point.
    pub fn intersects(&self, other: &BBox) -> bool {
        self.min.cmple(other.max).all() && other.min.cmple(self.max).all()
    }
}

/// A closed ring: the last point joins the first, which is not repeated.
///
/// Rings from [`trace`](crate::trace) have at least 3 points, no zero-length edges, and are
/// simple; in the lattice frame (u right, v up) outer boundaries run clockwise (negative
/// [`signed_area`](Self::signed_area)) and holes counter-clockwise: material on the right.
#[derive(Debug, Clone, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Ring {
    /// The vertices in order.
    pub points: Vec<DVec2>,
}

impl Ring {
    /// Wraps `points` (closing edge implicit, first point not repeated).
    pub fn new(points: Vec<DVec2>) -> Self {
        Self { points }
    }

    /// Number of vertices.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Whether the ring has no vertices.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// The edges `(p[k], p[k+1])`, the closing edge last.
    pub fn edges(&self) -> impl Iterator<Item = (DVec2, DVec2)> + '_ {
        let n = self.points.len();
        (0..n).map(move |k| (self.points[k], self.points[(k + 1) % n]))
    }

    /// Shoelace area: positive for counter-clockwise, negative for clockwise.
    pub fn signed_area(&self) -> f64 {
        let Some(&o) = self.points.first() else {
            return 0.0;
        };
        // Relative to the first point: less cancellation far from the origin.
        0.5 * self
            .edges()
            .map(|(a, b)| (a - o).perp_dot(b - o))
            .sum::<f64>()
    }

    /// Whether the ring runs clockwise (negative signed area): an outer boundary.
    pub fn is_clockwise(&self) -> bool {
        self.signed_area() < 0.0
    }

    /// Total edge length, closing edge included.
    pub fn perimeter(&self) -> f64 {
        self.edges().map(|(a, b)| a.distance(b)).sum()
    }

    /// Bounding box of the vertices.
    pub fn bbox(&self) -> BBox {
        BBox::of(&self.points)
    }

    /// Even-odd point-in-ring test (points exactly on an edge may go either way).
    pub fn contains(&self, p: DVec2) -> bool {
        let mut inside = false;
        for (a, b) in self.edges() {
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }

    /// Reverses the direction of travel in place.
    pub fn reverse(&mut self) {
        self.points.reverse();
    }

    /// The same ring travelled the other way.
    pub fn reversed(&self) -> Ring {
        let mut r = self.clone();
        r.reverse();
        r
    }

    /// Maps every vertex, e.g. index → world with `|p| origin + p * h`. A mirroring map
    /// flips the winding.
    pub fn map(&self, f: impl FnMut(DVec2) -> DVec2) -> Ring {
        Ring::new(self.points.iter().copied().map(f).collect())
    }

    /// The vertices in order (the closing edge implicit).
    pub fn iter(&self) -> std::iter::Copied<std::slice::Iter<'_, DVec2>> {
        self.points.iter().copied()
    }
}

impl<'a> IntoIterator for &'a Ring {
    type Item = DVec2;
    type IntoIter = std::iter::Copied<std::slice::Iter<'a, DVec2>>;

    fn into_iter(self) -> Self::IntoIter {
        self.iter()
    }
}

impl IntoIterator for Ring {
    type Item = DVec2;
    type IntoIter = std::vec::IntoIter<DVec2>;

    fn into_iter(self) -> Self::IntoIter {
        self.points.into_iter()
    }
}

/// A one-line summary: vertex count, winding, signed area and perimeter (section units).
impl std::fmt::Display for Ring {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let winding = if self.is_clockwise() {
            "clockwise"
        } else {
            "counter-clockwise"
        };
        write!(
            f,
            "ring of {} points, {winding}, area {}, perimeter {}",
            self.len(),
            self.signed_area(),
            self.perimeter()
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn square() -> Ring {
        Ring::new(vec![
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, 2.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(2.0, 0.0),
        ])
    }

    #[test]
    fn iterates_and_displays() {
        let r = square();
        assert_eq!(r.iter().collect::<Vec<_>>(), r.points);
        assert_eq!((&r).into_iter().count(), 4);
        let sum: DVec2 = r.clone().into_iter().sum();
        assert_eq!(sum, DVec2::new(4.0, 4.0));
        assert_eq!(
            r.to_string(),
            "ring of 4 points, clockwise, area -4, perimeter 8"
        );
    }

    #[test]
    fn measures() {
        let r = square();
        assert_eq!(r.signed_area(), -4.0);
        assert!(r.is_clockwise());
        assert!(!r.reversed().is_clockwise());
        assert_eq!(r.perimeter(), 8.0);
        assert_eq!(r.bbox().max, DVec2::new(2.0, 2.0));
        assert!(r.contains(DVec2::new(1.0, 1.0)));
        assert!(!r.contains(DVec2::new(3.0, 1.0)));
        let w = r.map(|p| DVec2::new(10.0, 0.0) + p * 0.5);
        assert_eq!(w.signed_area(), -1.0);
        assert_eq!(w.points[1], DVec2::new(10.0, 1.0));
    }

    #[test]
    fn boxes() {
        let a = square().bbox();
        let b = BBox::of(&[DVec2::new(1.0, 1.0), DVec2::new(3.0, 3.0)]);
        assert!(a.intersects(&b));
        assert!(!a.contains_box(&b));
        assert!(a.union(b).contains_box(&b));
        assert!(BBox::EMPTY.union(a) == a);
    }
}
