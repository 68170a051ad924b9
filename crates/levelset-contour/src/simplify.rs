//! Ramer–Douglas–Peucker simplification that keeps rings simple, disjoint and nested as before.

use glam::DVec2;

use crate::ring::{BBox, Ring};

/// Simplifies every ring with Ramer–Douglas–Peucker at tolerance `tol` (the rings' units),
/// keeping each ring closed, simple, with at least 3 points and its winding, never touching
/// another ring, and each ring inside exactly the rings it was inside before.
///
/// Input rings are assumed simple and pairwise disjoint (as [`trace`](crate::trace) makes
/// them). Where a simplified edge breaks a rule, the farthest dropped point of that edge's
/// span is put back and the check repeats; in the worst case a ring comes back unchanged.
/// Output vertices are a subset of the input vertices, in order. `tol <= 0` or NaN returns
/// the rings unchanged.
pub fn simplify_rings(rings: &[Ring], tol: f64) -> Vec<Ring> {
    if tol.is_nan() || tol <= 0.0 {
        return rings.to_vec();
    }
    let mut keep: Vec<Vec<bool>> = rings.iter().map(|r| rdp_ring(&r.points, tol)).collect();
    let original_boxes: Vec<BBox> = rings.iter().map(Ring::bbox).collect();
    loop {
        let spans: Vec<Vec<usize>> = keep.iter().map(|k| kept_indices(k)).collect();
        let simplified: Vec<Ring> = rings
            .iter()
            .zip(&spans)
            .map(|(r, s)| Ring::new(s.iter().map(|&k| r.points[k]).collect()))
            .collect();
        // bad[r] = spans (by position in spans[r]) to refine.
        let mut bad: Vec<Vec<usize>> = vec![Vec::new(); rings.len()];
        for (r, ring) in simplified.iter().enumerate() {
            let orig = rings[r].signed_area();
            let now = ring.signed_area();
            if ring.len() < 3 || now == 0.0 || (now < 0.0) != (orig < 0.0) {
                bad[r].extend(0..ring.len());
            }
        }
        mark_intersections(&simplified, &mut bad);
        if bad.iter().all(Vec::is_empty) {
            mark_nesting_changes(rings, &simplified, &original_boxes, &mut bad);
        }
        if bad.iter().all(Vec::is_empty) {
            return simplified;
        }
        let mut changed = false;
        for (r, spans_bad) in bad.iter().enumerate() {
            for &s in spans_bad {
                changed |= refine_span(&rings[r].points, &spans[r], s, &mut keep[r]);
            }
        }
        if !changed {
            // Nothing left to put back: the input itself breaks the rules.
            return simplified;
        }
    }
}

fn kept_indices(keep: &[bool]) -> Vec<usize> {
    keep.iter()
        .enumerate()
        .filter_map(|(k, &b)| b.then_some(k))
        .collect()
}

fn segment_distance(p: DVec2, a: DVec2, b: DVec2) -> f64 {
    let ab = b - a;
    let len2 = ab.length_squared();
    let t = if len2 > 0.0 {
        ((p - a).dot(ab) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    p.distance(a + ab * t)
}

/// Index (mod n) of the point farthest from the chord of span `a..b` (`b` may exceed n).
fn farthest(points: &[DVec2], a: usize, b: usize) -> Option<(usize, f64)> {
    let n = points.len();
    let (pa, pb) = (points[a % n], points[b % n]);
    (a + 1..b)
        .map(|k| (k % n, segment_distance(points[k % n], pa, pb)))
        .fold(None, |best, (k, d)| match best {
            Some((_, bd)) if bd >= d => best,
            _ => Some((k, d)),
        })
}

/// RDP on a closed ring: split at point 0 and the point farthest from it.
fn rdp_ring(points: &[DVec2], tol: f64) -> Vec<bool> {
    let n = points.len();
    let mut keep = vec![true; n];
    if n <= 3 {
        return keep;
    }
    keep.iter_mut().for_each(|k| *k = false);
    let m = (1..n)
        .max_by(|&a, &b| {
            points[a]
                .distance_squared(points[0])
                .total_cmp(&points[b].distance_squared(points[0]))
        })
        .unwrap_or(1);
    keep[0] = true;
    keep[m] = true;
    let mut stack = vec![(0, m), (m, n)];
    while let Some((a, b)) = stack.pop() {
        if let Some((k, d)) = farthest(points, a, b) {
            if d > tol {
                keep[k] = true;
                stack.push((a, k));
                stack.push((k, b));
            }
        }
    }
    keep
}

/// Puts back the farthest dropped point of span `s`; false if the span has none.
fn refine_span(points: &[DVec2], kept: &[usize], s: usize, keep: &mut [bool]) -> bool {
    let n = points.len();
    let a = kept[s];
    let b = if s + 1 < kept.len() {
        kept[s + 1]
    } else {
        kept[0] + n
    };
    match farthest(points, a, b) {
        Some((k, _)) if !keep[k] => {
            keep[k] = true;
            true
        }
        _ => false,
    }
}

#[inline]
fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

/// `p`, known collinear with `a b`, lies on the closed segment.
#[inline]
fn within(a: DVec2, b: DVec2, p: DVec2) -> bool {
    p.cmpge(a.min(b)).all() && p.cmple(a.max(b)).all()
}

/// Closed segments `a b` and `c d` share at least one point.
fn segments_touch(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let (d1, d2) = (orient(c, d, a), orient(c, d, b));
    let (d3, d4) = (orient(a, b, c), orient(a, b, d));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return true;
    }
    (d1 == 0.0 && within(c, d, a))
        || (d2 == 0.0 && within(c, d, b))
        || (d3 == 0.0 && within(a, b, c))
        || (d4 == 0.0 && within(a, b, d))
}

/// Marks the spans of every illegal contact between simplified edges: any contact between
/// edges of different rings or non-adjacent edges of one ring, and adjacent edges that fold
/// back over each other. A uniform grid over the edges' boxes limits the pairs tested.
fn mark_intersections(rings: &[Ring], bad: &mut [Vec<usize>]) {
    struct Seg {
        ring: usize,
        k: usize,
        a: DVec2,
        b: DVec2,
    }
    let segs: Vec<Seg> = rings
        .iter()
        .enumerate()
        .filter(|(_, r)| r.len() >= 2)
        .flat_map(|(ring, r)| {
            r.edges()
                .enumerate()
                .map(move |(k, (a, b))| Seg { ring, k, a, b })
        })
        .collect();
    if segs.is_empty() {
        return;
    }
    let all = segs
        .iter()
        .fold(BBox::EMPTY, |bb, s| bb.union(BBox::of(&[s.a, s.b])));
    let cells = ((segs.len() as f64).sqrt().ceil() as usize).clamp(1, 1024);
    let extent = (all.max - all.min).max(DVec2::splat(f64::MIN_POSITIVE));
    let size = extent / cells as f64;
    let cell_of = |p: DVec2| {
        let c = ((p - all.min) / size).floor();
        (
            (c.x.max(0.0) as usize).min(cells - 1),
            (c.y.max(0.0) as usize).min(cells - 1),
        )
    };
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); cells * cells];
    for (n, s) in segs.iter().enumerate() {
        let (x0, y0) = cell_of(s.a.min(s.b));
        let (x1, y1) = cell_of(s.a.max(s.b));
        for y in y0..=y1 {
            for x in x0..=x1 {
                grid[x + cells * y].push(n);
            }
        }
    }
    for bucket in &grid {
        for (u, &p) in bucket.iter().enumerate() {
            for &q in &bucket[u + 1..] {
                let (s, t) = (&segs[p], &segs[q]);
                let illegal = if s.ring == t.ring {
                    let m = rings[s.ring].len();
                    if (s.k + 1) % m == t.k {
                        folds(s.a, s.b, t.b)
                    } else if (t.k + 1) % m == s.k {
                        folds(t.a, t.b, s.b)
                    } else {
                        segments_touch(s.a, s.b, t.a, t.b)
                    }
                } else {
                    segments_touch(s.a, s.b, t.a, t.b)
                };
                if illegal {
                    bad[s.ring].push(s.k);
                    bad[t.ring].push(t.k);
                }
            }
        }
    }
    for b in bad.iter_mut() {
        b.sort_unstable();
        b.dedup();
    }
}

