//! Conservative pose checks, move checks and drop-cutter over a [`DistanceField`].
//!
//! A tool body is a union of [`RoundedCylinder`]s. The smallest distance from a body to the
//! material is bounded by branch and bound over cells of each core cylinder (axial range ×
//! radial range × angular sector): a cell whose centre c has distance lower bound `lo(c)`
//! holds no point nearer to the material than `lo(c) − offset − radius(cell)`, since distances
//! are 1-Lipschitz. A core that is a segment (a ball cutter's) is split into stretches bounded
//! from the values at their two ends instead (see `segment_bound`), which is far tighter
//! along a shank that rises away from the surface. The worst cell is split until the bound
//! settles the question, so the answer is exact to the field's lower bounds and the stated
//! tolerances, at a cost that grows only where the tool is near the part.

use std::cell::RefCell;
use std::collections::BinaryHeap;

use glam::DVec3;

use crate::{CuttingTool, DistanceField, Pose, Progress, RoundedCylinder};

/// Tolerances and limits of the collision queries (world units), and the progress of the
/// calls that run many of them.
#[derive(Debug, Clone, PartialEq)]
pub struct CheckSettings {
    /// Penetration of the cutter that may still be reported clear. A pose reported clear has
    /// its cutter at most this deep in the material, by the field's lower bounds. Default
    /// 0.008 mm (the field's own interpolation error comes on top: see the field's docs).
    pub tolerance: f64,
    /// The same for the holder, which should never touch: default 0.
    pub holder_tolerance: f64,
    /// Cells are not split below this radius: a cell still undecided then counts as a
    /// collision (a possible false positive, never a false negative). Default 0.002 mm.
    pub min_cell: f64,
    /// At most this many cells per body part and pose; beyond, undecided counts as colliding.
    pub max_cells: usize,
    /// Clearances are refined up to this value (beyond it a pose is reported with at least
    /// this clearance). Default 2 mm.
    pub clearance_cap: f64,
    /// Relative accuracy of reported clearances below the cap: the proven lower bound is refined
    /// until it is within this fraction (or 0.005 mm) of the best value found. Default 1: no
    /// refinement beyond the verdict, so reported clearances are proven but may be loose (0.1
    /// gives clearances within 10 %, at about twice the cost near the part).
    pub clearance_accuracy: f64,
    /// Drop-cutter stops when the tool is within this distance of the material. Default
    /// 0.002 mm.
    pub drop_tolerance: f64,
    /// How deep a drop-cutter result may penetrate by the bounds of the whole-tool check that
    /// follows the cutter's trace (the trace itself stops at the field's estimate). Default
    /// 0.008 mm, the check's tolerance, so that drop results pass a check with the same
    /// settings.
    pub drop_gouge: f64,
    /// Whether cells within 0.05 of contact also ask the field for the exact distance
    /// ([`DistanceField::exact`]): slower, and tighter where interpolation underestimates
    /// (between faces meeting at an angle). Default false; drop-cutter's final check sets it.
    pub exact_near_contact: bool,
    /// At most this many steps of a drop taken by the field's estimate (a tool sliding down
    /// beside a wall it nearly touches); the drop then stops there. Default 200.
    pub max_stalled_steps: usize,
    /// At most this many steps of a drop or a move check before it gives up (conservatively:
    /// a drop then stops where it is, a move reports a collision).
    pub max_steps: usize,
    /// Progress and cancellation of the calls that take these settings for a batch or a path
    /// ([`avoid`](crate::avoid), and the batch checks, move checks and drops of the levelset-grid
    /// crate): one step per pose, move, point or planned move. The single-pose functions here
    /// ([`check_pose`], [`check_move`], [`drop_cutter`]) do not use it.
    pub progress: Progress,
}

impl Default for CheckSettings {
    fn default() -> Self {
        Self {
            tolerance: 0.008,
            holder_tolerance: 0.0,
            min_cell: 0.002,
            max_cells: 4096,
            clearance_cap: 2.0,
            clearance_accuracy: 1.0,
            drop_tolerance: 0.002,
            drop_gouge: 0.008,
            max_stalled_steps: 200,
            exact_near_contact: false,
            max_steps: 4_000,
            progress: Progress::default(),
        }
    }
}

