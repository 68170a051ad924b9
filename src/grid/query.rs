//! Point queries of a [`LevelSetGrid`]: stored values, trilinear samples, gradients and
//! normals in batches (one FFI crossing each), the active voxels, and the surface's extent.

use glam::{DVec3, IVec3};

use crate::ffi::{point_kernel, vector_kernels_available, PointKernel};
#[cfg(doc)]
use crate::Error;
use crate::{Axis, LevelSetGrid, Result};

/// Unit normals at a batch of points, with the gradient's length as a quality figure (see
/// [`LevelSetGrid::normals`]).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SurfaceNormals {
    /// Unit outward normals, world frame; `DVec3::ZERO` where the gradient is zero.
    pub normals: Vec<DVec3>,
    /// |∇φ| per point (dimensionless, ≈ 1 on a good band).
    pub magnitudes: Vec<f64>,
}

impl LevelSetGrid {
    /// Whether batches of point queries ([`sample`](Self::sample),
    /// [`gradients`](Self::gradients), [`normals`](Self::normals)) take the AVX-512 kernels in
    /// this process: false when the crate was built without them (they are built with GCC on
    /// x86-64 only), on a CPU without AVX-512 F and VL, or with the environment variable
    /// `LEVELSET_GRID_SCALAR` set (to anything but `0`). Either way the results are the same
    /// bit for bit; only the speed differs.
    pub fn vector_kernels_active() -> bool {
        point_kernel() == PointKernel::Auto && vector_kernels_available()
    }

    /// Stored values at voxel indices (active or not), world units. One FFI call per batch.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn values_at(&self, ijk: &[IVec3]) -> Result<Vec<f32>> {
        self.inner.values_at(ijk)
    }

    /// Trilinear samples of the distance at world points, world units: OpenVDB's
    /// `BoxSampler`, bit for bit. Runs in parallel (TBB), one FFI call for the batch,
    /// vectorized where the CPU has AVX-512 (as [`gradients`](Self::gradients)). A non-finite
    /// point gives NaN.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn sample(&self, points: &[DVec3]) -> Result<Vec<f64>> {
        let mut out = vec![0f64; points.len()];
        self.inner.sample_into(points, &mut out, point_kernel())?;
        Ok(out)
    }

    /// Gradients of the distance at world points (world frame, per unit length): central
    /// differences of trilinear samples one voxel apart, at the point itself. Near the surface
    /// |∇φ| ≈ 1; well below 1 means the band is too thin there. A non-finite point gives NaN.
    ///
    /// One FFI call for the batch, in parallel. On x86-64 CPUs with AVX-512 a batch goes
    /// eight points at a time through a vector kernel, which reads the grid through a dense
    /// table of its leaves, built on the first batch of eight or more points: 8 bytes per
    /// 8³ region of the bounding box, at most a quarter of the grid's memory, else not built.
    /// The results are the same bit for bit either way.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn gradients(&self, points: &[DVec3]) -> Result<Vec<DVec3>> {
        let mut out = vec![DVec3::ZERO; points.len()];
        self.inner
            .gradients_into(points, &mut out, point_kernel())?;
        Ok(out)
    }

    /// Whether each world point is inside material (trilinear distance < 0).
    ///
    /// # Errors
    ///
    /// As [`LevelSetGrid::sample`].
    pub fn is_inside(&self, points: &[DVec3]) -> Result<Vec<bool>> {
        Ok(self.sample(points)?.into_iter().map(|d| d < 0.0).collect())
    }

    /// Calls `f(coords, values)` with the active voxels, `leaves_per_batch` leaves (up to 512
    /// voxels each) at a time, in a fixed order. One FFI call per batch.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn for_each_active_batch(
        &self,
        leaves_per_batch: usize,
        f: impl FnMut(&[IVec3], &[f32]),
    ) -> Result<()> {
        self.inner.for_each_active_batch(leaves_per_batch.max(1), f)
    }

    /// Unit outward normals at world points (world frame): the normalized SDF gradient
    /// ([`LevelSetGrid::gradients`]: central differences of trilinear samples one voxel
    /// apart, one FFI call for the batch, parallel, vectorized where the CPU has AVX-512),
    /// with |∇φ| returned as a quality figure
    /// (≈ 1 on a good band; well below 1 means the band is too thin at that point, see
    /// [`LevelSetGrid::widened`]). Where the gradient is zero (far from the surface) the
    /// normal is `DVec3::ZERO` and the magnitude 0; a non-finite point gives NaN.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    ///
    /// ```
    /// use levelset_grid::LevelSetGrid;
    /// use glam::DVec3;
    /// let g = LevelSetGrid::sphere(DVec3::ZERO, 5.0, 0.1, 3.0)?;
    /// let n = g.normals(&[DVec3::new(0.0, 3.0, 4.0)])?;
    /// assert!(n.normals[0].angle_between(DVec3::new(0.0, 0.6, 0.8)).to_degrees() < 0.05);
    /// assert!((n.magnitudes[0] - 1.0).abs() < 0.01);
    /// # Ok::<(), levelset_grid::Error>(())
    /// ```
    pub fn normals(&self, points: &[DVec3]) -> Result<SurfaceNormals> {
        let mut normals = vec![DVec3::ZERO; points.len()];
        let mut magnitudes = vec![0.0; points.len()];
        self.inner
            .normals_into(points, &mut normals, &mut magnitudes, point_kernel())?;
        Ok(SurfaceNormals {
            normals,
            magnitudes,
        })
    }

    /// The part's extent along `axis` (world units): the lowest and highest surface position,
    /// estimated from the voxels inside material as x_k + φ_k and x_k − φ_k (exact for faces
    /// normal to the axis). `None` when no voxel is inside.
    ///
    /// # Errors
    ///
    /// [`Error::OpenVdb`] when OpenVDB throws (out of memory).
    pub fn surface_extent(&self, axis: Axis) -> Result<Option<(f64, f64)>> {
        // In C++ over the cached leaf array, in parallel: no voxel crosses the bridge.
        self.inner.surface_extent(axis)
    }
}

