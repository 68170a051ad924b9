//! An independent check of a layer's rings: closed, simple, not crossing each other, wound by
//! nesting parity (outer clockwise, holes counter-clockwise). Segments are bucketed by voxel
//! cell (every segment the tracer emits lies inside one cell), so the check is linear.

use std::collections::HashMap;

use levelset_grid::{Contour, DVec2};

fn orient(a: DVec2, b: DVec2, c: DVec2) -> f64 {
    (b - a).perp_dot(c - a)
}

fn on_segment(a: DVec2, b: DVec2, p: DVec2) -> bool {
    p.x >= a.x.min(b.x) && p.x <= a.x.max(b.x) && p.y >= a.y.min(b.y) && p.y <= a.y.max(b.y)
}

/// Whether segments ab and cd share any point.
fn segments_meet(a: DVec2, b: DVec2, c: DVec2, d: DVec2) -> bool {
    let (d1, d2, d3, d4) = (
        orient(c, d, a),
        orient(c, d, b),
        orient(a, b, c),
        orient(a, b, d),
    );
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_segment(c, d, a))
        || (d2 == 0.0 && on_segment(c, d, b))
        || (d3 == 0.0 && on_segment(a, b, c))
        || (d4 == 0.0 && on_segment(a, b, d))
}

fn contains(ring: &Contour, p: DVec2) -> bool {
    let mut inside = false;
    let n = ring.points.len();
    for i in 0..n {
        let (a, b) = (ring.points[i], ring.points[(i + 1) % n]);
        if (a.y > p.y) != (b.y > p.y) && p.x < a.x + (p.y - a.y) / (b.y - a.y) * (b.x - a.x) {
            inside = !inside;
        }
    }
    inside
}

/// Checks one layer's rings; `h` is the voxel size (the bucket size). Returns the problem.
pub fn check_layer(rings: &[Contour], h: f64) -> Result<(), String> {
    let mut buckets: HashMap<(i64, i64), Vec<(usize, usize)>> = HashMap::new();
    for (r, ring) in rings.iter().enumerate() {
        let n = ring.points.len();
        if n < 3 {
            return Err(format!("ring {r} has {n} points"));
        }
        if ring.signed_area().abs() <= 0.0 {
            return Err(format!("ring {r} has zero area"));
        }
        for i in 0..n {
            let (a, b) = (ring.points[i], ring.points[(i + 1) % n]);
            if !(a.is_finite() && b.is_finite()) || a == b {
                return Err(format!(
                    "ring {r} point {i}: zero-length or non-finite edge {a} {b}"
                ));
            }
            let m = (a + b) * 0.5 / h;
            buckets
                .entry((m.x.floor() as i64, m.y.floor() as i64))
                .or_default()
                .push((r, i));
        }
    }
    let seg = |(r, i): (usize, usize)| {
        let p = &rings[r].points;
        (p[i], p[(i + 1) % p.len()])
    };
    for (&(bx, by), list) in &buckets {
        for dx in -1..=1 {
            for dy in -1..=1 {
                let Some(other) = buckets.get(&(bx + dx, by + dy)) else {
                    continue;
                };
                for &s in list {
                    for &t in other {
                        if s >= t {
                            continue;
                        }
                        let n = rings[s.0].points.len();
                        let adjacent = s.0 == t.0 && ((s.1 + 1) % n == t.1 || (t.1 + 1) % n == s.1);
                        let ((a, b), (c, d)) = (seg(s), seg(t));
                        if adjacent {
                            // Consecutive edges meet only at their shared endpoint.
                            let shared = if (s.1 + 1) % n == t.1 { b } else { a };
                            let (p, q) = if (s.1 + 1) % n == t.1 { (a, d) } else { (c, b) };
                            if orient(p, shared, q) == 0.0 && (q - shared).dot(p - shared) > 0.0 {
                                return Err(format!("ring {} folds back at point {}", s.0, t.1));
                            }
                        } else if segments_meet(a, b, c, d) {
                            return Err(format!(
                                "ring {} edge {} meets ring {} edge {}",
                                s.0, s.1, t.0, t.1
                            ));
                        }
                    }
                }
            }
        }
    }
    // Winding by nesting parity.
    let boxes: Vec<_> = rings.iter().map(|r| r.bbox()).collect();
    for (r, ring) in rings.iter().enumerate() {
        let p = ring.points[0];
        let depth = rings
            .iter()
            .enumerate()
            .filter(|&(o, other)| o != r && boxes[o].contains_point(p) && contains(other, p))
            .count();
        if ring.is_clockwise() != (depth % 2 == 0) {
            return Err(format!(
                "ring {r} at nesting depth {depth} is wound the wrong way"
            ));
        }
    }
    Ok(())
}
