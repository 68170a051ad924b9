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

/// Default [`TraceOptions::feature_angle_deg`]: a corner is placed where the normals at a
/// cell's two crossings turn by more than this, in degrees.
///
/// A circle of radius r cells turns by about 57°/r per cell, so curves of radius above 2
/// cells are traced as before; a 90° box corner or a 60° hexagon corner turns well past it.
pub const DEFAULT_FEATURE_ANGLE_DEG: f64 = 30.0;

/// Corner points are kept at least this far (lattice cells) inside their cell, so that the
/// two segments through a corner stay in the cell's interior and meet no other segment.
pub const CORNER_MARGIN: f64 = 1e-6;

/// A face's plane is fitted to at most this many cells along the contour beyond a crossing.
const FIT_CELLS: usize = 2;

/// How many cells the fit walks along the contour, beyond a crossing, looking for them.
const FIT_STEPS: usize = 8;

/// A cell belongs to one face when its bilinear twist `|v0 - v1 + v2 - v3|` is below this
/// fraction of its gradient's length: a signed distance is linear on either side of a face,
/// and bends only where its samples see another face, an edge or a corner.
const FIT_TWIST: f64 = 0.02;

/// [`TraceOptions::distance_unit`]: outer rings below this area (lattice cells²) may be
/// fragments of a tip thinner than a cell. A ring of this size holds at most a few samples,
/// all less than about half a cell deep.
pub const FRAGMENT_AREA: f64 = 1.0;

/// [`TraceOptions::distance_unit`]: the least change per cell, away from each other, of two
/// outside samples' distances on one edge for a band of material to cross it between them (a
/// distance changes by 1 per cell along its gradient; 0 along a face).
pub const HIDDEN_SLOPE: f64 = 0.5;

/// What to trace.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TraceOptions {
    /// The iso level; must lie inside the field's [`band`](ScalarField::band).
    pub level: f64,
    /// Rings with |area| below this (lattice cells²) are dropped and counted in
    /// [`Contours::dropped_specks`].
    pub min_area: f64,
    /// Feature-sensitive corners: where the field's normals at a cell's entry and exit
    /// crossings differ by more than this angle (degrees, in (0, 180)), the ring also passes
    /// through the intersection of the two faces' lines (each fitted to the field a few cells
    /// along its face), clamped into the cell, or into the near quarter of a neighbouring cell
    /// without sign change where a tip pokes between two samples (the 2D form of Kobbelt et
    /// al. 2001). `None` joins the crossings by one straight segment (classic marching
    /// squares). Saddle cells never get a corner.
    pub feature_angle_deg: Option<f64>,
    /// The field is a signed distance with this many value units per lattice cell (the voxel
    /// size, for a level set's section in world units); `None` for any other field. Two rules
    /// use it:
    ///
    /// * Saddles: a saddle cell joins its two inside corners where the field stays shallow
    ///   beyond them along their diagonal (a band of material thinner than the sampling runs
    ///   through the cell, as at a thin tip), and separates them where it stays shallow beyond
    ///   the outside corners (a thin gap); the bilinear centre value (asymptotic decider)
    ///   settles a tie, and decides alone without a unit. On a distance the decider alone cuts
    ///   every thin tip whose inside samples are shallower than its outside ones into islands.
    /// * Fragments (the speck rule): an outer ring whose crossings enclose less than
    ///   [`FRAGMENT_AREA`] is dropped (and counted in [`Contours::dropped_specks`]) when a
    ///   band of material crosses, unseen by the samples, from one of its cells into a cell
    ///   with a sign change that it does not pass through: an edge between two outside
    ///   samples, one at the outside end of a crossing's edge, whose distances both fall
    ///   towards each other at nearly the full slope of a distance (at least [`HIDDEN_SLOPE`]
    ///   per cell), so that their nearest surface points lie on that edge facing each other,
    ///   and leave part of it uncovered. The ring is then a piece of another ring, cut off by
    ///   a tip thinner than a cell passing between samples, not an island of the exact
    ///   section; the tip's material between the pieces is lost either way.
    pub distance_unit: Option<f64>,
}

