//! Safe wrappers of every bridge call: plain Rust in, plain Rust out, C++ exceptions mapped
//! onto [`Error`]. Points cross as slices of shared structs reinterpreted from glam's vectors
//! (no copies); bulk results are read from the C++ objects through typed slices.

use std::pin::Pin;
use std::sync::OnceLock;

use cxx::UniquePtr;
use glam::{DVec3, IVec3, Vec3};

use super::bridge::{
    self, ConstantTile, DenseTile, GridAxis, Ijk, Point3, PointKernel, SignParams, SignStats,
    SignTriangle,
};
use super::ProgressSink;
use crate::error::{Error, Result};
use crate::section::Axis;

impl From<Axis> for GridAxis {
    fn from(a: Axis) -> Self {
        match a {
            Axis::X => GridAxis::X,
            Axis::Y => GridAxis::Y,
            Axis::Z => GridAxis::Z,
        }
    }
}

impl From<DVec3> for Point3 {
    fn from(p: DVec3) -> Self {
        Point3 {
            x: p.x,
            y: p.y,
            z: p.z,
        }
    }
}

/// Whether batches of point queries can take the AVX-512 kernels here (built with GCC for
/// x86-64, and the CPU has AVX-512 F and VL).
pub(crate) fn vector_kernels_available() -> bool {
    bridge::has_avx512()
}

/// The kernel point queries use: [`PointKernel::Scalar`] when the environment variable
/// `LEVELSET_GRID_SCALAR` is set to anything but `0` (read once per process), else `Auto`.
pub(crate) fn point_kernel() -> PointKernel {
    static KERNEL: OnceLock<PointKernel> = OnceLock::new();
    *KERNEL.get_or_init(|| match std::env::var("LEVELSET_GRID_SCALAR") {
        Ok(v) if !v.is_empty() && v != "0" => PointKernel::Scalar,
        _ => PointKernel::Auto,
    })
}

fn points(p: &[DVec3]) -> &[Point3] {
    bytemuck::cast_slice(p)
}

fn points_mut(p: &mut [DVec3]) -> &mut [Point3] {
    bytemuck::cast_slice_mut(p)
}

/// The grids a deposit is bounded by (see `deposit_layers` in cpp/hybrid.h).
pub(crate) struct DepositBounds<'a> {
    /// The whole part.
    pub part: &'a NativeGrid,
    /// What tools removed (empty: nothing).
    pub removed: &'a NativeGrid,
    /// The stock or plate built on (empty: none).
    pub base: &'a NativeGrid,
}

/// A bead along a polyline (its top), world units.
pub(crate) struct Bead<'a> {
    pub polyline: &'a [DVec3],
    pub width: f64,
    pub height: f64,
}

/// An OpenVDB float level set owned by the C++ shim; never null.
pub(crate) struct NativeGrid(UniquePtr<bridge::Grid>);

impl NativeGrid {
    fn new(r: std::result::Result<UniquePtr<bridge::Grid>, cxx::Exception>) -> Result<Self> {
        let ptr = r.map_err(Error::from_cxx)?;
        if ptr.is_null() {
            return Err(Error::OpenVdb {
                kind: "Exception".into(),
                message: "no grid returned".into(),
            });
        }
        Ok(Self(ptr))
    }

    fn get(&self) -> &bridge::Grid {
        self.0
            .as_ref()
            .expect("never null: checked by NativeGrid::new")
    }

    fn pin(&mut self) -> Pin<&mut bridge::Grid> {
        self.0.pin_mut()
    }

    /// The level set of a mesh (meshToVolume), bands in voxels each side.
    pub fn from_mesh(
        vertices: &[Vec3],
        triangles: &[[u32; 3]],
        voxel_size: f64,
        (exterior, interior): (f64, f64),
        progress: &ProgressSink,
    ) -> Result<Self> {
        // meshToVolume takes its band widths as float.
        Self::new(bridge::mesh_to_level_set(
            bytemuck::cast_slice(vertices),
            bytemuck::cast_slice(triangles),
            voxel_size,
            exterior as f32,
            interior as f32,
            progress,
        ))
    }

