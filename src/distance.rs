//! [`DistanceVolume`]: a grid's values copied once into Rust memory, for the tool queries of
//! `levelset-cam`, which sample the field millions of times per second with bounds on its
//! interpolation error (no FFI call per sample).

use glam::{DVec3, IVec3};
use levelset_cam::DistanceField;
use rayon::prelude::*;

use crate::{Error, ExactDistance, LevelSetGrid, Result};

const OUTSIDE: u32 = u32::MAX;
const INSIDE: u32 = u32::MAX - 1;

/// A read-only copy of a level set's values: its leaves (8³ voxels each) and a dense table of
/// its 8³ regions over their bounding box, each a leaf, the inside or the outside.
///
/// Its [`DistanceField`] bounds are rigorous for a grid whose active values are exact distances
/// (meshToLevelSet's are): outside the material the distance is semiconcave (its Hessian is at
/// most 1/d), so trilinear interpolation overestimates it by at most h²·Σ fₐ(1 − fₐ) / (2 d)
/// (fₐ the fractional position in the cell, d a lower bound of the distance over the cell); the
/// lower bound subtracts that. Where the cell touches the surface, the Lipschitz bound
/// maxᵢ(φᵢ − |p − xᵢ|) over the cell's corners is used instead. Beyond the band a point reads
/// the background, which is a lower bound of its distance.
pub struct DistanceVolume {
    h: f64,
    origins: Vec<IVec3>,
    background: f32,
    origin: IVec3,
    dims: IVec3,
    table: Vec<u32>,
    values: Vec<f32>,
}

impl std::fmt::Debug for DistanceVolume {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DistanceVolume")
            .field("voxel_size", &self.h)
            .field("background", &self.background)
            .field("leaves", &(self.values.len() / 512))
            .finish()
    }
}

impl DistanceVolume {
    /// Copies the grid's values (two FFI calls for the leaves, two for the tiles).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a grid whose background is not finite and positive or
    /// whose regions' bounding box is too large for a table (more than 2³² regions).
    pub fn new(grid: &LevelSetGrid) -> Result<Self> {
        let background = grid.background();
        if !(background.is_finite() && background > 0.0) {
            return Err(Error::param(
                "grid",
                format!("a level set needs a finite positive background, got {background}"),
            ));
        }
        let (origins, values, tiles) = grid.inner.export()?;

        let region = |i: i32, j: i32, k: i32| IVec3::new(i >> 3, j >> 3, k >> 3);
        let (mut lo, mut hi) = (IVec3::MAX, IVec3::MIN);
        for o in &origins {
            let r = region(o.i, o.j, o.k);
            lo = lo.min(r);
            hi = hi.max(r);
        }
        let inside: Vec<_> = tiles.iter().filter(|t| t.value < 0.0).collect();
        for t in &inside {
            let m = t.min;
            lo = lo.min(region(m.i, m.j, m.k));
            hi = hi.max(region(m.i + t.size - 1, m.j + t.size - 1, m.k + t.size - 1));
        }
        if lo.x > hi.x {
            lo = IVec3::ZERO;
            hi = IVec3::splat(-1);
        }
        let dims = hi - lo + IVec3::ONE;
        let cells = dims.as_i64vec3();
        let count = cells.x.max(0) * cells.y.max(0) * cells.z.max(0);
        if count > i64::from(u32::MAX - 2) {
            return Err(Error::param(
                "grid",
                format!("its {count} regions of 8³ voxels are too many for a distance table"),
            ));
        }
        let mut v = Self {
            h: grid.voxel_size(),
            origins: origins.iter().map(|o| IVec3::new(o.i, o.j, o.k)).collect(),
            background,
            origin: lo,
            dims,
            table: vec![OUTSIDE; count as usize],
            values,
        };
        for t in inside {
            let m = region(t.min.i, t.min.j, t.min.k);
            let s = (t.size >> 3).max(1);
            for x in m.x..m.x + s {
                for y in m.y..m.y + s {
                    for z in m.z..m.z + s {
                        let at = v.slot(IVec3::new(x, y, z)).expect("tile inside the table");
                        v.table[at] = INSIDE;
                    }
                }
            }
        }
        for (n, o) in origins.iter().enumerate() {
            let at = v
                .slot(region(o.i, o.j, o.k))
                .expect("leaf inside the table");
            v.table[at] = n as u32;
        }
        Ok(v)
    }