/// Which part of the tool collides.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Part {
    /// Nothing collides.
    None,
    /// The cutter or its shank.
    Cutter,
    /// The holder.
    Holder,
}

impl Part {
    /// `none`, `cutter` or `holder`, as in verdict files.
    pub fn name(self) -> &'static str {
        match self {
            Part::None => "none",
            Part::Cutter => "cutter",
            Part::Holder => "holder",
        }
    }
}

/// The answer for one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Verdict {
    /// Whether the tool may penetrate the material by more than the tolerance.
    pub collides: bool,
    /// A lower bound of the distance from the tool to the material, world units (0 when
    /// colliding; at most [`CheckSettings::clearance_cap`] is proven).
    pub clearance: f64,
    /// The colliding part.
    pub part: Part,
}

/// The cross-section of a cell.
#[derive(Debug, Clone, Copy)]
enum Shape {
    /// A radial range × an angular sector of a core cylinder.
    Sector { r: (f64, f64), a: (f64, f64) },
    /// A stretch of a core segment (a part whose core radius is 0), with lower bounds of the
    /// unsigned distance at its two ends.
    Segment { ends: (f64, f64) },
}

#[derive(Debug, Clone, Copy)]
struct Cell {
    t: (f64, f64),
    shape: Shape,
    prim: usize,
    radius: f64,
    bound: f64,
    /// Lower bound at the centre (a segment: at its nearer end), less the offset: how near
    /// the material the cell is.
    centre: f64,
    /// Whether the cell may still reach deeper than the tolerance.
    open: bool,
}

/// A cell in the queue. Open cells (not yet proven within the tolerance) come first, nearest
/// the material first: a collision is proven at a point inside, which this order reaches in
/// few splits. Then the others, lowest bound first, so that the first of them is the lowest
/// bound of all.
struct Queued(Cell);

impl Queued {
    fn key(&self) -> (bool, f64) {
        let c = &self.0;
        (c.open, if c.open { c.centre } else { c.bound })
    }
}

impl PartialEq for Queued {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other).is_eq()
    }
}
impl Eq for Queued {}
impl PartialOrd for Queued {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Queued {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        let ((a_open, a), (b_open, b)) = (self.key(), other.key());
        a_open.cmp(&b_open).then_with(|| b.total_cmp(&a))
    }
}

thread_local! {
    static CELLS: RefCell<BinaryHeap<Queued>> = const { RefCell::new(BinaryHeap::new()) };
}

/// Centre (t, ρ, θ) and bounding radius of a cell of a core cylinder.
fn cell_geometry(t: (f64, f64), r: (f64, f64), a: (f64, f64)) -> ((f64, f64, f64), f64) {
    let tm = 0.5 * (t.0 + t.1);
    let half_t = 0.5 * (t.1 - t.0);
    let da = a.1 - a.0;
    if da >= std::f64::consts::PI - 1e-12 {
        // A half disc or more: the axis is as good a centre as any.
        return ((tm, 0.0, 0.0), (half_t * half_t + r.1 * r.1).sqrt());
    }
    let rm = 0.5 * (r.0 + r.1);
    let am = 0.5 * (a.0 + a.1);
    // The farthest point of an annular sector (spanning less than π) from a point inside it
    // is one of its corners.
    let cos_half = (0.5 * da).cos();
    let corner = |rho: f64| {
        (rm * rm + rho * rho - 2.0 * rm * rho * cos_half)
            .max(0.0)
            .sqrt()
    };
    let planar = corner(r.0).max(corner(r.1));
    // (sqrt rather than hypot, whose overflow care costs several times more: tool sizes are
    // far from overflowing.)
    ((tm, rm, am), (half_t * half_t + planar * planar).sqrt())
}