    /// The level set of a mesh as [`from_mesh`](Self::from_mesh) builds it, every band
    /// voxel's sign then decided from the mesh (`params.method`), and what changed.
    pub fn from_mesh_signed(
        vertices: &[Vec3],
        triangles: &[[u32; 3]],
        features: &[SignTriangle],
        vertex_normals: &[DVec3],
        params: &SignParams,
        progress: &ProgressSink,
    ) -> Result<(Self, SignStats)> {
        let mut stats = SignStats::default();
        let grid = Self::new(bridge::mesh_to_level_set_signed(
            bytemuck::cast_slice(vertices),
            bytemuck::cast_slice(triangles),
            features,
            points(vertex_normals),
            params,
            progress,
            &mut stats,
        ))?;
        Ok((grid, stats))
    }

    /// OpenVDB's own tools::meshToLevelSet.
    pub fn reference_from_mesh(
        vertices: &[Vec3],
        triangles: &[[u32; 3]],
        voxel_size: f64,
        half_width: f64,
    ) -> Result<Self> {
        Self::new(bridge::reference_mesh_to_level_set(
            bytemuck::cast_slice(vertices),
            bytemuck::cast_slice(triangles),
            voxel_size,
            half_width as f32,
        ))
    }

    pub fn sphere(centre: DVec3, radius: f64, voxel_size: f64, half_width: f64) -> Result<Self> {
        Self::new(bridge::make_sphere(
            radius,
            centre.into(),
            voxel_size,
            half_width,
        ))
    }

    pub fn cuboid(min: DVec3, max: DVec3, voxel_size: f64, half_width: f64) -> Result<Self> {
        Self::new(bridge::make_box(
            min.into(),
            max.into(),
            voxel_size,
            half_width,
        ))
    }

    pub fn read_vdb(bytes: &[u8], name: &str) -> Result<Self> {
        Self::new(bridge::read_vdb(bytes, name))
    }

    pub fn csg(&self, other: &Self, op: bridge::CsgOp) -> Result<Self> {
        Self::new(bridge::csg(self.get(), other.get(), op))
    }

    pub fn deep_copy(&self) -> Result<Self> {
        Self::new(bridge::deep_copy(self.get()))
    }

    pub fn clip(&self, min: DVec3, max: DVec3) -> Result<Self> {
        Self::new(bridge::clip(self.get(), min.into(), max.into()))
    }

    /// A grid without voxels on the same transform and background.
    pub fn empty_like(&self) -> Result<Self> {
        Self::new(bridge::empty_like(self.get()))
    }

    /// The band widened by `dilation` voxels each side, background `half_width`·h.
    pub fn widened(&self, dilation: i32, half_width: f64) -> Result<Self> {
        Self::new(bridge::widen_level_set(self.get(), dilation, half_width))
    }

    /// φ − `distance` in place, the band narrowed to `half_width` voxels.
    pub fn shift(&mut self, distance: f64, half_width: f64) -> Result<()> {
        bridge::shift_level_set(self.pin(), distance, half_width).map_err(Error::from_cxx)
    }

    pub fn voxel_size(&self) -> f64 {
        bridge::voxel_size(self.get())
    }

    pub fn background(&self) -> f32 {
        bridge::background(self.get())
    }

    pub fn active_voxel_count(&self) -> u64 {
        bridge::active_voxel_count(self.get())
    }

    pub fn leaf_count(&self) -> u64 {
        bridge::leaf_count(self.get())
    }

    pub fn memory_usage(&self) -> u64 {
        bridge::memory_usage(self.get())
    }

    /// The active voxels' index bounding box (min, max), `None` for an empty grid.
    pub fn index_bounds(&self) -> Result<Option<(IVec3, IVec3)>> {
        let b = bridge::index_bounds(self.get()).map_err(Error::from_cxx)?;
        let v = |c: Ijk| IVec3::new(c.i, c.j, c.k);
        Ok((!b.empty).then(|| (v(b.min), v(b.max))))
    }

    /// Whether any value, active or not, tiles included, is below `threshold`.
    pub fn has_value_below(&self, threshold: f32) -> bool {
        bridge::has_value_below(self.get(), threshold)
    }

    pub fn name(&self) -> Result<String> {
        bridge::grid_name(self.get()).map_err(Error::from_cxx)
    }

    pub fn set_name(&mut self, name: &str) -> Result<()> {
        bridge::set_grid_name(self.pin(), name).map_err(Error::from_cxx)
    }

    pub fn identical(&self, other: &Self) -> Result<bool> {
        bridge::identical(self.get(), other.get()).map_err(Error::from_cxx)
    }

