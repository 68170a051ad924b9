//! The oriented 16-case marching-squares table.
//!
//! Cell corners are numbered counter-clockwise from the lower left (0 = `(i, j)`,
//! 1 = `(i+1, j)`, 2 = `(i+1, j+1)`, 3 = `(i, j+1)`); edge `k` joins corner `k` to corner
//! `k + 1` (0 bottom, 1 right, 2 top, 3 left). The case index has bit `k` set when corner `k`
//! is inside (value < level).
//!
//! Walking the cell boundary counter-clockwise, an edge going outside → inside is where a
//! segment enters, inside → outside where it leaves: then material is on the right of every
//! segment, so outer boundaries run clockwise.

/// No segment enters through this edge.
pub(crate) const NONE: u8 = u8::MAX;

/// Builds `exit[case][entry]`. Saddles (cases 5 and 10) have two entries; `joined` says the
/// bilinear centre is inside (the two inside corners connect through the middle), in which
/// case each segment cuts off an outside corner and turns clockwise to the previous edge;
/// otherwise each cuts off an inside corner and turns to the next edge.
const fn build(joined: bool) -> [[u8; 4]; 16] {
    let mut table = [[NONE; 4]; 16];
    let mut case = 0;
    while case < 16 {
        let mut entry = 0;
        while entry < 4 {
            let from_in = (case >> entry) & 1 == 1;
            let to_in = (case >> ((entry + 1) % 4)) & 1 == 1;
            if !from_in && to_in {
                table[case][entry] = if case == 5 || case == 10 {
                    if joined {
                        ((entry + 3) % 4) as u8
                    } else {
                        ((entry + 1) % 4) as u8
                    }
                } else {
                    // The one edge going inside → outside.
                    let mut exit = 0;
                    while exit < 4 {
                        let a = (case >> exit) & 1 == 1;
                        let b = (case >> ((exit + 1) % 4)) & 1 == 1;
                        if a && !b {
                            break;
                        }
                        exit += 1;
                    }
                    exit as u8
                };
            }
            entry += 1;
        }
        case += 1;
    }
    table
}

/// Exit edge per (case, entry edge), saddles resolved as separated inside corners.
pub(crate) static EXIT_SEPARATED: [[u8; 4]; 16] = build(false);
/// Exit edge per (case, entry edge), saddles resolved as joined inside corners.
pub(crate) static EXIT_JOINED: [[u8; 4]; 16] = build(true);

/// Whether `case` is a saddle (two diagonally opposite corners inside).
#[inline]
pub(crate) fn is_saddle(case: usize) -> bool {
    case == 5 || case == 10
}

#[cfg(test)]
mod tests {
    use super::*;

    const CORNER: [(f64, f64); 4] = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];

    fn midpoint(edge: u8) -> (f64, f64) {
        let a = CORNER[edge as usize];
        let b = CORNER[(edge as usize + 1) % 4];
        ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0)
    }

    /// > 0 when `p` is left of the directed segment `a -> b`.
    fn side(a: (f64, f64), b: (f64, f64), p: (f64, f64)) -> f64 {
        (b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)
    }

    #[test]
    fn material_is_on_the_right() {
        for table in [&EXIT_SEPARATED, &EXIT_JOINED] {
            for (case, row) in table.iter().enumerate() {
                let entries: Vec<u8> = (0..4u8).filter(|&e| row[e as usize] != NONE).collect();
                let expect = match case {
                    0 | 15 => 0,
                    5 | 10 => 2,
                    _ => 1,
                };
                assert_eq!(entries.len(), expect, "case {case}");
                for e in entries {
                    let x = row[e as usize];
                    let (a, b) = (midpoint(e), midpoint(x));
                    // The corner cut off lies between entry and exit; its side tells the rule.
                    for (k, &c) in CORNER.iter().enumerate() {
                        let inside = (case >> k) & 1 == 1;
                        let s = side(a, b, c);
                        if s.abs() > 1e-12 && !is_saddle(case) {
                            assert_eq!(inside, s < 0.0, "case {case} entry {e} corner {k}");
                        }
                    }
                    if is_saddle(case) {
                        let cut = if (x + 1) % 4 == e { e } else { (e + 1) % 4 } as usize;
                        let inside = (case >> cut) & 1 == 1;
                        assert_eq!(
                            inside,
                            side(a, b, CORNER[cut]) < 0.0,
                            "saddle {case} entry {e}"
                        );
                    }
                }
            }
        }
    }
}