/// Consecutive edges `p q`, `q r` overlap beyond their shared point `q`.
fn folds(p: DVec2, q: DVec2, r: DVec2) -> bool {
    orient(p, q, r) == 0.0 && (p - q).dot(r - q) > 0.0
}

/// With no edges touching, a ring changed nesting iff one of its kept (original) vertices
/// changed sides of another ring. Marks every span of the ring that moved.
fn mark_nesting_changes(
    original: &[Ring],
    simplified: &[Ring],
    boxes: &[BBox],
    bad: &mut [Vec<usize>],
) {
    for (a, ra) in simplified.iter().enumerate() {
        let Some(&probe) = ra.points.first() else {
            continue;
        };
        for (b, rb) in simplified.iter().enumerate() {
            if a != b
                && boxes[a].intersects(&boxes[b])
                && rb.contains(probe) != original[b].contains(probe)
            {
                bad[b] = (0..rb.len()).collect();
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn circle(n: usize, r: f64, c: DVec2) -> Ring {
        Ring::new(
            (0..n)
                .map(|k| {
                    let a = -(k as f64) / n as f64 * std::f64::consts::TAU;
                    c + r * DVec2::new(a.cos(), a.sin())
                })
                .collect(),
        )
    }

    #[test]
    fn reduces_a_circle() {
        let r = circle(400, 10.0, DVec2::ZERO);
        let s = &simplify_rings(std::slice::from_ref(&r), 0.1)[0];
        assert!(s.len() < 60 && s.len() >= 8, "{}", s.len());
        assert!(s.is_clockwise());
        assert!((s.signed_area() - r.signed_area()).abs() < 0.02 * r.signed_area().abs());
    }

    #[test]
    fn huge_tolerance_keeps_a_triangle_and_nesting() {
        let outer = circle(50, 10.0, DVec2::ZERO);
        let hole = circle(50, 9.0, DVec2::ZERO).reversed();
        let out = simplify_rings(&[outer, hole.clone()], 100.0);
        assert!(out.iter().all(|r| r.len() >= 3));
        assert!(out[0].is_clockwise() && !out[1].is_clockwise());
        assert!(out[0].contains(out[1].points[0]));
        assert_eq!(simplify_rings(std::slice::from_ref(&hole), 0.0)[0], hole);
    }

    #[test]
    fn touching_detection() {
        let p = |x, y| DVec2::new(x, y);
        assert!(segments_touch(p(0., 0.), p(2., 2.), p(0., 2.), p(2., 0.)));
        assert!(segments_touch(p(0., 0.), p(2., 0.), p(1., 0.), p(1., 5.)));
        assert!(segments_touch(p(0., 0.), p(2., 0.), p(1., 0.), p(3., 0.)));
        assert!(!segments_touch(p(0., 0.), p(2., 0.), p(3., 0.), p(4., 0.)));
        assert!(folds(p(0., 0.), p(2., 0.), p(1., 0.)));
        assert!(!folds(p(0., 0.), p(2., 0.), p(3., 0.)));
    }
}