    /// Replaces every stored outside value (positive, in a leaf) by the exact distance to the
    /// mesh, capped at the background. meshToVolume computes the first voxels around the
    /// surface exactly but propagates the rest of a wide band from the neighbours' closest
    /// triangles, which can overestimate (measured: up to 0.84 mm at 1 mm voxels on a part
    /// with bores); exact values make the bounds rigorous again. Inside values keep their sign
    /// and value. Cost: one hierarchy query per outside voxel, in parallel.
    pub fn correct_exterior(&mut self, exact: &ExactDistance) {
        let (h, bg) = (self.h, self.background);
        self.values
            .par_chunks_mut(512)
            .zip(self.origins.par_iter())
            .for_each(|(leaf, origin)| {
                for (n, v) in leaf.iter_mut().enumerate() {
                    if *v > 0.0 {
                        let ijk = *origin
                            + IVec3::new((n >> 6) as i32, ((n >> 3) & 7) as i32, (n & 7) as i32);
                        let d = exact.distance(ijk.as_dvec3() * h);
                        // Rounded down to f32, so that it stays a lower bound.
                        *v = ((d as f32) * (1.0 - f32::EPSILON)).min(bg);
                    }
                }
            });
    }

    fn slot(&self, r: IVec3) -> Option<usize> {
        let d = r - self.origin;
        if d.cmplt(IVec3::ZERO).any() || d.cmpge(self.dims).any() {
            return None;
        }
        Some(
            ((d.x as usize * self.dims.y as usize) + d.y as usize) * self.dims.z as usize
                + d.z as usize,
        )
    }

    /// The stored value at voxel (i, j, k), world units (±background where nothing is stored).
    pub fn value(&self, ijk: IVec3) -> f32 {
        let r = IVec3::new(ijk.x >> 3, ijk.y >> 3, ijk.z >> 3);
        match self.slot(r).map(|s| self.table[s]) {
            None | Some(OUTSIDE) => self.background,
            Some(INSIDE) => -self.background,
            Some(leaf) => {
                let l = ijk & IVec3::splat(7);
                self.values[leaf as usize * 512 + (64 * l.x + 8 * l.y + l.z) as usize]
            }
        }
    }

    /// Voxel size h, world units.
    pub fn voxel_size(&self) -> f64 {
        self.h
    }

    /// The background: the largest distance the volume resolves, world units.
    pub fn background(&self) -> f64 {
        f64::from(self.background)
    }

    /// Memory held, bytes.
    pub fn memory_bytes(&self) -> u64 {
        (self.values.len() * 4 + self.table.len() * 4) as u64
    }

    /// The eight corners around index-space point `q`: the fractions within the cell, and the
    /// values in BoxSampler's order (v[i][j][k] at the lowest corner + (i, j, k)).
    fn corners(&self, q: DVec3) -> Option<(DVec3, [[[f32; 2]; 2]; 2])> {
        // Also false for NaN: converting such coordinates to i32 would be meaningless.
        let in_range = q.abs().max_element() < f64::from(1u32 << 30);
        if !in_range {
            return None;
        }
        // floor by conversion and compare: baseline x86-64 has no rounding instruction, and
        // `floor` is a library call there.
        let t = q.as_ivec3();
        let base = t - IVec3::select(q.cmplt(t.as_dvec3()), IVec3::ONE, IVec3::ZERO);
        let f = q - base.as_dvec3();
        let mut v = [[[0f32; 2]; 2]; 2];
        let l = base & IVec3::splat(7);
        if l.cmplt(IVec3::splat(7)).all() {
            // All eight corners in one region (two cases in three): one table look-up.
            let region = IVec3::new(base.x >> 3, base.y >> 3, base.z >> 3);
            let value = match self.slot(region).map(|s| self.table[s]) {
                None | Some(OUTSIDE) => self.background,
                Some(INSIDE) => -self.background,
                Some(leaf) => {
                    let at = leaf as usize * 512 + (64 * l.x + 8 * l.y + l.z) as usize;
                    let b = &self.values[at..at + 74];
                    return Some((
                        f,
                        [
                            [[b[0], b[1]], [b[8], b[9]]],
                            [[b[64], b[65]], [b[72], b[73]]],
                        ],
                    ));
                }
            };
            return Some((f, [[[value; 2]; 2]; 2]));
        }
        for (i, vi) in v.iter_mut().enumerate() {
            for (j, vj) in vi.iter_mut().enumerate() {
                for (k, vk) in vj.iter_mut().enumerate() {
                    *vk = self.value(base + IVec3::new(i as i32, j as i32, k as i32));
                }
            }
        }
        Some((f, v))
    }

    /// Index-space coordinates of a world point, as OpenVDB's scale map computes them (times
    /// 1 / h).
    fn index(&self, p: DVec3) -> DVec3 {
        p * (1.0 / self.h)
    }

    /// Trilinear sample at a world point (OpenVDB's BoxSampler on the same values), world
    /// units; the background far outside, NaN for a non-finite point.
    pub fn sample(&self, p: DVec3) -> f64 {
        if !p.is_finite() {
            return f64::NAN;
        }
        match self.corners(self.index(p)) {
            Some((f, v)) => f64::from(trilinear(&v, f)),
            None => self.background(),
        }
    }
}