struct Evaluator<'a, F: ?Sized> {
    field: &'a F,
    pose: &'a Pose,
    frame: (DVec3, DVec3),
    prims: &'a [RoundedCylinder],
    /// The clearance beyond a cell's reach that is worth proving (passed on to the field).
    need: f64,
    /// The body's tolerance: cells whose bound is below −tol are open.
    tol: f64,
    exact: bool,
    /// Smallest value of (upper bound at a core point − offset): below −tolerance the
    /// collision is certain.
    certain: f64,
    /// Smallest (lower bound at a core point − offset): the best estimate of the minimum.
    estimate: f64,
    evaluated: usize,
}

impl<F: DistanceField + ?Sized> Evaluator<'_, F> {
    /// The field's lower bound at core point `p` of part `prim`, less the part's offset;
    /// `reach` is how far from `p` the cell extends.
    fn probe(&mut self, prim: usize, p: DVec3, reach: f64) -> f64 {
        let offset = self.prims[prim].offset;
        let mut lo = self.field.lower_bound(p, offset + reach + self.need);
        if self.exact && lo - offset - reach < 0.05 {
            if let Some(x) = self.field.exact(p) {
                lo = lo.max(x);
            }
        }
        self.evaluated += 1;
        let g = lo - offset;
        self.estimate = self.estimate.min(g);
        // The upper bound is at least the lower one: it can prove a collision only where the
        // lower bound is below the tolerance.
        if g < -self.tol && g < self.certain {
            self.certain = self.certain.min(self.field.upper_bound(p) - offset);
        }
        g
    }

    fn finish(
        &self,
        prim: usize,
        t: (f64, f64),
        shape: Shape,
        radius: f64,
        bound: f64,
        centre: f64,
    ) -> Cell {
        Cell {
            t,
            shape,
            prim,
            radius,
            bound,
            centre,
            open: bound < -self.tol,
        }
    }

    fn sector(&mut self, prim: usize, t: (f64, f64), r: (f64, f64), a: (f64, f64)) -> Cell {
        let ((tm, rm, am), radius) = cell_geometry(t, r, a);
        let g = self.probe(prim, self.pose.point(&self.frame, tm, rm, am), radius);
        self.finish(prim, t, Shape::Sector { r, a }, radius, g - radius, g)
    }

    /// A stretch of a core segment from the bounds at its ends (`probe` values).
    fn segment(&self, prim: usize, t: (f64, f64), ends: (f64, f64)) -> Cell {
        let offset = self.prims[prim].offset;
        let d = ((ends.0 + offset).max(0.0), (ends.1 + offset).max(0.0));
        let bound = segment_bound(d.0, d.1, t.1 - t.0) - offset;
        let shape = Shape::Segment { ends: d };
        self.finish(prim, t, shape, 0.5 * (t.1 - t.0), bound, ends.0.min(ends.1))
    }

    fn segment_end(&mut self, prim: usize, t: f64) -> f64 {
        self.probe(prim, self.pose.point(&self.frame, t, 0.0, 0.0), 0.0)
    }

    /// Splits a cell in two (a disc or half disc into quadrants), pushing the parts.
    fn split(&mut self, c: &Cell, cells: &mut BinaryHeap<Queued>) {
        let dt = c.t.1 - c.t.0;
        let tm = 0.5 * (c.t.0 + c.t.1);
        let mut push = |c: Cell| cells.push(Queued(c));
        let (r, a) = match c.shape {
            Shape::Segment { ends } => {
                let offset = self.prims[c.prim].offset;
                let m = self.segment_end(c.prim, tm);
                let ends = (ends.0 - offset, ends.1 - offset);
                push(self.segment(c.prim, (c.t.0, tm), (ends.0, m)));
                push(self.segment(c.prim, (tm, c.t.1), (m, ends.1)));
                return;
            }
            Shape::Sector { r, a } => (r, a),
        };
        let dr = r.1 - r.0;
        let da = a.1 - a.0;
        let quarter = std::f64::consts::FRAC_PI_2;
        if da > quarter + 1e-12 && dt <= 2.0 * r.1 {
            // A half disc or more is centred on the axis like the whole: halving it would
            // not tighten the bound.
            let n = (da / quarter).round() as usize;
            for k in 0..n {
                let a0 = a.0 + quarter * k as f64;
                push(self.sector(c.prim, c.t, r, (a0, (a0 + quarter).min(a.1))));
            }
        } else if da <= quarter + 1e-12 && r.1 * da >= dt && r.1 * da >= dr {
            let m = 0.5 * (a.0 + a.1);
            push(self.sector(c.prim, c.t, r, (a.0, m)));
            push(self.sector(c.prim, c.t, r, (m, a.1)));
        } else if da <= quarter + 1e-12 && dr >= dt {
            let m = 0.5 * (r.0 + r.1);
            push(self.sector(c.prim, c.t, (r.0, m), a));
            push(self.sector(c.prim, c.t, (m, r.1), a));
        } else {
            push(self.sector(c.prim, (c.t.0, tm), r, a));
            push(self.sector(c.prim, (tm, c.t.1), r, a));
        }
    }
}

