//! [`CollisionModel`]: a part's distances out to where a tool and its holder need them, and the
//! batch queries of a hybrid cell on it (pose checks, move checks, drop-cutter, avoidance).

use glam::{DVec2, DVec3};
use levelset_cam::{
    AvoidSettings, AvoidedPath, CheckSettings, CuttingTool, DistanceField, DropResult, MoveVerdict,
    Pose, Verdict,
};
use rayon::prelude::*;

use crate::{
    BuildSettings, DistanceVolume, Error, ExactDistance, LevelSetGrid, Progress, Result,
    TriangleMesh,
};

/// Margin beyond the tool's radius that the distances reach, world units: clearances up to it
/// are resolved by the fine grid itself.
pub const COLLISION_MARGIN: f64 = 1.0;

/// How [`CollisionModel::for_tool`] builds its grids.
#[derive(Debug, Clone, PartialEq)]
pub struct CollisionSettings {
    /// Voxel size of the fine grid (the cutter's), world units.
    pub voxel_size: f64,
    /// Voxel size of the coarse grid (the holder's and far distances'), world units; `None`
    /// for no coarse grid.
    pub coarse_voxel_size: Option<f64>,
    /// Progress reports and cancellation of the build: the fine grid to 0.6, the coarse one
    /// to 0.9, then the exact distances.
    pub progress: Progress,
}

impl CollisionSettings {
    /// A fine grid of voxel size `h` and a coarse one of max(1 mm, 5·h).
    pub fn new(h: f64) -> Self {
        Self {
            voxel_size: h,
            coarse_voxel_size: Some((5.0 * h).max(1.0)),
            progress: Progress::default(),
        }
    }
}

/// A part prepared for tool queries: a fine distance volume whose exterior band reaches the
/// cutter's radius plus [`COLLISION_MARGIN`], and optionally a coarse one reaching the radius
/// of the sphere around the holder (or the cutter) plus the margin. Both are copies of level sets built for this (their values are exact
/// distances to the mesh at voxel centres), so every query is conservative: see
/// [`DistanceVolume`] for the bounds and `levelset_cam` for the queries.
///
/// ```
/// use levelset_grid::{CollisionModel, CollisionSettings, CuttingTool, Pose, TriangleMesh};
/// use levelset_grid::levelset_cam::CheckSettings;
/// use glam::{DVec3, Vec3};
/// let part = TriangleMesh::cylinder(Vec3::ZERO, 10.0, 10.0, 128)?; // top face at z = 10
/// let tool = CuttingTool::new("ball:6:30".parse()?, Some("20:40".parse()?));
/// let model = CollisionModel::for_tool(&part, &tool, &CollisionSettings::new(0.25))?;
/// let poses = [
///     Pose::new(DVec3::new(0.0, 0.0, 10.5), DVec3::Z)?, // 0.5 above the top
///     Pose::new(DVec3::new(0.0, 0.0, 9.5), DVec3::Z)?,  // 0.5 into it
/// ];
/// let v = model.check(&tool, &poses, &CheckSettings { clearance_accuracy: 0.1, ..Default::default() })?;
/// assert!(!v[0].collides && (v[0].clearance - 0.5).abs() < 0.06);
/// assert!(v[1].collides);
/// # Ok::<(), levelset_grid::Error>(())
/// ```
#[derive(Debug)]
pub struct CollisionModel {
    fine: DistanceVolume,
    coarse: Option<DistanceVolume>,
    exact: Option<ExactDistance>,
}

/// How far the coarse volume's distances reach: the radius of the sphere around the holder
/// (or the cutter's body) at its middle, so that a tool far from the part is cleared by one
/// look-up per part.
fn coarse_reach(tool: &CuttingTool) -> f64 {
    let cutter = 0.5 * tool.cutter.stick_out + tool.cutter.radius();
    let holder = tool
        .holder
        .map_or(0.0, |h| (0.5 * h.diameter).hypot(0.5 * h.height));
    cutter.max(holder).max(tool.max_radius())
}

fn band_needed(radius: f64, h: f64) -> f64 {
    ((radius + COLLISION_MARGIN) / h).ceil() + 1.0
}