/// BoxSampler::trilinearInterpolation, in the same order of operations: the difference in
/// f32, scaled by the weight in f64, added back in f32.
fn trilinear(v: &[[[f32; 2]; 2]; 2], f: DVec3) -> f32 {
    let lerp = |a: f32, b: f32, t: f64| a + (f64::from(b - a) * t) as f32;
    let (u, w, t) = (f.x, f.y, f.z);
    let x0 = lerp(
        lerp(v[0][0][0], v[0][0][1], t),
        lerp(v[0][1][0], v[0][1][1], t),
        w,
    );
    let x1 = lerp(
        lerp(v[1][0][0], v[1][0][1], t),
        lerp(v[1][1][0], v[1][1][1], t),
        w,
    );
    lerp(x0, x1, u)
}

/// The best of the corners' Lipschitz bounds at fraction `f` of a cell of size `h`: the
/// distance changes by at most the distance moved.
fn corner_bound(corners: &[f32], f: DVec3, h: f64) -> f64 {
    let mut best = f64::NEG_INFINITY;
    for (n, &x) in corners.iter().enumerate() {
        let corner = DVec3::new((n >> 2) as f64, ((n >> 1) & 1) as f64, (n & 1) as f64);
        best = best.max(f64::from(x) - ((f - corner) * h).length());
    }
    best
}

/// Rounding of f32 values and of the sampling arithmetic, relative to the band.
const ROUNDING: f64 = 1e-5;

impl DistanceField for DistanceVolume {
    fn lower_bound(&self, p: DVec3, _need: f64) -> f64 {
        let Some((f, v)) = self.corners(self.index(p)) else {
            return if p.is_finite() {
                self.background()
            } else {
                f64::NEG_INFINITY
            };
        };
        let flat = v.as_flattened().as_flattened();
        let min = flat.iter().fold(f32::INFINITY, |m, &x| m.min(x));
        let bg = self.background;
        if min >= bg {
            return self.background();
        }
        let interp = f64::from(trilinear(&v, f));
        let h = self.h;
        let d_min = f64::from(min) - 0.866_025_404 * h;
        let slack = ROUNDING * f64::from(bg).max(1.0);
        if d_min > 0.0 {
            let q = h * h * (f.x * (1.0 - f.x) + f.y * (1.0 - f.y) + f.z * (1.0 - f.z));
            let curved = interp - q / (2.0 * d_min);
            // The curvature bound degrades as the cell nears the surface (d_min → 0): the
            // corners' Lipschitz bound, always valid, then does better.
            let bound = if curved < interp - 0.25 * h {
                curved.max(corner_bound(flat, f, h))
            } else {
                curved
            };
            return (bound - slack).min(self.background());
        }
        corner_bound(flat, f, h) - slack
    }

    fn estimate(&self, p: DVec3) -> f64 {
        self.sample(p)
    }

    /// The trilinear interpolant's own gradient: one look-up instead of six samples.
    fn gradient(&self, p: DVec3) -> DVec3 {
        let Some((f, v)) = self.corners(self.index(p)) else {
            return DVec3::ZERO;
        };
        let v = v.map(|a| a.map(|b| b.map(f64::from)));
        let lerp = |a: f64, b: f64, t: f64| a + (b - a) * t;
        // Along each axis: the difference of the two opposite faces, interpolated over them.
        let face = |g: &dyn Fn(usize, usize, usize) -> f64, u: f64, w: f64| {
            let dx = |i: usize, j: usize| g(1, i, j) - g(0, i, j);
            lerp(lerp(dx(0, 0), dx(0, 1), w), lerp(dx(1, 0), dx(1, 1), w), u)
        };
        let gx = face(&|k, i, j| v[k][i][j], f.y, f.z);
        let gy = face(&|k, i, j| v[i][k][j], f.x, f.z);
        let gz = face(&|k, i, j| v[i][j][k], f.x, f.y);
        DVec3::new(gx, gy, gz) / self.h
    }

    fn upper_bound(&self, p: DVec3) -> f64 {
        let Some((f, v)) = self.corners(self.index(p)) else {
            return f64::INFINITY;
        };
        let mut best = f64::INFINITY;
        for (n, &x) in v.as_flattened().as_flattened().iter().enumerate() {
            // An outside value at the background only bounds the distance from below.
            if x < self.background {
                let corner = DVec3::new((n >> 2) as f64, ((n >> 1) & 1) as f64, (n & 1) as f64);
                best = best.min(f64::from(x) + ((f - corner) * self.h).length());
            }
        }
        best
    }
}