/// A lower bound of the distance to the material along a segment of length `len`, from lower
/// bounds `a` and `b` (≥ 0) at its ends. For the distance d to any closed set, d² − |x|² is
/// concave (an infimum of affine functions of x), so at the fraction s of the segment
/// d² ≥ (1 − s)·a² + s·b² − s(1 − s)·len²: a quadratic in s whose minimum is taken here. While
/// b² ≥ a² + len² (a ball cutter's core rising from a surface not far from its normal) this is
/// the nearer end's bound itself, however long the segment.
fn segment_bound(a: f64, b: f64, len: f64) -> f64 {
    let (a2, b2, l2) = (a * a, b * b, len * len);
    if l2 <= 0.0 {
        return a.min(b);
    }
    let s = ((a2 - b2 + l2) / (2.0 * l2)).clamp(0.0, 1.0);
    ((1.0 - s) * a2 + s * b2 - s * (1.0 - s) * l2)
        .max(0.0)
        .sqrt()
}

/// Lower bound of the distance from the body parts `prims` to the material, and whether it
/// counts as a collision at tolerance `tol`.
fn body_bound<F: DistanceField + ?Sized>(
    field: &F,
    pose: &Pose,
    prims: &[RoundedCylinder],
    tol: f64,
    s: &CheckSettings,
) -> (f64, bool) {
    // Clearances are refined only when asked for; otherwise the verdict settles it.
    let refine = s.clearance_accuracy < 1.0;
    CELLS.with(|cells| {
        let mut cells = cells.borrow_mut();
        cells.clear();
        let mut ev = Evaluator {
            field,
            pose,
            frame: pose.frame(),
            prims,
            need: if refine {
                s.clearance_cap
            } else {
                tol.max(0.0)
            },
            tol,
            exact: s.exact_near_contact,
            certain: f64::INFINITY,
            estimate: f64::INFINITY,
            evaluated: 0,
        };
        for (i, p) in prims.iter().enumerate() {
            let t = (p.t0, p.t1);
            let c = if p.core_radius == 0.0 {
                let e0 = ev.segment_end(i, p.t0);
                let ends = (
                    e0,
                    if p.t1 > p.t0 {
                        ev.segment_end(i, p.t1)
                    } else {
                        e0
                    },
                );
                ev.segment(i, t, ends)
            } else {
                ev.sector(i, t, (0.0, p.core_radius), (0.0, std::f64::consts::TAU))
            };
            cells.push(Queued(c));
        }
        loop {
            let worst = cells.peek().expect("at least one cell").0;
            if ev.certain < -tol {
                return (worst.bound, true);
            }
            let goal = if worst.bound < -tol || !refine {
                -tol
            } else {
                let est = ev.estimate.min(s.clearance_cap);
                est - (s.clearance_accuracy * est).max(0.005)
            };
            if worst.bound >= goal {
                return (worst.bound, false);
            }
            if worst.radius <= s.min_cell || ev.evaluated >= s.max_cells {
                return (worst.bound, worst.bound < -tol);
            }
            cells.pop();
            ev.split(&worst, &mut cells);
        }
    })
}