impl CollisionModel {
    /// Builds the grids for `tool` from a mesh: two meshToLevelSet builds with wide exterior
    /// bands, the coarse one corrected to exact distances ([`DistanceVolume::correct_exterior`]),
    /// and the mesh's distance hierarchy for exact estimates near contact.
    ///
    /// # Errors
    /// As [`LevelSetGrid::from_mesh`] (so [`Error::Cancelled`] when `settings.progress` is
    /// cancelled).
    pub fn for_tool(
        mesh: &TriangleMesh,
        tool: &CuttingTool,
        settings: &CollisionSettings,
    ) -> Result<Self> {
        let h = settings.voxel_size;
        let progress = &settings.progress;
        let fine = LevelSetGrid::from_mesh(
            mesh,
            &BuildSettings::new(h)
                .exterior(band_needed(tool.cutter.radius(), h))
                .progress(progress.span(0.0, 0.6)),
        )?;
        let coarse = match settings.coarse_voxel_size {
            Some(hc) if tool.max_radius() + COLLISION_MARGIN > fine.background() as f64 => {
                Some(LevelSetGrid::from_mesh(
                    mesh,
                    &BuildSettings::new(hc)
                        .exterior(band_needed(coarse_reach(tool), hc))
                        .progress(progress.span(0.6, 0.9)),
                )?)
            }
            _ => None,
        };
        if progress.is_cancelled() {
            return Err(Error::Cancelled);
        }
        let exact = ExactDistance::new(mesh)?;
        let mut model = Self::from_grids(&fine, None)?;
        if let Some(c) = &coarse {
            let mut v = DistanceVolume::new(c)?;
            v.correct_exterior(&exact);
            model.coarse = Some(v);
        }
        model.exact = Some(exact);
        progress.report(1.0);
        Ok(model)
    }

    /// The model of the built-in [demo part](LevelSetGrid::demo_part) for `tool`: its
    /// primitives built with bands reaching the cutter (fine grid, voxel `h`) and the holder
    /// (1 mm grid). A CSG keeps true distances there, through the holes too, where a narrow
    /// band widened by fast sweeping would read about 0.02 mm short.
    ///
    /// # Errors
    /// As [`LevelSetGrid::demo_part_with_band`].
    pub fn for_demo_part(tool: &CuttingTool, h: f64) -> Result<Self> {
        let fine = LevelSetGrid::demo_part_with_band(h, band_needed(tool.cutter.radius(), h))?;
        let hc = (5.0 * h).max(1.0);
        let coarse = LevelSetGrid::demo_part_with_band(hc, band_needed(coarse_reach(tool), hc))?;
        Self::from_grids(&fine, Some(&coarse))
    }

    /// A model over existing grids (the coarse one optional), e.g. a partial part's.
    ///
    /// # Errors
    /// As [`DistanceVolume::new`].
    pub fn from_grids(fine: &LevelSetGrid, coarse: Option<&LevelSetGrid>) -> Result<Self> {
        Ok(Self {
            fine: DistanceVolume::new(fine)?,
            coarse: coarse.map(DistanceVolume::new).transpose()?,
            exact: None,
        })
    }

    /// How far from the part distances are known, world units (the larger band).
    pub fn reach(&self) -> f64 {
        self.coarse
            .as_ref()
            .map_or(0.0, DistanceVolume::background)
            .max(self.fine.background())
    }

    /// Memory of both volumes, bytes.
    pub fn memory_bytes(&self) -> u64 {
        self.fine.memory_bytes() + self.coarse.as_ref().map_or(0, DistanceVolume::memory_bytes)
    }

    /// The fine volume.
    pub fn fine(&self) -> &DistanceVolume {
        &self.fine
    }

    /// Whether the distances reach far enough for `tool`: the fine band must cover the
    /// cutter's radius, and one of the bands the holder's.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the distance needed and the one available.
    pub fn require_reach(&self, tool: &CuttingTool) -> Result<()> {
        let need = tool.cutter.radius() + COLLISION_MARGIN / 2.0;
        if self.fine.background() < need {
            return Err(Error::param(
                "grid band",
                format!(
                    "the grid knows distances up to {:.3} mm, the cutter needs {need:.3} mm: build the grid with an exterior band of at least {} voxels",
                    self.fine.background(),
                    band_needed(tool.cutter.radius(), self.fine.voxel_size())
                ),
            ));
        }
        let holder = tool.max_radius() + COLLISION_MARGIN / 2.0;
        if self.reach() < holder {
            return Err(Error::param(
                "grid band",
                format!(
                    "the grids know distances up to {:.3} mm, the holder needs {holder:.3} mm: add a coarse grid with a wider band",
                    self.reach()
                ),
            ));
        }
        Ok(())
    }