    /// (area, volume) of the zero surface.
    pub fn measure(&self) -> Result<(f64, f64)> {
        let m = bridge::measure(self.get()).map_err(Error::from_cxx)?;
        Ok((m.area, m.volume))
    }

    /// Writes the grid; returns the bytes written (0 when the target cannot seek).
    pub fn write_vdb(&self, path: &str, seekable: bool) -> Result<u64> {
        bridge::write_vdb(self.get(), path, seekable).map_err(Error::from_cxx)
    }

    pub fn values_at(&self, ijk: &[IVec3]) -> Result<Vec<f32>> {
        let mut out = vec![0f32; ijk.len()];
        bridge::values_at(self.get(), bytemuck::cast_slice(ijk), &mut out)
            .map_err(Error::from_cxx)?;
        Ok(out)
    }

    /// Trilinear samples into `out`; returns how many the vector kernel computed.
    pub fn sample_into(&self, p: &[DVec3], out: &mut [f64], kernel: PointKernel) -> Result<usize> {
        bridge::sample_world(self.get(), points(p), out, kernel).map_err(Error::from_cxx)
    }

    /// Gradients into `out`; returns how many the vector kernel computed.
    pub fn gradients_into(
        &self,
        p: &[DVec3],
        out: &mut [DVec3],
        kernel: PointKernel,
    ) -> Result<usize> {
        bridge::gradient_world(self.get(), points(p), points_mut(out), kernel)
            .map_err(Error::from_cxx)
    }

    /// Unit gradients and their magnitudes into `normals` and `magnitudes`; returns how many
    /// the vector kernel computed.
    pub fn normals_into(
        &self,
        p: &[DVec3],
        normals: &mut [DVec3],
        magnitudes: &mut [f64],
        kernel: PointKernel,
    ) -> Result<usize> {
        bridge::normal_world(
            self.get(),
            points(p),
            points_mut(normals),
            magnitudes,
            kernel,
        )
        .map_err(Error::from_cxx)
    }

    /// The lowest and highest surface position along `axis`, `None` without material.
    pub fn surface_extent(&self, axis: Axis) -> Result<Option<(f64, f64)>> {
        let e = bridge::surface_extent(self.get(), axis.into()).map_err(Error::from_cxx)?;
        Ok(e.found.then_some((e.min, e.max)))
    }

    /// `f(coords, values)` for the active voxels of `per` leaves at a time.
    pub fn for_each_active_batch(
        &self,
        per: usize,
        mut f: impl FnMut(&[IVec3], &[f32]),
    ) -> Result<()> {
        let total = self.leaf_count() as usize;
        let mut next = 0usize;
        while next < total {
            let batch = bridge::active_voxels(self.get(), next, per).map_err(Error::from_cxx)?;
            f(
                bytemuck::cast_slice(bridge::active_ijk(&batch)),
                bridge::active_values(&batch),
            );
            next = bridge::active_next_leaf(&batch);
        }
        Ok(())
    }

    /// The 8×8 blocks of voxel plane `k` (or its mix with plane k + 1 by `t`).
    pub fn section_tiles(&self, axis: Axis, k: i32, t: f64) -> Result<SectionTiles> {
        bridge::section_tiles(self.get(), axis.into(), k, t)
            .map(SectionTiles)
            .map_err(Error::from_cxx)
    }

    /// Voxel plane `k` through a clipped slab, copied densely.
    pub fn dense_plane(&self, axis: Axis, k: i32) -> Result<DensePlane> {
        bridge::dense_plane_via_clip(self.get(), axis.into(), k)
            .map(DensePlane)
            .map_err(Error::from_cxx)
    }

    /// Every leaf's origin and 512 values, in the tree's order, and the tiles above them.
    pub fn export(&self) -> Result<(Vec<Ijk>, Vec<f32>, Vec<bridge::Tile>)> {
        let n = self.leaf_count() as usize;
        let mut origins = vec![Ijk::default(); n];
        let mut values = vec![0f32; 512 * n];
        bridge::export_leaves(self.get(), &mut origins, &mut values).map_err(Error::from_cxx)?;
        let mut tiles = vec![bridge::Tile::default(); bridge::tile_count(self.get())];
        bridge::export_tiles(self.get(), &mut tiles).map_err(Error::from_cxx)?;
        Ok((origins, values, tiles))
    }

