//! The oriented walk: modified marching squares after Inui et al. (2020).

use std::collections::VecDeque;

use glam::DVec2;

use crate::cases::{is_saddle, EXIT_JOINED, EXIT_SEPARATED, NONE};
use crate::hash::{pack, FxHashSet};
use crate::{ContourError, Ring, ScalarField};

/// Default [`TraceOptions::min_area`], in lattice cells².
pub const DEFAULT_MIN_AREA: f64 = 1e-9;

/// Crossings are kept at least this far (in lattice cells) from both ends of their edge.
///
/// A sample exactly at the level counts as outside, so the linear crossing on an edge from an
/// inside sample to it lies exactly on that lattice point, and several edges — belonging to
/// one ring or to two — would meet there. Nudging each crossing along its own edge keeps the
/// topology of the symbolic rule "zero is slightly positive" and makes every ring simple and
/// disjoint from the others, at a cost of 1e-9 cell in position.
pub const EDGE_MARGIN: f64 = 1e-9;

/// Consecutive ring points closer than this (lattice cells) are merged. With
/// [`EDGE_MARGIN`] this only happens where coordinates are so large that f64 rounding makes
/// two crossings coincide.
pub const MERGE_DISTANCE: f64 = 1e-12;

/// What to trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceOptions {
    /// The iso level; must lie inside the field's [`band`](ScalarField::band).
    pub level: f64,
    /// Rings with |area| below this (lattice cells²) are dropped and counted in
    /// [`Contours::dropped_specks`].
    pub min_area: f64,
}

impl Default for TraceOptions {
    fn default() -> Self {
        Self {
            level: 0.0,
            min_area: DEFAULT_MIN_AREA,
        }
    }
}

impl TraceOptions {
    /// Options for `level` with the default `min_area`.
    pub fn at_level(level: f64) -> Self {
        Self {
            level,
            ..Self::default()
        }
    }
}

/// The result of [`trace`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Contours {
    /// The rings, in the order their first crossings were found (see [`trace`]).
    pub rings: Vec<Ring>,
    /// Rings dropped for having |area| < `min_area` or fewer than 3 distinct points.
    pub dropped_specks: usize,
}

/// Traces the closed contours of `field` at `opts.level`, in lattice index space.
///
/// * Sign: a sample `< level` is material (inside); a sample `>= level` is outside — **exact
///   zeros (value == level) count as outside**. NaN samples count as outside.
/// * Winding: material lies on the right of the direction of travel, so with u right and
///   v up outer boundaries are clockwise (negative shoelace area) and holes counter-clockwise.
/// * Points lie on cell edges at the linear crossing `t = (level - a) / (b - a)` (f64),
///   kept [`EDGE_MARGIN`] away from lattice points; consecutive points within
///   [`MERGE_DISTANCE`] are merged; the first point is not repeated.
/// * Saddle cells are resolved by the bilinear centre value (asymptotic decider), the same
///   from either side, so rings never cross or touch.
/// * Rings close at the field's border (outside the domain the field reads as outside).
/// * Deterministic: candidate cells are scanned in the field's order; the first unvisited
///   crossing entering a cell starts a ring, which begins at that crossing. Second segments of
///   saddle cells met on the way are queued and traced right after the ring.
///
/// Work is proportional to the number of candidate cells plus the contour length.
///
/// # Errors
/// [`ContourError::NonFiniteLevel`], [`ContourError::InvalidMinArea`],
/// [`ContourError::InvalidBand`], [`ContourError::LevelOutsideBand`] for bad requests;
/// [`ContourError::InconsistentField`] if the field's values change while tracing.
pub fn trace(
    field: &(impl ScalarField + ?Sized),
    opts: &TraceOptions,
) -> Result<Contours, ContourError> {
    let level = opts.level;
    if !level.is_finite() {
        return Err(ContourError::NonFiniteLevel);
    }
    if opts.min_area.is_nan() || opts.min_area < 0.0 {
        return Err(ContourError::InvalidMinArea(opts.min_area));
    }
    if let Some((lo, hi)) = field.band() {
        if lo.is_nan() || hi.is_nan() || lo >= hi {
            return Err(ContourError::InvalidBand { lo, hi });
        }
        if level <= lo || level >= hi {
            return Err(ContourError::LevelOutsideBand { level, lo, hi });
        }
    }
    let per_set = field.crossing_estimate() / 2;
    let mut tracer = Tracer {
        field,
        level,
        min_area: opts.min_area,
        horizontal: FxHashSet::with_capacity_and_hasher(per_set, Default::default()),
        vertical: FxHashSet::with_capacity_and_hasher(per_set, Default::default()),
        queue: VecDeque::new(),
        out: Contours::default(),
    };
    let mut result = Ok(());
    field.for_each_candidate_cell_at(level, &mut |i, j| {
        if result.is_ok() {
            result = tracer.scan_cell(i, j);
        }
    });
    result.map(|()| tracer.out)
}

/// A crossing a walk enters a cell through: cell `(i, j)` and its edge `0..4`.
#[derive(Clone, Copy)]
struct Entry {
    i: i32,
    j: i32,
    edge: u8,
}

/// Lattice edge holding a crossing: `(vertical, i, j)` for the edge from `(i, j)` to
/// `(i+1, j)` (horizontal) or `(i, j+1)` (vertical).
type EdgeKey = (bool, i32, i32);

#[inline]
fn edge_key(i: i32, j: i32, edge: u8) -> EdgeKey {
    match edge {
        0 => (false, i, j),
        1 => (true, i + 1, j),
        2 => (false, i, j + 1),
        _ => (true, i, j),
    }
}