    /// Checks a batch of poses in parallel, reporting through `settings.progress`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] when the distances do not reach far enough for the tool
    /// ([`require_reach`](Self::require_reach)); [`Error::Cancelled`].
    pub fn check(
        &self,
        tool: &CuttingTool,
        poses: &[Pose],
        settings: &CheckSettings,
    ) -> Result<Vec<Verdict>> {
        self.require_reach(tool)?;
        // Poses near each other read the same voxels: checked in that order, they find them
        // in cache.
        let order = by_locality(poses.iter().map(|p| p.tip), 8.0 * self.fine.voxel_size());
        let verdicts = in_batches(&order, 64, &settings.progress, |&i| {
            levelset_cam::check_pose(self, tool, &poses[i], settings)
        })?;
        let mut out = vec![None; poses.len()];
        for (&i, v) in order.iter().zip(verdicts) {
            out[i] = Some(v);
        }
        Ok(out
            .into_iter()
            .map(|v| v.expect("every pose checked"))
            .collect())
    }

    /// Checks straight moves `(from, to)` of the tip (axis fixed per move) in parallel,
    /// reporting through `settings.progress`.
    ///
    /// # Errors
    /// As [`check`](Self::check), and [`Error::InvalidParameter`] for a move of zero length or
    /// with a non-finite end (naming the move).
    pub fn check_moves(
        &self,
        tool: &CuttingTool,
        moves: &[(Pose, DVec3)],
        settings: &CheckSettings,
    ) -> Result<Vec<MoveVerdict>> {
        self.require_reach(tool)?;
        crate::removal::require_moves(moves)?;
        in_batches(moves, 1, &settings.progress, |(p, q)| {
            levelset_cam::check_move(self, tool, p, *q, settings)
        })
    }

    /// Drop-cutter along +z at each (x, y): the lowest gouge-free tip position from
    /// `start_z` down to `floor_z`, in parallel, reporting through `settings.progress`.
    ///
    /// # Errors
    /// As [`check`](Self::check), and [`Error::InvalidParameter`] for non-finite input.
    pub fn drop(
        &self,
        tool: &CuttingTool,
        xy: &[DVec2],
        start_z: f64,
        floor_z: f64,
        settings: &CheckSettings,
    ) -> Result<Vec<DropResult>> {
        self.require_reach(tool)?;
        if !(start_z.is_finite() && floor_z.is_finite()) || xy.iter().any(|p| !p.is_finite()) {
            return Err(Error::param(
                "drop points",
                "need finite coordinates and heights",
            ));
        }
        in_batches(xy, 16, &settings.progress, |p| {
            let start = Pose {
                tip: DVec3::new(p.x, p.y, start_z.max(floor_z)),
                axis: DVec3::Z,
            };
            levelset_cam::drop_cutter(self, tool, &start, floor_z, settings)
        })
    }

    /// A collision-free alternative to a planned path (see [`levelset_cam::avoid`]),
    /// reporting through `check.progress`.
    ///
    /// # Errors
    /// As [`check`](Self::check), and the avoidance's own errors for bad settings.
    pub fn avoid(
        &self,
        tool: &CuttingTool,
        path: &[DVec3],
        axis: DVec3,
        check: &CheckSettings,
        settings: &AvoidSettings,
    ) -> Result<AvoidedPath> {
        self.require_reach(tool)?;
        Ok(levelset_cam::avoid(
            self, tool, path, axis, check, settings,
        )?)
    }
}

/// The indices of `points` in Morton order of the cells of size `cell` that hold them, so that
/// points near each other come near each other in the order.
fn by_locality(points: impl Iterator<Item = DVec3>, cell: f64) -> Vec<usize> {
    // Spreads the low 21 bits of x to every third bit.
    fn spread(x: u64) -> u64 {
        let mut x = x & 0x1f_ffff;
        x = (x | x << 32) & 0x1f_0000_0000_ffff;
        x = (x | x << 16) & 0x1f_0000_ff00_00ff;
        x = (x | x << 8) & 0x100f_00f0_0f00_f00f;
        x = (x | x << 4) & 0x10c3_0c30_c30c_30c3;
        (x | x << 2) & 0x1249_2492_4924_9249
    }
    let mut keyed: Vec<(u64, usize)> = points
        .enumerate()
        .map(|(i, p)| {
            // Wrapping to 21 bits a coordinate only costs locality, never correctness.
            let q = (p / cell).floor().as_i64vec3();
            let key = spread(q.x as u64) | spread(q.y as u64) << 1 | spread(q.z as u64) << 2;
            (key, i)
        })
        .collect();
    keyed.par_sort_unstable();
    keyed.into_iter().map(|(_, i)| i).collect()
}