/// Checks one pose of a tool against the field.
///
/// ```
/// use levelset_cam::{analytic::Ball, check_pose, CheckSettings, CuttingTool, Part, Pose};
/// use glam::DVec3;
/// let part = Ball { center: DVec3::ZERO, radius: 10.0 };
/// let tool = CuttingTool::new("flat:6:30".parse()?, Some("20:40".parse()?));
/// // The flat end 0.3 mm above the ball's top.
/// let s = CheckSettings { clearance_accuracy: 0.1, ..Default::default() }; // clearances within 10 %
/// let v = check_pose(&part, &tool, &Pose::new(DVec3::new(0.0, 0.0, 10.3), DVec3::Z)?, &s);
/// assert!(!v.collides && (v.clearance - 0.3).abs() < 0.035);
/// // Tilted 90°: the holder's face, 30 mm along x, is clear too; at 5 mm it is not.
/// let v = check_pose(&part, &tool, &Pose::new(DVec3::new(-25.0, 0.0, 0.0), DVec3::NEG_X)?, &CheckSettings::default());
/// assert_eq!(v.part, Part::None);
/// # Ok::<(), levelset_cam::CamError>(())
/// ```
pub fn check_pose<F: DistanceField + ?Sized>(
    field: &F,
    tool: &CuttingTool,
    pose: &Pose,
    s: &CheckSettings,
) -> Verdict {
    let (cutter, hit) = body_bound(field, pose, tool.body(), s.tolerance, s);
    if hit {
        return Verdict {
            collides: true,
            clearance: 0.0,
            part: Part::Cutter,
        };
    }
    let mut clearance = cutter;
    if let Some(h) = tool.holder_body() {
        let (holder, hit) = body_bound(field, pose, &[h], s.holder_tolerance, s);
        if hit {
            return Verdict {
                collides: true,
                clearance: 0.0,
                part: Part::Holder,
            };
        }
        clearance = clearance.min(holder);
    }
    Verdict {
        collides: false,
        clearance: clearance.clamp(0.0, s.clearance_cap),
        part: Part::None,
    }
}

/// The settings of the pose checks that step a move or a trace: each step is the proven
/// clearance, refined to within half, or the steps crawl. A pose that must agree with a move's
/// verdict (where [`avoid`](crate::avoid) decides whether to lift) is checked with these too.
pub(crate) fn stepping(s: &CheckSettings) -> CheckSettings {
    CheckSettings {
        clearance_accuracy: s.clearance_accuracy.min(0.5),
        ..s.clone()
    }
}

/// The answer for a straight move.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MoveVerdict {
    /// Whether some pose along the move collides.
    pub collides: bool,
    /// The first colliding parameter in [0, 1] (0 at the start), if any.
    pub first_hit: Option<f64>,
    /// The colliding part, or [`Part::None`].
    pub part: Part,
    /// A lower bound of the clearance along the clear part of the move, world units.
    pub clearance: f64,
    /// How many poses were checked.
    pub poses_checked: usize,
}

/// Checks a straight move of the tip from `from.tip` to `to` with the axis fixed, by
/// conservative advancement: each step is at most the proven clearance plus the tolerance, so
/// no collision deeper than [`CheckSettings::tolerance`] (for the holder too) can pass between
/// two checked poses (no tunnelling); the checked poses themselves meet each part's own
/// tolerance.
pub fn check_move<F: DistanceField + ?Sized>(
    field: &F,
    tool: &CuttingTool,
    from: &Pose,
    to: DVec3,
    s: &CheckSettings,
) -> MoveVerdict {
    let d = to - from.tip;
    let len = d.length();
    let s = &stepping(s);
    let mut u = 0.0;
    let mut clearance = f64::INFINITY;
    for n in 1..=s.max_steps {
        let pose = Pose {
            tip: from.tip + d * u,
            axis: from.axis,
        };
        let v = check_pose(field, tool, &pose, s);
        if v.collides {
            return MoveVerdict {
                collides: true,
                first_hit: Some(u),
                part: v.part,
                clearance: 0.0,
                poses_checked: n,
            };
        }
        clearance = clearance.min(v.clearance);
        if u >= 1.0 || len == 0.0 {
            return MoveVerdict {
                collides: false,
                first_hit: None,
                part: Part::None,
                clearance,
                poses_checked: n,
            };
        }
        // Between two checked poses no body point moves more than the step, so nothing
        // penetrates deeper than the tolerance (the holder's included) between them.
        let step = v.clearance + s.tolerance;
        u = (u + step.max(s.min_cell) / len).min(1.0);
    }
    MoveVerdict {
        collides: true,
        first_hit: Some(u),
        part: Part::Cutter,
        clearance: 0.0,
        poses_checked: s.max_steps,
    }
}

