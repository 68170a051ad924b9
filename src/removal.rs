//! Material removal: the volume a cutter sweeps along straight moves, taken from a grid.

use crate::ffi::{BodyPart, Clip, GridAxis, SweepOp, SweptMove};
use crate::{Axis, DVec3, Error, LevelSetGrid, Result};
use levelset_cam::{Cutter, Pose};

/// What a removal took from a grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Removal {
    /// Removed volume, world units³ (mm³ for parts in mm): the change of the grid's smeared
    /// inside volume (each voxel counted by a one-voxel linear ramp of its value) over the
    /// leaves the tool reached.
    pub volume: f64,
    /// The number of moves swept.
    pub moves: usize,
    /// Leaves (8³ voxels) whose values changed.
    pub leaves_changed: u64,
}

impl LevelSetGrid {
    /// Removes what `cutter`'s body (cutter and shank up to its stick-out, no holder) sweeps
    /// along straight tip moves `(start pose, end tip)` (world frame, the axis fixed per
    /// move), in place: the grid becomes max(φ, −d) with d the exact signed distance to the
    /// union of the swept bodies, evaluated in the band only where the grid has material.
    /// All moves of one call are one sweep (each leaf is visited once with the moves that
    /// reach it), so long files are cheaper in few calls than move by move.
    ///
    /// ```
    /// use levelset_grid::{Cutter, DVec3, LevelSetGrid, Pose};
    /// let mut stock = LevelSetGrid::cuboid(DVec3::splat(-20.0), DVec3::splat(20.0), 0.2, 3.0)?;
    /// let ball: Cutter = "ball:6:30".parse()?;
    /// // A pass 1.5 mm deep across the top face, 50 mm long (overhanging the 40 mm box).
    /// let start = Pose::new(DVec3::new(-25.0, 0.0, 18.5), DVec3::Z)?;
    /// let cut = stock.remove_swept(&ball, &[(start, DVec3::new(25.0, 0.0, 18.5))])?;
    /// assert!((cut.volume - 221.11).abs() < 0.01 * 221.11);
    /// # Ok::<(), levelset_grid::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a move with a non-finite end or of zero length (naming
    /// the move) and for more than 2³² moves; [`Error::OutOfMemory`] when the moves' boxes
    /// span more than 2²⁶ leaves. On any error the grid's values are as before the call.
    pub fn remove_swept(&mut self, cutter: &Cutter, moves: &[(Pose, DVec3)]) -> Result<Removal> {
        sweep(self, cutter, moves, SweepOp::Remove, None)
    }
}

/// Every move must have a finite end and a non-zero length.
pub(crate) fn require_moves(moves: &[(Pose, DVec3)]) -> Result<()> {
    match moves
        .iter()
        .position(|(p, q)| !q.is_finite() || (*q - p.tip).length() == 0.0)
    {
        Some(i) => Err(Error::param(
            "move",
            format!("move {i} has zero length or a non-finite end"),
        )),
        None => Ok(()),
    }
}

/// Sweeps `cutter` along `moves` through `grid`: removes or adds the swept bodies, only their
/// parts below `clip` (axis, coordinate) when given.
pub(crate) fn sweep(
    grid: &mut LevelSetGrid,
    cutter: &Cutter,
    moves: &[(Pose, DVec3)],
    op: SweepOp,
    clip: Option<(Axis, f64)>,
) -> Result<Removal> {
    if u32::try_from(moves.len()).is_err() {
        return Err(Error::param("moves", "more than 2^32 moves in one call"));
    }
    require_moves(moves)?;
    if moves.is_empty() {
        return Ok(Removal {
            volume: 0.0,
            moves: 0,
            leaves_changed: 0,
        });
    }
    let body: Vec<BodyPart> = cutter
        .body()
        .iter()
        .map(|c| BodyPart {
            core_radius: c.core_radius,
            t0: c.t0,
            t1: c.t1,
            offset: c.offset,
        })
        .collect();
    let sweeps: Vec<SweptMove> = moves
        .iter()
        .map(|(p, q)| SweptMove {
            start: p.tip.into(),
            end: (*q).into(),
            axis: p.axis.into(),
        })
        .collect();
    let (axis, below) = clip.map_or((GridAxis::Z, f64::INFINITY), |(a, c)| (a.into(), c));
    let r = grid
        .inner
        .sweep_tool(&body, &sweeps, op, Clip { axis, below })?;
    Ok(Removal {
        volume: r.volume,
        moves: moves.len(),
        leaves_changed: r.leaves,
    })
}