    /// Makes this partial part, built up to `from`, the part built up to `to` (see
    /// cpp/hybrid.h).
    pub fn deposit_layers(
        &mut self,
        bounds: &DepositBounds<'_>,
        beads: &NativeGrid,
        axis: Axis,
        (from, to): (f64, f64),
    ) -> Result<()> {
        bridge::deposit_layers(
            self.pin(),
            bounds.part.get(),
            beads.get(),
            bounds.removed.get(),
            bounds.base.get(),
            axis.into(),
            from,
            to,
        )
        .map_err(Error::from_cxx)
    }

    /// Adds `bead` to `beads` and updates this partial part around it.
    pub fn deposit_bead(
        &mut self,
        bounds: &DepositBounds<'_>,
        beads: &mut NativeGrid,
        axis: Axis,
        front: f64,
        bead: &Bead<'_>,
    ) -> Result<()> {
        bridge::deposit_bead(
            self.pin(),
            bounds.part.get(),
            beads.pin(),
            bounds.removed.get(),
            bounds.base.get(),
            axis.into(),
            front,
            points(bead.polyline),
            bead.width,
            bead.height,
        )
        .map_err(Error::from_cxx)
    }

    /// Removes or adds the bodies swept along `moves` (clipped).
    pub fn sweep_tool(
        &mut self,
        body: &[bridge::BodyPart],
        moves: &[bridge::SweptMove],
        op: bridge::SweepOp,
        clip: bridge::Clip,
    ) -> Result<bridge::Removal> {
        bridge::sweep_tool(self.pin(), body, moves, op, clip).map_err(Error::from_cxx)
    }

    /// particlesToSdf spheres of `radius` at `centres`, then csgDifference.
    pub fn particle_difference(&mut self, radius: f64, centres: &[DVec3]) -> Result<()> {
        bridge::particle_difference(self.pin(), radius, points(centres)).map_err(Error::from_cxx)
    }

    /// The iso surface at `isovalue` (volumeToMesh): vertices and counter-clockwise triangles.
    pub fn surface_mesh(
        &self,
        isovalue: f64,
        adaptivity: f64,
    ) -> Result<(Vec<Vec3>, Vec<[u32; 3]>)> {
        let mesh =
            bridge::surface_mesh(self.get(), isovalue, adaptivity).map_err(Error::from_cxx)?;
        let mesh = mesh.as_ref().ok_or_else(|| Error::OpenVdb {
            kind: "Exception".into(),
            message: "no mesh returned".into(),
        })?;
        Ok((
            bytemuck::cast_slice(bridge::mesh_points(mesh)).to_vec(),
            bytemuck::cast_slice(bridge::mesh_triangles(mesh)).to_vec(),
        ))
    }
}

/// The blocks of a voxel plane, as the shim returns them.
pub(crate) struct SectionTiles(UniquePtr<bridge::SectionTiles>);

impl SectionTiles {
    /// The blocks that hold values of the band, 64 each.
    pub fn dense(&self) -> &[DenseTile] {
        bridge::dense_tiles(&self.0)
    }

    /// The blocks of one value: band blocks without an active voxel in the plane, and the
    /// regions next to dense blocks.
    pub fn constant(&self) -> &[ConstantTile] {
        bridge::constant_tiles(&self.0)
    }
}

/// A voxel plane copied densely over a window.
pub(crate) struct DensePlane(UniquePtr<bridge::DensePlane>);

impl DensePlane {
    /// The window's first sample (u, v) and its width and height, voxels.
    pub fn window(&self) -> ([i32; 2], usize, usize) {
        let w = bridge::plane_window(&self.0);
        ([w.min.u, w.min.v], w.width as usize, w.height as usize)
    }

    /// The values, u fastest.
    pub fn values(&self) -> &[f32] {
        bridge::plane_values(&self.0)
    }
}

/// The generalized winding numbers of a mesh at world points (hierarchical, in parallel).
pub(crate) fn winding_numbers(
    vertices: &[Vec3],
    triangles: &[[u32; 3]],
    queries: &[DVec3],
) -> Result<Vec<f64>> {
    let mut out = vec![0.0; queries.len()];
    bridge::winding_numbers(
        bytemuck::cast_slice(vertices),
        bytemuck::cast_slice(triangles),
        points(queries),
        &mut out,
    )
    .map_err(Error::from_cxx)?;
    Ok(out)
}

/// Logs `message` as a warning through OpenVDB's logger.
pub(crate) fn log_openvdb_warning(message: &str) {
    bridge::log_openvdb_warning(message);
}