impl Default for TraceOptions {
    fn default() -> Self {
        Self {
            level: 0.0,
            min_area: DEFAULT_MIN_AREA,
            feature_angle_deg: Some(DEFAULT_FEATURE_ANGLE_DEG),
            distance_unit: Some(1.0),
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

    /// These options without feature corners: every point on a cell edge.
    pub fn without_corners(self) -> Self {
        Self {
            feature_angle_deg: None,
            ..self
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
/// * With [`TraceOptions::feature_angle_deg`] (the default), a cell whose two crossings'
///   normals turn by more than that angle gets one more point strictly inside it, at the
///   intersection of the two faces' lines (see [`TraceOptions::feature_angle_deg`]). The
///   normal that detects the turn at a crossing is the gradient of the field on the far side
///   of its edge, away from the cell; the line of each face is the plane fitted to the samples
///   of the flat cells the contour passes two or more cells away along that face, where no
///   sample sees the other face (the cell's own samples blend both).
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
/// [`ContourError::InvalidFeatureAngle`],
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
    let feature_cos = match opts.feature_angle_deg {
        Some(a) if a > 0.0 && a < 180.0 => Some(a.to_radians().cos()),
        Some(a) => return Err(ContourError::InvalidFeatureAngle(a)),
        None => None,
    };
    let distance_unit = match opts.distance_unit {
        Some(u) if u > 0.0 && u.is_finite() => Some(u),
        Some(u) => return Err(ContourError::InvalidDistanceUnit(u)),
        None => None,
    };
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
        feature_cos,
        distance_unit,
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

/// Appends `p` unless it coincides with the last point (only through rounding at huge
/// coordinates).
#[inline]
fn push_point(points: &mut Vec<DVec2>, p: DVec2) {
    if !points
        .last()
        .is_some_and(|q| q.distance_squared(p) < MERGE_DISTANCE * MERGE_DISTANCE)
    {
        points.push(p);
    }
}

struct Tracer<'a, F: ?Sized> {
    field: &'a F,
    level: f64,
    min_area: f64,
    /// Cosine of the feature angle; `None`: no corners.
    feature_cos: Option<f64>,
    /// [`TraceOptions::distance_unit`].
    distance_unit: Option<f64>,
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

    /// Whether saddle cell `(i, j)` (corners `v`) joins its inside corners; see
    /// [`TraceOptions::distance_unit`]. A function of the cell alone, so the same from
    /// either side.
    fn joined(&self, i: i32, j: i32, v: &[f64; 4]) -> bool {
        if self.distance_unit.is_some() {
            // How much the field changes one cell diagonally beyond corner k, away from the
            // cell: little along a band (of material or of outside) through the cell.
            let change = |k: usize| {
                let (x, y) = [(0, 0), (1, 0), (1, 1), (0, 1)][k];
                (self.field.value(i + 3 * x - 1, j + 3 * y - 1) - v[k]).abs()
            };
            let (inside, outside) = if v[0] < self.level {
                (change(0) + change(2), change(1) + change(3))
            } else {
                (change(1) + change(3), change(0) + change(2))
            };
            if inside < outside {
                return true;
            }
            if outside < inside {
                return false;
            }
        }
        self.centre_inside(v)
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
        // Far out on the lattice (beyond about 2^20 cells) 1e-9 is below the coordinates'
        // resolution and the nudge would round away: the margin grows to a few ulps there,
        // from the edge's own start so that both cells agree.
        let t = |a: f64, b: f64, start: f64| {
            let margin = EDGE_MARGIN.max(4.0 * f64::EPSILON * (start.abs() + 1.0));
            let t = (self.level - a) / (b - a);
            // A NaN sample (or -inf) gives NaN: put it at the margin rather than nowhere.
            if t.is_nan() {
                margin
            } else {
                t.clamp(margin, 1.0 - margin)
            }
        };
        let (x, y) = (f64::from(i), f64::from(j));
        match edge {
            0 => DVec2::new(x + t(v[0], v[1], x), y),
            1 => DVec2::new(x + 1.0, y + t(v[1], v[2], y)),
            2 => DVec2::new(x + t(v[3], v[2], x), y + 1.0),
            _ => DVec2::new(x, y + t(v[0], v[3], y)),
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
        let first = self.crossing(start.i, start.j, &v, start.edge);
        let mut points = vec![first];
        // The crossing this cell was entered through (before any merge).
        let mut entry = first;
        let Entry {
            mut i,
            mut j,
            mut edge,
        } = start;
        loop {
            let case = self.case(&v);
            let saddle = is_saddle(case);
            let exit = if saddle {
                let other = (edge + 2) % 4;
                if !self.is_visited(edge_key(i, j, other)) {
                    self.queue.push_back(Entry { i, j, edge: other });
                }
                let table = if self.joined(i, j, &v) {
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
            let closing = key == start_key;
            if !closing && !self.visit(key) {
                return Err(ContourError::InconsistentField { i: key.1, j: key.2 });
            }
            let p = if closing {
                first
            } else {
                self.crossing(i, j, &v, exit)
            };
            if let Some(cos) = self.feature_cos.filter(|_| !saddle) {
                if let Some(c) = self.corner(i, j, &v, (entry, edge), (p, exit), cos) {
                    push_point(&mut points, c);
                }
            }
            if closing {
                break;
            }
            push_point(&mut points, p);
            entry = p;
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

    /// The tangent line at crossing `p` on edge `edge` of cell `(i, j)` (corners `v`), as
    /// its unit normal `n` and offset `n·x` (lattice cells), fitted to the samples beyond the
    /// edge, outside the cell. The gradient is the edge's difference along it and the one-sided
    /// differences into the neighbouring cell across it, interpolated at `p`; the line passes
    /// where that plane through the neighbour's far samples reaches the level. Beside a corner
    /// inside this cell those samples see the one face that runs through `p`, where the cell's
    /// own samples measure distances to the other face or to the corner point, and the linear
    /// crossing itself is pulled towards the corner's chord. `None` for a zero or non-finite
    /// gradient.
    fn face_line(&self, i: i32, j: i32, v: &[f64; 4], p: DVec2, edge: u8) -> Option<(DVec2, f64)> {
        let f = |a: i32, b: i32| self.field.value(a, b);
        let (tu, tv) = (p.x - f64::from(i), p.y - f64::from(j));
        let lerp = |t: f64, a: f64, b: f64| (1.0 - t) * a + t * b;
        // The far samples (positions and values) and the gradient.
        let (q0, q1, t, g) = match edge {
            0 => {
                let (a, b) = (f(i, j - 1), f(i + 1, j - 1));
                let g = DVec2::new(v[1] - v[0], lerp(tu, v[0] - a, v[1] - b));
                (((i, j - 1), a), ((i + 1, j - 1), b), tu, g)
            }
            1 => {
                let (a, b) = (f(i + 2, j), f(i + 2, j + 1));
                let g = DVec2::new(lerp(tv, a - v[1], b - v[2]), v[2] - v[1]);
                (((i + 2, j), a), ((i + 2, j + 1), b), tv, g)
            }
            2 => {
                let (a, b) = (f(i, j + 2), f(i + 1, j + 2));
                let g = DVec2::new(v[2] - v[3], lerp(tu, a - v[3], b - v[2]));
                (((i, j + 2), a), ((i + 1, j + 2), b), tu, g)
            }
            _ => {
                let (a, b) = (f(i - 1, j), f(i - 1, j + 1));
                let g = DVec2::new(lerp(tv, v[0] - a, v[3] - b), v[3] - v[0]);
                (((i - 1, j), a), ((i - 1, j + 1), b), tv, g)
            }
        };
        let len = g.length();
        let n = g / len;
        if !n.is_finite() || len == 0.0 {
            return None;
        }
        let offset = |((x, y), value): ((i32, i32), f64)| {
            n.dot(DVec2::new(f64::from(x), f64::from(y))) - (value - self.level) / len
        };
        let c = lerp(t, offset(q0), offset(q1));
        c.is_finite().then_some((n, c))
    }

    /// The line where the face through the crossing on edge `edge` of cell `(i, j)` meets the
    /// level, from the plane fitted to the samples of up to [`FIT_CELLS`] cells that the
    /// contour passes beyond that edge, at least two cells from `(i, j)` and each flat within
    /// [`FIT_TWIST`]. Near a corner the samples of the cells next to it measure the distance to
    /// the other face or to the corner point; further along they see only this face, so the
    /// line is exact for a signed distance to flat faces. `None` where the walk meets a saddle
    /// or finds no such cells, or where the cells found do not lie on one plane.
    fn face_plane(&self, i: i32, j: i32, edge: u8) -> Option<(DVec2, f64)> {
        const CORNERS: [(i32, i32); 4] = [(0, 0), (1, 0), (1, 1), (0, 1)];
        let (mut ci, mut cj, mut edge) = (i, j, edge);
        let mut cells = [(0, 0, [0.0; 4]); FIT_CELLS];
        let mut found = 0;
        for _ in 0..FIT_STEPS {
            match edge {
                0 => cj -= 1,
                1 => ci += 1,
                2 => cj += 1,
                _ => ci -= 1,
            }
            let entry = (edge + 2) % 4;
            let v = self.field.cell_corners(ci, cj);
            let case = self.case(&v);
            let crossed = |k: u8| (case >> k & 1) != (case >> ((k + 1) % 4) & 1);
            let Some(next) = (0..4u8).find(|&k| k != entry && crossed(k)) else {
                break;
            };
            if is_saddle(case) {
                break;
            }
            if (ci - i).abs().max((cj - j).abs()) >= 2 {
                let g = DVec2::new(v[1] - v[0] + v[2] - v[3], v[3] - v[0] + v[2] - v[1]) / 2.0;
                if (v[0] - v[1] + v[2] - v[3]).abs() <= FIT_TWIST * g.length() {
                    cells[found] = (ci - i, cj - j, v);
                    found += 1;
                    if found == FIT_CELLS {
                        break;
                    }
                }
            }
            edge = next;
        }
        // Least squares plane value = g·x + e over the cells' samples, x relative to (i, j).
        let samples = || {
            cells[..found].iter().flat_map(|&(di, dj, v)| {
                CORNERS.iter().zip(v).map(move |(&(x, y), value)| {
                    (DVec2::new(f64::from(di + x), f64::from(dj + y)), value)
                })
            })
        };
        if found == 0 {
            return None;
        }
        let count = (4 * found) as f64;
        let mean = samples().fold(DVec2::ZERO, |s, (x, _)| s + x) / count;
        let mean_value = samples().map(|(_, value)| value).sum::<f64>() / count;
        let (mut sxx, mut sxy, mut syy, mut sx, mut sy) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for (x, value) in samples() {
            let (d, dv) = (x - mean, value - mean_value);
            (sxx, sxy, syy) = (sxx + d.x * d.x, sxy + d.x * d.y, syy + d.y * d.y);
            (sx, sy) = (sx + d.x * dv, sy + d.y * dv);
        }
        let det = sxx * syy - sxy * sxy;
        let g = DVec2::new(syy * sx - sxy * sy, sxx * sy - sxy * sx) / det;
        let len = g.length();
        let flat = samples()
            .all(|(x, value)| (value - mean_value - g.dot(x - mean)).abs() <= FIT_TWIST * len);
        let n = g / len;
        let origin = DVec2::new(f64::from(i), f64::from(j));
        // The level line: n·x = c in lattice coordinates.
        let c = n.dot(origin + mean) + (self.level - mean_value) / len;
        (flat && n.is_finite() && c.is_finite()).then_some((n, c))
    }

    /// The feature corner between entry crossing `a` and exit crossing `b` of cell `(i, j)`,
    /// if their [`face_line`](Self::face_line) normals turn by more than the feature angle
    /// (`cos`): the intersection of the two faces' [`face_plane`](Self::face_plane) lines (or
    /// the `face_line`s where no plane is found), placed by
    /// [`place_corner`](Self::place_corner).
    /// `None` where the normals are not finite, nearly parallel or antiparallel, where the
    /// intersection lies behind either crossing along the direction of travel, or where the
    /// corner would be collinear with the crossings: then the two segments stay in the
    /// cell's interior (or the pentagon of `place_corner`) and turn one way, so the ring stays
    /// simple and meets no other ring.
    fn corner(
        &self,
        i: i32,
        j: i32,
        v: &[f64; 4],
        (a, ea): (DVec2, u8),
        (b, eb): (DVec2, u8),
        cos: f64,
    ) -> Option<DVec2> {
        let (na, ca) = self.face_line(i, j, v, a, ea)?;
        let (nb, cb) = self.face_line(i, j, v, b, eb)?;
        if na.dot(nb) >= cos {
            return None;
        }
        // Without a flat stretch on either side (a curve of a few cells' radius) the turn is
        // not a corner of faces.
        let (pa, pb) = (self.face_plane(i, j, ea), self.face_plane(i, j, eb));
        if pa.is_none() && pb.is_none() {
            return None;
        }
        let (na, ca) = pa.unwrap_or((na, ca));
        let (nb, cb) = pb.unwrap_or((nb, cb));
        let det = na.perp_dot(nb);
        if det.abs() < 1e-6 {
            return None;
        }
        let c = DVec2::new(ca * nb.y - cb * na.y, na.x * cb - nb.x * ca) / det;
        // Direction of travel: material (decreasing values) on the right.
        let (ta, tb) = (DVec2::new(na.y, -na.x), DVec2::new(nb.y, -nb.x));
        if !c.is_finite() || (c - a).dot(ta) <= 0.0 || (b - c).dot(tb) <= 0.0 {
            return None;
        }
        let c = self.place_corner(i, j, v, c);
        let turn = (c - a).perp_dot(b - c);
        (turn.abs() > CORNER_MARGIN * CORNER_MARGIN).then_some(c)
    }

    /// Where the corner `c` of cell `(i, j)` goes: into the cell, [`CORNER_MARGIN`] inside
    /// it; or, when `c` lies beyond an edge whose neighbouring cell has no sign change (a tip
    /// that pokes between two samples of one side), into the quarter triangle of that
    /// neighbour on the shared edge, with the neighbour's centre as its apex. The cell and
    /// such a triangle make a convex pentagon that holds no other segment, and the four
    /// cells around an empty cell claim disjoint triangles of it.
    fn place_corner(&self, i: i32, j: i32, v: &[f64; 4], c: DVec2) -> DVec2 {
        let m = CORNER_MARGIN;
        let o = DVec2::new(f64::from(i), f64::from(j));
        let q = c - o;
        // Excess beyond each edge (0 bottom, 1 right, 2 top, 3 left), as in `cases`.
        let excess = [-q.y, q.x - 1.0, q.y - 1.0, -q.x];
        let (edge, &out) = excess
            .iter()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(b.1))
            .unwrap_or((0, &0.0));
        let inside = o + q.clamp(DVec2::splat(m), DVec2::splat(1.0 - m));
        if out < m {
            return inside;
        }
        let side = |x: f64| x < self.level;
        let f = |a: i32, b: i32| side(self.field.value(a, b));
        // The neighbour's two far samples, the shared edge's two corners, the along-edge
        // coordinate and the direction into the neighbour.
        let (far, near, along, step) = match edge {
            0 => (
                [f(i, j - 1), f(i + 1, j - 1)],
                [v[0], v[1]],
                q.x,
                DVec2::NEG_Y,
            ),
            1 => ([f(i + 2, j), f(i + 2, j + 1)], [v[1], v[2]], q.y, DVec2::X),
            2 => ([f(i, j + 2), f(i + 1, j + 2)], [v[3], v[2]], q.x, DVec2::Y),
            _ => (
                [f(i - 1, j), f(i - 1, j + 1)],
                [v[0], v[3]],
                q.y,
                DVec2::NEG_X,
            ),
        };
        let s0 = side(near[0]);
        if side(near[1]) != s0 || far[0] != s0 || far[1] != s0 {
            return inside;
        }
        let along = along.clamp(m, 1.0 - m);
        let depth = out.min(along.min(1.0 - along) - m);
        if depth < m {
            return inside;
        }
        // The point on the shared edge at `along`, then `depth` into the neighbour.
        let base = match edge {
            0 => o + DVec2::new(along, 0.0),
            1 => o + DVec2::new(1.0, along),
            2 => o + DVec2::new(along, 1.0),
            _ => o + DVec2::new(0.0, along),
        };
        base + step * depth
    }

    /// The field at lattice point `(i, j)` relative to the level, in cells.
    fn distance(&self, i: i32, j: i32, unit: f64) -> f64 {
        (self.field.value(i, j) - self.level) / unit
    }

    /// Whether a band of material thinner than a cell crosses the lattice edge from outside
    /// point `a` (distance `d`, cells) one `step` on, between two outside samples: at both
    /// samples the distance falls towards the other at nearly the full slope of a distance,
    /// and more steeply than it changes across the edge, so that their nearest surface points
    /// lie on the edge facing each other; and the two distances leave part of the edge
    /// uncovered, where the material lies.
    fn hidden_band(&self, (i, j): (i32, i32), d: f64, (di, dj): (i32, i32), unit: f64) -> bool {
        let (bi, bj) = (i + di, j + dj);
        let far = self.distance(bi, bj, unit);
        // The fall towards the other end, and the change across the edge, at (x, y) with
        // value `v`, `sign` pointing from it to the other end.
        let facing = |x: i32, y: i32, v: f64, sign: i32| {
            let fall = self.distance(x - sign * di, y - sign * dj, unit) - v;
            let across =
                (self.distance(x + dj, y + di, unit) - self.distance(x - dj, y - di, unit)) / 2.0;
            fall > HIDDEN_SLOPE && across.abs() < fall
        };
        far >= 0.0 && d + far < 1.0 && facing(i, j, d, 1) && facing(bi, bj, far, -1)
    }

    /// Whether `points` (a ring, with any feature corners) is a fragment (see
    /// [`TraceOptions::distance_unit`]), `unit` value units per cell. Feature corners change
    /// nothing here: only the crossings count.
    fn is_fragment(&self, points: &[DVec2], unit: f64) -> bool {
        // The crossings have a coordinate on the lattice; corner points lie inside cells.
        let crossings: Vec<DVec2> = points
            .iter()
            .filter(|p| p.x == p.x.floor() || p.y == p.y.floor())
            .copied()
            .collect();
        let n = crossings.len();
        let area = (0..n)
            .map(|k| crossings[k].perp_dot(crossings[(k + 1) % n]))
            .sum::<f64>()
            / 2.0;
        // Small outer rings (clockwise) only.
        if !(area < 0.0 && -area < FRAGMENT_AREA) {
            return false;
        }
        // The cells the ring passes through: one between each two consecutive crossings.
        let cells: Vec<(i32, i32)> = (0..n)
            .map(|k| {
                let m = (crossings[k] + crossings[(k + 1) % n]) / 2.0;
                (m.x.floor() as i32, m.y.floor() as i32)
            })
            .collect();
        let crossed = |(i, j): (i32, i32)| {
            let v = self.field.cell_corners(i, j);
            let case = self.case(&v);
            case != 0 && case != 15
        };
        crossings.iter().any(|p| {
            let ends = if p.y == p.y.floor() {
                [(p.x.floor(), p.y), (p.x.floor() + 1.0, p.y)]
            } else {
                [(p.x, p.y.floor()), (p.x, p.y.floor() + 1.0)]
            };
            // A band crossing an edge from the crossing's outside end, out of a cell of the
            // ring into a cell of another ring.
            ends.iter().any(|&(x, y)| {
                let (i, j) = (x as i32, y as i32);
                let d = self.distance(i, j, unit);
                d >= 0.0
                    && [(1, 0), (0, 1), (-1, 0), (0, -1)].iter().any(|&(di, dj)| {
                        // The cells on either side of the edge.
                        let (ci, cj) = (i.min(i + di), j.min(j + dj));
                        let sides = [(ci, cj), (ci - dj.abs(), cj - di.abs())];
                        let mine = sides.map(|c| cells.contains(&c));
                        mine[0] != mine[1]
                            && crossed(if mine[0] { sides[1] } else { sides[0] })
                            && self.hidden_band((i, j), d, (di, dj), unit)
                    })
            })
        })
    }

    fn finish(&mut self, mut points: Vec<DVec2>) {
        while points.len() > 1
            && points[0].distance_squared(points[points.len() - 1])
                < MERGE_DISTANCE * MERGE_DISTANCE
        {
            points.pop();
        }
        let fragment = self
            .distance_unit
            .is_some_and(|unit| self.is_fragment(&points, unit));
        let ring = Ring::new(points);
        if fragment || ring.len() < 3 || ring.signed_area().abs() < self.min_area {
            self.out.dropped_specks += 1;
        } else {
            self.out.rings.push(ring);
        }
    }
}