#[cfg(test)]
mod tests {
    use glam::DVec3;

    use super::*;

    /// Points on, inside and outside a sphere of radius 5 about `centre`, in spiral order (as
    /// along a contour), some off the band and some far outside the grid.
    fn spiral(centre: DVec3, n: usize) -> Vec<DVec3> {
        (0..n)
            .map(|i| {
                let z = 1.0 - 2.0 * (i as f64 + 0.5) / n as f64;
                let a = i as f64 * 2.399_963_229_728_653;
                let r = 5.0 + 0.37 * (a * 3.1).sin() + if i % 97 == 0 { 40.0 } else { 0.0 };
                centre
                    + r * DVec3::new(
                        (1.0 - z * z).sqrt() * a.cos(),
                        (1.0 - z * z).sqrt() * a.sin(),
                        z,
                    )
            })
            .collect()
    }

    /// The scalar path forced for a whole batch gives the AVX-512 kernels' results bit for
    /// bit, and the vector kernels do run where they are available (so the comparison is not
    /// scalar against scalar).
    #[test]
    fn forced_scalar_kernel_matches_the_vector_kernel_bit_for_bit() {
        let centre = DVec3::new(0.31, -0.17, 0.05);
        let g = LevelSetGrid::sphere(centre, 5.0, 0.1, 3.0).unwrap();
        let pts = spiral(centre, 20_000);
        let n = pts.len();
        let bits = |v: &[DVec3]| -> Vec<[u64; 3]> {
            v.iter().map(|p| p.to_array().map(f64::to_bits)).collect()
        };
        let run = |kernel| {
            let mut s = vec![0.0; n];
            let mut gr = vec![DVec3::ZERO; n];
            let mut nr = vec![DVec3::ZERO; n];
            let mut m = vec![0.0; n];
            let counts = [
                g.inner.sample_into(&pts, &mut s, kernel).unwrap(),
                g.inner.gradients_into(&pts, &mut gr, kernel).unwrap(),
                g.inner.normals_into(&pts, &mut nr, &mut m, kernel).unwrap(),
            ];
            let s: Vec<u64> = s.iter().map(|x| x.to_bits()).collect();
            let m: Vec<u64> = m.iter().map(|x| x.to_bits()).collect();
            (counts, s, bits(&gr), bits(&nr), m)
        };
        let (vector_counts, s1, g1, n1, m1) = run(PointKernel::Auto);
        let (scalar_counts, s2, g2, n2, m2) = run(PointKernel::Scalar);
        assert_eq!(scalar_counts, [0; 3]);
        if vector_kernels_available() {
            for c in vector_counts {
                assert!(c > n / 2, "the vector kernel computed {c} of {n} points");
            }
        } else {
            assert_eq!(vector_counts, [0; 3]);
        }
        assert!(s1 == s2, "samples differ");
        assert!(g1 == g2, "gradients differ");
        assert!(n1 == n2, "normals differ");
        assert!(m1 == m2, "magnitudes differ");
    }

    /// On x86-64 built with GCC the vector kernels exist; a CPU with AVX-512 F and VL must run
    /// them (else the runtime detection is broken and every batch runs scalar).
    #[test]
    #[cfg(target_arch = "x86_64")]
    fn runtime_detection_finds_avx512_where_the_cpu_has_it() {
        let cpu = is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512vl");
        if !cpu {
            assert!(!vector_kernels_available());
        } else if option_env!("LEVELSET_GRID_CXX_IS_GCC") == Some("1") {
            assert!(vector_kernels_available());
        }
    }
}