/// Where a dropped tool stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DropResult {
    /// The tip position, world units.
    pub tip: DVec3,
    /// Whether the tool met material (false: it reached the floor).
    pub contact: bool,
    /// The part that met the material first ([`Part::None`] at the floor).
    pub part: Part,
}

/// Drop-cutter: moves the tool from `start` down its axis (towards −axis) until it meets the
/// material or its tip reaches `floor` (a coordinate along the axis), and returns the lowest
/// gouge-free position (no penetration by the field's lower bounds, within
/// [`CheckSettings::drop_tolerance`] of contact). `start` must be clear of the material.
///
/// The cutter is traced first (a ball end by its centre alone, one field bound a step: a
/// capsule swept along its own axis covers what its start and its lowest sphere's sweep
/// cover, so its shank cannot pass through material unseen). The whole tool is then checked
/// there, and the cutter traced as a whole where its shank meets the material first. A holder
/// is traced down too, over the cutter's whole travel: it can meet an overhang on the way
/// and be clear of it again at the cutter's stop.
///
/// ```
/// use levelset_cam::{analytic::Ball, drop_cutter, CheckSettings, CuttingTool, Pose};
/// use glam::DVec3;
/// let part = Ball { center: DVec3::ZERO, radius: 10.0 };
/// let tool = CuttingTool::new("ball:6:30".parse()?, None);
/// let start = Pose::new(DVec3::new(4.0, 0.0, 50.0), DVec3::Z)?;
/// let r = drop_cutter(&part, &tool, &start, -20.0, &CheckSettings::default());
/// // The ball's centre rests at distance 13 from the sphere's centre.
/// let exact = (13.0f64 * 13.0 - 16.0).sqrt() - 3.0;
/// assert!(r.contact && (r.tip.z - exact).abs() < 0.003);
/// # Ok::<(), levelset_cam::CamError>(())
/// ```
pub fn drop_cutter<F: DistanceField + ?Sized>(
    field: &F,
    tool: &CuttingTool,
    start: &Pose,
    floor: f64,
    s: &CheckSettings,
) -> DropResult {
    let a = start.axis;
    let travel = (start.tip.dot(a) - floor).max(0.0);
    let at = |t: f64| Pose {
        tip: start.tip - a * t,
        axis: a,
    };
    let cutter = match tool.body() {
        [ball] if ball.core_radius == 0.0 => trace_sphere(field, start, ball, travel, s),
        body => trace_body(field, start, body, s.tolerance, travel, s),
    };
    let mut t = cutter.0;
    let mut part = if cutter.1 { Part::Cutter } else { Part::None };
    // The trace stopped within the field's estimate of contact; the whole tool is checked
    // there with the drop's gouge allowance, and with exact distances near contact only when
    // the bounds alone do not clear it.
    let mut relaxed = CheckSettings {
        tolerance: s.tolerance.max(s.drop_gouge),
        ..s.clone()
    };
    let mut v = check_pose(field, tool, &at(t), &relaxed);
    // Exact distances can only rescue the cutter: a holder that collides is traced below.
    if v.collides && v.part == Part::Cutter && !relaxed.exact_near_contact {
        relaxed.exact_near_contact = true;
        v = check_pose(field, tool, &at(t), &relaxed);
    }
    if v.collides && v.part == Part::Cutter {
        // The shank meets the material above the cutter's contact: the cutter's whole body is
        // traced down from the start.
        let cutter = trace_body(field, start, tool.body(), relaxed.tolerance, t, s);
        if cutter.0 < t {
            t = cutter.0;
            part = Part::Cutter;
        }
    }
    if let Some(h) = tool.holder_body() {
        let holder = trace_body(field, start, &[h], s.holder_tolerance, t, s);
        if holder.0 < t {
            t = holder.0;
            part = Part::Holder;
        }
    }
    DropResult {
        tip: at(t).tip,
        contact: part != Part::None,
        part,
    }
}

