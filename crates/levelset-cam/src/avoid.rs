//! Alternative paths: colliding stretches of a planned path lifted along the tool axis.

use glam::DVec3;

use crate::query::{check_move, check_pose, drop_cutter, stepping};
use crate::{CamError, CheckSettings, CuttingTool, DistanceField, Pose};

/// How [`avoid`] lifts a path (world units).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AvoidSettings {
    /// Clearance added above the drop-cutter height of a lifted point (> 0).
    pub clearance: f64,
    /// Spacing of the drop-cutter samples along a colliding move (> 0).
    pub spacing: f64,
    /// A coordinate along the tool axis at which the whole tool is clear of the part: drops
    /// start there, and retracts go there.
    pub safe_height: f64,
    /// How many times a lifted move that still collides is halved (new drop samples between)
    /// before it is replaced by a retract, a traverse at the safe height and a re-approach.
    pub max_refinements: u32,
}

impl AvoidSettings {
    /// Settings with the given clearance and safe height, samples every 0.5 mm and up to six
    /// refinements.
    pub fn new(clearance: f64, safe_height: f64) -> Self {
        Self {
            clearance,
            spacing: 0.5,
            safe_height,
            max_refinements: 6,
        }
    }

    fn validate(&self) -> Result<(), CamError> {
        for (name, v) in [("clearance", self.clearance), ("spacing", self.spacing)] {
            if !(v.is_finite() && v > 0.0) {
                return Err(CamError::invalid(
                    name,
                    format!("must be finite and > 0, got {v}"),
                ));
            }
        }
        if !self.safe_height.is_finite() {
            return Err(CamError::invalid("safe height", "must be finite"));
        }
        Ok(())
    }
}

/// A path after avoidance.
#[derive(Debug, Clone, PartialEq)]
pub struct AvoidedPath {
    /// Tip positions, world units, in order (straight moves between them).
    pub points: Vec<DVec3>,
    /// For each point: whether it was lifted above the planned path.
    pub lifted: Vec<bool>,
    /// How many planned moves collided.
    pub colliding_moves: usize,
    /// How many moves were replaced by retract – traverse – re-approach.
    pub retracts: usize,
    /// Whether every move of the result was re-checked clear.
    pub all_clear: bool,
}

/// Returns a collision-free alternative to the planned `path` (tip positions, one fixed `axis`):
/// moves that collide are sampled every [`AvoidSettings::spacing`], and each colliding sample is
/// lifted along the axis to its drop-cutter height plus the clearance; a lifted move that still
/// collides between samples is refined, then replaced by a retract to the safe height. Every
/// move of the result is checked again ([`AvoidedPath::all_clear`]).
///
/// Reports progress through `check.progress`, one step per planned move.
///
/// # Errors
/// [`CamError::Invalid`] for bad settings, a zero axis, a non-finite point, or two equal
/// points in a row (a move of zero length);
/// [`CamError::Cancelled`] when `check.progress` is cancelled.
pub fn avoid<F: DistanceField + ?Sized>(
    field: &F,
    tool: &CuttingTool,
    path: &[DVec3],
    axis: DVec3,
    check: &CheckSettings,
    s: &AvoidSettings,
) -> Result<AvoidedPath, CamError> {
    s.validate()?;
    let poses = path
        .iter()
        .map(|&p| Pose::new(p, axis))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(i) = path.windows(2).position(|w| w[0] == w[1]) {
        return Err(CamError::invalid(
            "path",
            format!("points {i} and {} are equal: a move of zero length", i + 1),
        ));
    }
    let Some(first) = poses.first() else {
        check.progress.report(1.0);
        return Ok(AvoidedPath {
            points: vec![],
            lifted: vec![],
            colliding_moves: 0,
            retracts: 0,
            all_clear: true,
        });
    };
    let a = first.axis;
    // Whether a planned point stays is decided as the moves through it are checked: a pose
    // that a move check cannot prove clear is lifted.
    let pose_check = stepping(check);
    let lift = |p: DVec3| -> (DVec3, bool) {
        if !check_pose(field, tool, &Pose { tip: p, axis: a }, &pose_check).collides {
            return (p, false);
        }
        let start = Pose {
            tip: p + a * (s.safe_height - p.dot(a)).max(0.0),
            axis: a,
        };
        let d = drop_cutter(field, tool, &start, p.dot(a), check);
        (d.tip + a * s.clearance, true)
    };
    let clear =
        |p: DVec3, q: DVec3| !check_move(field, tool, &Pose { tip: p, axis: a }, q, check).collides;

    let steps = check.progress.steps(poses.len() - 1);
    let mut out = vec![lift(poses[0].tip)];
    let mut colliding = 0;
    let mut retracts = 0;
    for w in poses.windows(2) {
        if !steps.step() {
            return Err(CamError::Cancelled);
        }
        let (p, q) = (w[0].tip, w[1].tip);
        let start = *out.last().expect("one point");
        if !start.1 && clear(p, q) {
            out.push((q, false));
            continue;
        }
        colliding += 1;
        let n = ((q - p).length() / s.spacing).ceil().max(1.0) as usize;
        let mut prev = start;
        for j in 1..=n {
            let next = lift(p.lerp(q, j as f64 / n as f64));
            retracts += link(
                &clear,
                &lift,
                prev,
                next,
                p,
                q,
                s,
                a,
                &mut out,
                s.max_refinements,
            );
            prev = next;
        }
    }
    let all_clear = out.windows(2).all(|w| clear(w[0].0, w[1].0));
    steps.finish();
    let (points, lifted) = out.into_iter().unzip();
    Ok(AvoidedPath {
        points,
        lifted,
        colliding_moves: colliding,
        retracts,
        all_clear,
    })
}

/// Appends the moves from `a` to `b` (both already lifted as needed) to `out`: directly when
/// clear, else through a lifted midpoint, else (after `depth` halvings) through the safe
/// height. Returns the number of retracts used.
#[allow(clippy::too_many_arguments)]
fn link(
    clear: &impl Fn(DVec3, DVec3) -> bool,
    lift: &impl Fn(DVec3) -> (DVec3, bool),
    a: (DVec3, bool),
    b: (DVec3, bool),
    p: DVec3,
    q: DVec3,
    s: &AvoidSettings,
    axis: DVec3,
    out: &mut Vec<(DVec3, bool)>,
    depth: u32,
) -> usize {
    if clear(a.0, b.0) {
        out.push(b);
        return 0;
    }
    // Climb first or descend last: the corner at the higher end's height, along the axis.
    let (ha, hb) = (a.0.dot(axis), b.0.dot(axis));
    let corner = if hb > ha {
        a.0 + axis * (hb - ha)
    } else {
        b.0 + axis * (ha - hb)
    };
    if (hb - ha).abs() > 1e-9 && clear(a.0, corner) && clear(corner, b.0) {
        out.push((corner, true));
        out.push(b);
        return 0;
    }
    if depth == 0 {
        let up = |x: DVec3| x + axis * (s.safe_height - x.dot(axis)).max(0.0);
        out.push((up(a.0), true));
        out.push((up(b.0), true));
        out.push(b);
        return 1;
    }
    // The planned point under the midpoint of the two lifted points.
    let m = 0.5 * (a.0 + b.0);
    let along = (q - p).normalize_or_zero();
    let planned = p + along * (m - p).dot(along);
    let mid = lift(planned);
    link(clear, lift, a, mid, p, q, s, axis, out, depth - 1)
        + link(clear, lift, mid, b, p, q, s, axis, out, depth - 1)
}
