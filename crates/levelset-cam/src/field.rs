//! What the queries need of a part: bounds of its signed distance.

use glam::DVec3;

/// A signed distance field (negative inside material, world units) that can bound its value.
///
/// Queries rely only on [`lower_bound`](Self::lower_bound) being a true lower bound of the
/// distance to the material, and on the distance being 1-Lipschitz (true of every distance
/// function): that is what makes them conservative.
pub trait DistanceField: Sync {
    /// A lower bound of the signed distance at `p`. `need` says what the caller wants to prove
    /// (that the distance is at least `need`): a field may stop refining once it can, or answer
    /// with the best bound it has (for example its band width, beyond which it knows nothing).
    fn lower_bound(&self, p: DVec3, need: f64) -> f64;

    /// An upper bound of the signed distance at `p` (`f64::INFINITY` when unknown), used to
    /// stop early once a collision is certain.
    fn upper_bound(&self, p: DVec3) -> f64;

    /// The field's best estimate of the distance at `p` (for a sampled field, its
    /// interpolation), between the two bounds. Used where a bound is too pessimistic to make
    /// progress, e.g. a tool sliding down beside a wall. Defaults to the lower bound.
    fn estimate(&self, p: DVec3) -> f64 {
        self.lower_bound(p, f64::NEG_INFINITY)
    }

    /// The exact signed distance at `p`, where the field can compute it (at a cost: e.g. from
    /// the mesh itself). Used only near contact, where bounds and estimates are too coarse.
    fn exact(&self, _p: DVec3) -> Option<f64> {
        None
    }

    /// The gradient of the estimate at `p` (not normalised), used only to judge a surface's
    /// slope. Defaults to central differences of [`estimate`](Self::estimate) over 0.02.
    fn gradient(&self, p: DVec3) -> DVec3 {
        let e = 0.02;
        let d = |v: DVec3| self.estimate(p + v * e) - self.estimate(p - v * e);
        DVec3::new(d(DVec3::X), d(DVec3::Y), d(DVec3::Z)) / (2.0 * e)
    }
}

impl<F: DistanceField + ?Sized> DistanceField for &F {
    fn lower_bound(&self, p: DVec3, need: f64) -> f64 {
        (**self).lower_bound(p, need)
    }
    fn upper_bound(&self, p: DVec3) -> f64 {
        (**self).upper_bound(p)
    }
    fn estimate(&self, p: DVec3) -> f64 {
        (**self).estimate(p)
    }
    fn exact(&self, p: DVec3) -> Option<f64> {
        (**self).exact(p)
    }
    fn gradient(&self, p: DVec3) -> DVec3 {
        (**self).gradient(p)
    }
}