struct Tracer<'a, F: ?Sized> {
    field: &'a F,
    level: f64,
    min_area: f64,
    /// Visited crossings on horizontal / vertical edges (per crossing, not per cell: a ring
    /// may pass a saddle cell twice).
    horizontal: FxHashSet<u64>,
    vertical: FxHashSet<u64>,
    queue: VecDeque<Entry>,
    out: Contours,
}

impl<F: ScalarField + ?Sized> Tracer<'_, F> {
    #[inline]
    fn case(&self, v: &[f64; 4]) -> usize {
        v.iter()
            .enumerate()
            .fold(0, |c, (k, &x)| c | (usize::from(x < self.level) << k))
    }

    #[inline]
    fn is_visited(&self, (vertical, i, j): EdgeKey) -> bool {
        let set = if vertical {
            &self.vertical
        } else {
            &self.horizontal
        };
        set.contains(&pack(i, j))
    }

    /// Marks a crossing visited; false if it already was.
    #[inline]
    fn visit(&mut self, (vertical, i, j): EdgeKey) -> bool {
        let set = if vertical {
            &mut self.vertical
        } else {
            &mut self.horizontal
        };
        set.insert(pack(i, j))
    }

    /// Bilinear centre value relative to the level (asymptotic decider) is inside.
    fn centre_inside(&self, v: &[f64; 4]) -> bool {
        let [a, b, d, c] = v.map(|x| x - self.level);
        let den = a + d - b - c;
        let centre = (a * d - b * c) / den;
        let centre = if den != 0.0 && centre.is_finite() {
            centre
        } else {
            0.25 * (a + b + c + d)
        };
        centre < 0.0
    }

    /// Crossing on edge `edge` of cell `(i, j)`, computed along the lattice edge's own
    /// direction so both neighbouring cells would get the same bits.
    #[inline]
    fn crossing(&self, i: i32, j: i32, v: &[f64; 4], edge: u8) -> DVec2 {
        let t = |a: f64, b: f64| {
            let t = (self.level - a) / (b - a);
            // A NaN sample (or -inf) gives NaN: put it at the margin rather than nowhere.
            if t.is_nan() {
                EDGE_MARGIN
            } else {
                t.clamp(EDGE_MARGIN, 1.0 - EDGE_MARGIN)
            }
        };
        let (x, y) = (f64::from(i), f64::from(j));
        match edge {
            0 => DVec2::new(x + t(v[0], v[1]), y),
            1 => DVec2::new(x + 1.0, y + t(v[1], v[2])),
            2 => DVec2::new(x + t(v[3], v[2]), y + 1.0),
            _ => DVec2::new(x, y + t(v[0], v[3])),
        }
    }

    fn scan_cell(&mut self, i: i32, j: i32) -> Result<(), ContourError> {
        let v = self.field.cell_corners(i, j);
        let case = self.case(&v);
        if case == 0 || case == 15 {
            return Ok(());
        }
        for edge in 0..4u8 {
            if EXIT_SEPARATED[case][edge as usize] != NONE && !self.is_visited(edge_key(i, j, edge))
            {
                self.walk(Entry { i, j, edge }, v)?;
                while let Some(e) = self.queue.pop_front() {
                    if !self.is_visited(edge_key(e.i, e.j, e.edge)) {
                        let v = self.field.cell_corners(e.i, e.j);
                        self.walk(e, v)?;
                    }
                }
            }
        }
        Ok(())
    }

    /// Follows one ring from `start` (an unvisited entry crossing) until it returns there.
    fn walk(&mut self, start: Entry, mut v: [f64; 4]) -> Result<(), ContourError> {
        let start_key = edge_key(start.i, start.j, start.edge);
        self.visit(start_key);
        let mut points = vec![self.crossing(start.i, start.j, &v, start.edge)];
        let Entry {
            mut i,
            mut j,
            mut edge,
        } = start;
        loop {
            let case = self.case(&v);
            let exit = if is_saddle(case) {
                let other = (edge + 2) % 4;
                if !self.is_visited(edge_key(i, j, other)) {
                    self.queue.push_back(Entry { i, j, edge: other });
                }
                let table = if self.centre_inside(&v) {
                    &EXIT_JOINED
                } else {
                    &EXIT_SEPARATED
                };
                table[case][edge as usize]
            } else {
                EXIT_SEPARATED[case][edge as usize]
            };
            if exit == NONE {
                return Err(ContourError::InconsistentField { i, j });
            }
            let key = edge_key(i, j, exit);
            if key == start_key {
                break;
            }
            if !self.visit(key) {
                return Err(ContourError::InconsistentField { i: key.1, j: key.2 });
            }
            let p = self.crossing(i, j, &v, exit);
            // Coincident with the previous point only through rounding at huge coordinates.
            if !points
                .last()
                .is_some_and(|q| q.distance_squared(p) < MERGE_DISTANCE * MERGE_DISTANCE)
            {
                points.push(p);
            }
            match exit {
                0 => j -= 1,
                1 => i += 1,
                2 => j += 1,
                _ => i -= 1,
            }
            edge = (exit + 2) % 4;
            v = self.field.cell_corners(i, j);
        }
        self.finish(points);
        Ok(())
    }

    fn finish(&mut self, mut points: Vec<DVec2>) {
        while points.len() > 1
            && points[0].distance_squared(points[points.len() - 1])
                < MERGE_DISTANCE * MERGE_DISTANCE
        {
            points.pop();
        }
        let ring = Ring::new(points);
        if ring.len() < 3 || ring.signed_area().abs() < self.min_area {
            self.out.dropped_specks += 1;
        } else {
            self.out.rings.push(ring);
        }
    }
}