/// Traces a sphere (the core segment's lowest point grown by the offset) down the axis:
/// returns the travel and whether it met material.
fn trace_sphere<F: DistanceField + ?Sized>(
    field: &F,
    start: &Pose,
    ball: &RoundedCylinder,
    travel: f64,
    s: &CheckSettings,
) -> (f64, bool) {
    let a = start.axis;
    let centre = start.tip + a * ball.t0;
    let mut t = 0.0;
    let mut stalled = 0;
    for _ in 0..s.max_steps {
        let c = centre - a * t;
        let mut step = field.lower_bound(c, ball.offset) - ball.offset;
        if step <= s.drop_tolerance {
            // The bound is pessimistic where the field is nearly planar (beside a wall): go on
            // by the field's estimate while it says there is room, penetrating by at most its
            // interpolation error.
            let gap = field.exact(c).map(|d| d - ball.offset);
            let est = gap.unwrap_or_else(|| field.estimate(c) - ball.offset);
            stalled += 1;
            if est <= 2.0 * s.drop_tolerance || stalled > s.max_stalled_steps {
                let stop = Stop { t, gap, travel };
                return (settle(field, centre, a, ball.offset, &stop, s), true);
            }
            step = est - s.drop_tolerance;
        }
        if t + step >= travel {
            return (travel, false);
        }
        t += step;
    }
    (t, true)
}

/// Where a sphere's trace stopped: the parameter, the exact clearance there (where the field
/// has exact distances) and the travel allowed.
struct Stop {
    t: f64,
    gap: Option<f64>,
    travel: f64,
}

/// Lowers a sphere that stopped within the drop tolerance of the surface onto it, where the
/// field has exact distances: on a slope, stopping at a normal distance ε leaves it ε / cos
/// above the contact along the axis. Brackets the contact by the exact clearance between `t`
/// and one step past ε / cos (the slope from the field's gradient), closes the bracket to a
/// tenth of the drop tolerance, and returns the lowest clear parameter found.
fn settle<F: DistanceField + ?Sized>(
    field: &F,
    centre: DVec3,
    a: DVec3,
    offset: f64,
    stop: &Stop,
    s: &CheckSettings,
) -> f64 {
    let &Stop { t, gap: g0, travel } = stop;
    let gap = |t: f64| field.exact(centre - a * t).map(|d| d - offset);
    let Some(g0) = g0 else { return t };
    let cos = field
        .gradient(centre - a * t)
        .normalize_or_zero()
        .dot(a)
        .abs();
    // Nearly level: the stop is within twice the tolerance of the contact already.
    if g0 < 0.0 || cos > 0.5 {
        return t;
    }
    let (mut lo, mut g_lo) = (t, g0);
    let mut hi = (t + (g0 + s.drop_tolerance) / cos.max(0.02)).min(travel);
    let mut g_hi = match gap(hi) {
        Some(g) if g >= 0.0 => return hi,
        None => return t,
        Some(g) => g,
    };
    // To a tenth of the drop tolerance: the result then sits at most that much above the
    // contact, well inside what the tolerance already allows. Near the contact the clearance
    // is nearly linear along the axis, so the bracket shrinks by false position (Illinois:
    // an end kept twice has its value halved), each point at least 0.45 of that tenth inside
    // the bracket so that one landing just short of the contact closes it with the next.
    let close = 0.1 * s.drop_tolerance;
    let mut kept = 0i32;
    for _ in 0..12 {
        if hi - lo <= close {
            break;
        }
        let m = (lo + (hi - lo) * g_lo / (g_lo - g_hi)).clamp(lo + 0.45 * close, hi - 0.45 * close);
        match gap(m) {
            Some(g) if g >= 0.0 => {
                (lo, g_lo) = (m, g);
                kept = kept.min(0) - 1;
                if kept <= -2 {
                    g_hi *= 0.5;
                }
            }
            g => {
                (hi, g_hi) = (m, g.unwrap_or(g_hi));
                kept = kept.max(0) + 1;
                if kept >= 2 {
                    g_lo *= 0.5;
                }
            }
        }
    }
    lo
}