/// `f` over `items` in parallel, in chunks of `chunk` (one progress step and cancellation check
/// each: per item, the shared counter would cost more than a quick query), in order.
fn in_batches<T: Sync, R: Send>(
    items: &[T],
    chunk: usize,
    progress: &Progress,
    f: impl Fn(&T) -> R + Sync,
) -> Result<Vec<R>> {
    let steps = progress.steps(items.len().div_ceil(chunk));
    let parts = items
        .par_chunks(chunk)
        .map(|c| {
            if steps.is_cancelled() {
                return Err(Error::Cancelled);
            }
            let out: Vec<R> = c.iter().map(&f).collect();
            steps.step();
            Ok(out)
        })
        .collect::<Result<Vec<_>>>()?;
    steps.finish();
    Ok(parts.into_iter().flatten().collect())
}

impl DistanceField for CollisionModel {
    fn lower_bound(&self, p: DVec3, need: f64) -> f64 {
        let fine_bg = self.fine.background();
        let Some(coarse) = &self.coarse else {
            return self.fine.lower_bound(p, need);
        };
        if need > fine_bg {
            // Beyond the fine band: only the coarse volume can prove it.
            let lc = coarse.lower_bound(p, need);
            if lc >= need || lc >= fine_bg {
                return lc;
            }
            // Within the fine band the fine volume decides: the coarse band's values are less
            // exact (see the type's docs).
            return self.fine.lower_bound(p, need);
        }
        let lf = self.fine.lower_bound(p, need);
        if lf >= fine_bg * 0.999 {
            // Saturated: the fine volume only knows the point is beyond its band.
            lf.max(coarse.lower_bound(p, need))
        } else {
            lf
        }
    }

    fn upper_bound(&self, p: DVec3) -> f64 {
        self.fine.upper_bound(p)
    }

    fn estimate(&self, p: DVec3) -> f64 {
        let e = self.fine.estimate(p);
        match &self.coarse {
            Some(c) if e >= self.fine.background() * 0.999 => e.max(c.estimate(p)),
            _ => e,
        }
    }

    fn gradient(&self, p: DVec3) -> DVec3 {
        // Zero where the fine volume is constant: beyond its band.
        let g = self.fine.gradient(p);
        match &self.coarse {
            Some(c) if g == DVec3::ZERO => c.gradient(p),
            _ => g,
        }
    }

    /// Where two faces meet, trilinear interpolation underestimates the distance, and a tool
    /// sliding past an edge would stop early: a model built from a mesh answers exactly there
    /// (the sign from the grid).
    fn exact(&self, p: DVec3) -> Option<f64> {
        let x = self.exact.as_ref()?;
        // The fine volume's upper bound limits the search; where it does not hold (a point
        // inside, or beyond the band) the full search answers.
        let ub = self.fine.upper_bound(p).abs() + 1e-4;
        let d = x.distance_within(p, ub).unwrap_or_else(|| x.distance(p));
        Some(d.copysign(self.fine.estimate(p)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locality_order_is_a_permutation_that_keeps_cells_together() {
        // Two cells' points interleaved, and a far point first.
        let pts = [
            DVec3::splat(1e7),
            DVec3::new(0.1, 0.2, 0.3),
            DVec3::new(5.1, 0.2, 0.3),
            DVec3::new(0.4, 0.5, 0.6),
            DVec3::new(5.4, 0.5, 0.6),
            DVec3::new(-3.0, 0.5, 0.6),
        ];
        let order = by_locality(pts.iter().copied(), 1.0);
        let mut sorted = order.clone();
        sorted.sort_unstable();
        assert_eq!(sorted, (0..pts.len()).collect::<Vec<_>>());
        let at = |i: usize| order.iter().position(|&j| j == i).unwrap();
        assert_eq!(at(1).abs_diff(at(3)), 1);
        assert_eq!(at(2).abs_diff(at(4)), 1);
    }
}