/// Traces body parts down the axis: the whole at the start, then each step the proven
/// clearance of their leading faces. A rounded cylinder moving down its own axis by s sweeps
/// only space within s of its lowest core disc grown by its offset (the rest of the swept
/// volume is space the body held before), so from a clear start such a step is clear for the
/// whole body. Where the faces stop, the whole body is checked as a pose check would check
/// it, and the stop backs up (by growing steps) to where that check proves it clear: a drop's
/// result then passes the pose and move checks that follow it.
fn trace_body<F: DistanceField + ?Sized>(
    field: &F,
    start: &Pose,
    prims: &[RoundedCylinder],
    tol: f64,
    travel: f64,
    s: &CheckSettings,
) -> (f64, bool) {
    let s = &stepping(s);
    let at = |t: f64| Pose {
        tip: start.tip - start.axis * t,
        axis: start.axis,
    };
    if body_bound(field, &at(0.0), prims, tol, s).1 {
        return (0.0, true);
    }
    let faces: Vec<RoundedCylinder> = prims
        .iter()
        .map(|p| RoundedCylinder { t1: p.t0, ..*p })
        .collect();
    let (mut t, mut clear) = (0.0, 0.0);
    let mut stop = None;
    for _ in 0..s.max_steps {
        let (lb, hit) = body_bound(field, &at(t), &faces, tol, s);
        if hit {
            // Not provably clear here (a step of the proven clearance can land where the
            // bounds no longer decide): stop at the last pose that was.
            stop = Some(clear);
            break;
        }
        clear = t;
        if t >= travel {
            return (travel, false);
        }
        if lb <= s.drop_tolerance {
            stop = Some(t);
            break;
        }
        // The end of the travel is checked too before it is reported clear.
        t = (t + lb).min(travel);
    }
    let mut t = stop.unwrap_or(clear);
    let mut back = 4.0 * s.drop_tolerance;
    while t > 0.0 && body_bound(field, &at(t), prims, tol, s).1 {
        t = (t - back).max(0.0);
        back *= 2.0;
    }
    (t, true)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The bound holds for the distance to any set: here a few points, with the exact
        /// distances at the ends and the minimum along the segment sampled finely.
        #[test]
        fn segment_bound_is_below_the_distance_along_the_segment(
            ends in prop::array::uniform2(prop::array::uniform3(-5.0f64..5.0)),
            set in prop::collection::vec(prop::array::uniform3(-8.0f64..8.0), 1..6),
        ) {
            let (a, b) = (DVec3::from(ends[0]), DVec3::from(ends[1]));
            let d = |x: DVec3| set.iter().map(|&q| (x - DVec3::from(q)).length()).fold(f64::INFINITY, f64::min);
            let lowest = (0..=2000)
                .map(|i| d(a.lerp(b, f64::from(i) / 2000.0)))
                .fold(f64::INFINITY, f64::min);
            let bound = segment_bound(d(a), d(b), (b - a).length());
            prop_assert!(bound <= lowest + 1e-9, "bound {bound} above the sampled minimum {lowest}");
        }
    }

    #[test]
    fn segment_bound_is_exact_where_the_distance_grows_along_the_segment() {
        // A ball cutter's core, its centre 3.05 above a plane: along the normal, and at 30°
        // from it over 20 mm (the bound is the nearer end's while b² ≥ a² + len²).
        let a = 3.05;
        assert_eq!(segment_bound(a, a + 27.0, 27.0), a);
        let len = 20.0;
        assert_eq!(segment_bound(a, a + len * 30f64.to_radians().cos(), len), a);
        // Parallel to the plane, the bound gives up what a point midway could hide.
        assert!(segment_bound(1.0, 1.0, 2.0) == 0.0 && segment_bound(2.0, 2.0, 2.0) > 1.7);
    }
}
