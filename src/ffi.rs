//! The one bridge to the C++ shim in `cpp/`, and the only module that calls it. The bridge
//! itself is private; [`native`] wraps every call in safe Rust that takes and returns plain
//! values (glam vectors, slices, the bridge's shared structs and enums) and maps the C++
//! exceptions, which the shim's `trycatch` turns into `Err` messages, onto [`crate::Error`].
//! Every other module works on [`NativeGrid`] and never sees a `cxx` type.

mod native;

pub(crate) use bridge::{
    BodyPart, Clip, CsgOp, GridAxis, Point3, PointKernel, SignMethod, SignParams, SignStats,
    SignTriangle, SweepOp, SweptMove,
};
pub(crate) use native::{
    log_openvdb_warning, point_kernel, vector_kernels_available, winding_numbers, Bead,
    DepositBounds, NativeGrid,
};

use crate::Progress;

/// Receives OpenVDB's interrupter calls during a build: reports progress and answers whether
/// to stop. OpenVDB calls it from its worker threads; [`Progress`] serializes the calls and
/// catches a panicking callback, so that no panic unwinds into C++.
pub(crate) struct ProgressSink {
    progress: Progress,
    /// The share of the whole call that OpenVDB's percentages cover.
    scale: f64,
}

impl ProgressSink {
    pub(crate) fn new(progress: &Progress, scale: f64) -> Self {
        Self {
            progress: progress.clone(),
            scale,
        }
    }

    /// Whether the caller's token is cancelled (checked again after OpenVDB returns, since an
    /// interrupted meshToVolume hands back a partial grid without any error).
    pub(crate) fn cancelled(&self) -> bool {
        self.progress.is_cancelled()
    }
}

fn progress_report(sink: &ProgressSink, percent: i32) -> bool {
    if percent >= 0 {
        sink.progress
            .report(f64::from(percent.min(100)) / 100.0 * sink.scale);
    }
    sink.cancelled()
}

#[cxx::bridge(namespace = "levelset_grid")]
mod bridge {
    /// A voxel index (i, j, k).
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
    struct Ijk {
        i: i32,
        j: i32,
        k: i32,
    }

    /// A tile of an internal node: `size`³ voxels from `min`, all of value `value`.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct Tile {
        min: Ijk,
        size: i32,
        value: f32,
    }

    /// Area and enclosed volume of a level set's zero surface, world units.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct Measure {
        area: f64,
        volume: f64,
    }

    /// A point or vector, world units.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct Point3 {
        x: f64,
        y: f64,
        z: f64,
    }

    /// The bounding box of a grid's active voxels, index space; `empty` when it has none.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
    struct IndexBounds {
        min: Ijk,
        max: Ijk,
        empty: bool,
    }

    /// The lowest and highest surface position along an axis, world units; `found` is false
    /// when no voxel is inside material.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct Extent {
        min: f64,
        max: f64,
        found: bool,
    }

    /// One part of a tool body in the tool frame (t along the axis from the tip): the points
    /// within `offset` of the cylinder of radius `core_radius` over t in [t0, t1].
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct BodyPart {
        core_radius: f64,
        t0: f64,
        t1: f64,
        offset: f64,
    }

    /// A straight tip move with a fixed unit axis, world units.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct SweptMove {
        start: Point3,
        end: Point3,
        axis: Point3,
    }

    /// What a sweep of a tool does to a grid.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[repr(u8)]
    enum SweepOp {
        /// Takes the swept body away: max(φ, −d).
        Remove = 0,
        /// Adds it: min(φ, d).
        Add = 1,
    }

    /// The part of a swept body below `below` along `axis` (+inf: all of it).
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Clip {
        axis: GridAxis,
        below: f64,
    }

    /// What a sweep changed: the volume (world units³) and the leaves whose values changed.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct Removal {
        volume: f64,
        leaves: u64,
    }

    /// A mesh vertex, world units (f32, as OpenVDB's mesh tools take them).
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct MeshPoint {
        x: f32,
        y: f32,
        z: f32,
    }

    /// A triangle's three vertex indices, counter-clockwise seen from outside.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
    struct MeshTriangle {
        v: [u32; 3],
    }

    /// A grid axis.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[repr(u8)]
    enum GridAxis {
        X = 0,
        Y = 1,
        Z = 2,
    }

    /// A CSG operation of two level sets (OpenVDB's csgUnionCopy and friends).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[repr(u8)]
    enum CsgOp {
        /// Material of either.
        Union = 0,
        /// Material of both.
        Intersection = 1,
        /// Material of the first that is not the second's.
        Difference = 2,
    }

    /// Which kernel a batch of point queries may use.
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[repr(u8)]
    enum PointKernel {
        /// The AVX-512 kernel where the CPU has it and the grid a dense leaf table, else scalar.
        Auto = 0,
        /// The scalar kernel only.
        Scalar = 1,
    }

    /// An 8×8 block of a section's voxel plane, by block coordinates (u, v) in the plane.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
    struct TileKey {
        u: i32,
        v: i32,
    }

    /// A block of a section with its 64 values (u fastest), world units.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct DenseTile {
        key: TileKey,
        values: [f32; 64],
    }

    /// A block of a section holding one value, world units.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct ConstantTile {
        key: TileKey,
        value: f32,
    }

    /// The window of a dense plane: its first sample (u, v) and its size, in voxels.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
    struct PlaneWindow {
        min: TileKey,
        width: u32,
        height: u32,
    }

    /// How a signed build decides the sign of its band voxels (see `crate::SignMode`).
    #[derive(Debug, Clone, Copy, PartialEq, Eq)]
    #[repr(u8)]
    enum SignMethod {
        /// The angle-weighted pseudonormal of each voxel's closest feature.
        Exact = 0,
        /// The generalized winding number against `SignParams::threshold`.
        Winding = 1,
    }

    /// What the sign step needs of one triangle beyond its corners: the pseudonormals of its
    /// edges (edge e from corner e to corner e + 1), which of its edges and corners are open
    /// or non-manifold (their pseudonormals say nothing), and its patch: the triangles
    /// reached from it across edges that are neither, numbered from 0.
    #[derive(Debug, Clone, Copy, PartialEq, Default)]
    struct SignTriangle {
        edge_normals: [Point3; 3],
        uncertain_edges: [bool; 3],
        uncertain_vertices: [bool; 3],
        patch: u32,
    }

    /// A signed build's settings: voxel size (world units), band half widths (voxels), the
    /// method and the winding number above which a point is inside.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct SignParams {
        voxel_size: f64,
        exterior_width: f32,
        interior_width: f32,
        method: SignMethod,
        threshold: f64,
    }

    /// What the sign step did, in band (active) voxels.
    #[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
    struct SignStats {
        band_voxels: u64,
        /// Active voxels without a closest polygon (their sign stands).
        unindexed_voxels: u64,
        corrected_voxels: u64,
        /// Of the corrected voxels, those that became inside.
        to_inside: u64,
        winding_evaluations: u64,
        /// Voxels decided by a winding number between 0.25 and 0.75.
        ambiguous_voxels: u64,
        /// Voxels with a winding number between ½ and the threshold called inside: they reach
        /// material without crossing the mesh (under a hole's cap).
        joined_voxels: u64,
        /// Inactive voxels made band voxels again next to corrected ones (in `band_voxels`).
        restored_voxels: u64,
        /// Triangles OpenVDB left without band whose outer side lies inside the mesh too
        /// (overlapping or self-intersecting parts; exact signs only).
        buried_triangles: u64,
    }

    extern "Rust" {
        type ProgressSink;
        fn progress_report(sink: &ProgressSink, percent: i32) -> bool;
    }

    unsafe extern "C++" {
        include!("levelset-grid/cpp/levelset_grid.h");

        /// An OpenVDB float grid (level set), owned through a private implementation.
        type Grid;

        /// The level set of a closed mesh (meshToVolume), bands in voxels each side.
        fn mesh_to_level_set(
            points: &[MeshPoint],
            triangles: &[MeshTriangle],
            voxel_size: f64,
            exterior_width: f32,
            interior_width: f32,
            progress: &ProgressSink,
        ) -> Result<UniquePtr<Grid>>;
        /// OpenVDB's own tools::meshToLevelSet, for comparisons.
        fn reference_mesh_to_level_set(
            points: &[MeshPoint],
            triangles: &[MeshTriangle],
            voxel_size: f64,
            half_width: f32,
        ) -> Result<UniquePtr<Grid>>;
        fn make_sphere(
            radius: f64,
            center: Point3,
            voxel_size: f64,
            half_width: f64,
        ) -> Result<UniquePtr<Grid>>;
        fn make_box(
            min: Point3,
            max: Point3,
            voxel_size: f64,
            half_width: f64,
        ) -> Result<UniquePtr<Grid>>;
        fn csg(a: &Grid, b: &Grid, op: CsgOp) -> Result<UniquePtr<Grid>>;
        fn deep_copy(g: &Grid) -> Result<UniquePtr<Grid>>;
        fn clip(g: &Grid, min: Point3, max: Point3) -> Result<UniquePtr<Grid>>;

        fn voxel_size(g: &Grid) -> f64;
        fn background(g: &Grid) -> f32;
        fn active_voxel_count(g: &Grid) -> u64;
        fn leaf_count(g: &Grid) -> u64;
        fn memory_usage(g: &Grid) -> u64;
        fn index_bounds(g: &Grid) -> Result<IndexBounds>;
        fn has_value_below(g: &Grid, threshold: f32) -> bool;
        fn grid_name(g: &Grid) -> Result<String>;
        fn set_grid_name(g: Pin<&mut Grid>, name: &str) -> Result<()>;
        fn identical(a: &Grid, b: &Grid) -> Result<bool>;

        fn write_vdb(g: &Grid, path: &str, seekable: bool) -> Result<u64>;
        /// The named float level set, or the first, from the bytes of a .vdb file that
        /// `vdb_validate` has checked.
        fn read_vdb(bytes: &[u8], name: &str) -> Result<UniquePtr<Grid>>;
        fn log_openvdb_warning(message: &str);

        fn widen_level_set(g: &Grid, dilation: i32, half_width: f64) -> Result<UniquePtr<Grid>>;
        /// Moves the zero surface `distance` outward (φ − distance), in place, and narrows the
        /// band to `half_width` voxels.
        fn shift_level_set(g: Pin<&mut Grid>, distance: f64, half_width: f64) -> Result<()>;

        include!("levelset-grid/cpp/query.h");
        /// The active voxels of a run of leaves, read as slices.
        type ActiveVoxels;

        fn values_at(g: &Grid, ijk: &[Ijk], out: &mut [f32]) -> Result<()>;
        /// Whether the AVX-512 point kernels are built in (GCC on x86-64) and this CPU runs them.
        fn has_avx512() -> bool;
        /// Each returns how many points the vector kernel computed.
        fn sample_world(
            g: &Grid,
            points: &[Point3],
            out: &mut [f64],
            kernel: PointKernel,
        ) -> Result<usize>;
        fn gradient_world(
            g: &Grid,
            points: &[Point3],
            out: &mut [Point3],
            kernel: PointKernel,
        ) -> Result<usize>;
        fn normal_world(
            g: &Grid,
            points: &[Point3],
            normals: &mut [Point3],
            magnitudes: &mut [f64],
            kernel: PointKernel,
        ) -> Result<usize>;
        fn surface_extent(g: &Grid, axis: GridAxis) -> Result<Extent>;
        fn active_voxels(
            g: &Grid,
            first_leaf: usize,
            max_leaves: usize,
        ) -> Result<UniquePtr<ActiveVoxels>>;
        fn active_ijk(a: &ActiveVoxels) -> &[Ijk];
        fn active_values(a: &ActiveVoxels) -> &[f32];
        fn active_next_leaf(a: &ActiveVoxels) -> usize;

        include!("levelset-grid/cpp/section.h");
        /// A voxel plane's blocks, read as slices.
        type SectionTiles;
        /// A voxel plane copied densely, read as a slice.
        type DensePlane;

        fn section_tiles(
            g: &Grid,
            axis: GridAxis,
            k: i32,
            t: f64,
        ) -> Result<UniquePtr<SectionTiles>>;
        fn dense_tiles(s: &SectionTiles) -> &[DenseTile];
        fn constant_tiles(s: &SectionTiles) -> &[ConstantTile];
        fn dense_plane_via_clip(g: &Grid, axis: GridAxis, k: i32) -> Result<UniquePtr<DensePlane>>;
        fn plane_window(p: &DensePlane) -> PlaneWindow;
        fn plane_values(p: &DensePlane) -> &[f32];

        include!("levelset-grid/cpp/hybrid.h");
        /// Every leaf's origin and 512 values (x-major: 64x + 8y + z), in the tree's order.
        fn export_leaves(g: &Grid, origins: &mut [Ijk], values: &mut [f32]) -> Result<()>;
        /// The number of tiles above the leaf level.
        fn tile_count(g: &Grid) -> usize;
        fn export_tiles(g: &Grid, out: &mut [Tile]) -> Result<()>;
        /// Area (levelSetMeasure's) and volume (a smeared Heaviside sum) of the zero surface.
        fn measure(g: &Grid) -> Result<Measure>;
        /// A grid without voxels on the same transform and background.
        fn empty_like(g: &Grid) -> Result<UniquePtr<Grid>>;
        /// Makes `partial`, built up to `from` (-inf: nothing built), the part up to `to`
        /// along `axis`: min(base, max(part, min(coordinate - to, beads), -removed)) from the
        /// old front's band to the new one's (empty `removed` and `base` grids bound nothing).
        #[allow(clippy::too_many_arguments)]
        fn deposit_layers(
            partial: Pin<&mut Grid>,
            part: &Grid,
            beads: &Grid,
            removed: &Grid,
            base: &Grid,
            axis: GridAxis,
            from: f64,
            to: f64,
        ) -> Result<()>;
        /// Adds a bead along `polyline` (the bead's top) of `width` across the axis and
        /// `height` along it to `beads`, and updates `partial` around it (bounded by `removed`
        /// and `base` as in `deposit_layers`).
        #[allow(clippy::too_many_arguments)]
        fn deposit_bead(
            partial: Pin<&mut Grid>,
            part: &Grid,
            beads: Pin<&mut Grid>,
            removed: &Grid,
            base: &Grid,
            axis: GridAxis,
            front: f64,
            polyline: &[Point3],
            width: f64,
            height: f64,
        ) -> Result<()>;

        include!("levelset-grid/cpp/removal.h");
        /// Takes the union of the bodies swept along `moves` (clipped) from `g`, or adds it, in
        /// the band; all values are computed before any is written.
        fn sweep_tool(
            g: Pin<&mut Grid>,
            body: &[BodyPart],
            moves: &[SweptMove],
            op: SweepOp,
            clip: Clip,
        ) -> Result<Removal>;
        /// OpenVDB's particle route (a reference): spheres of `radius` at `centres` by
        /// particlesToSdf, then csgDifference.
        fn particle_difference(g: Pin<&mut Grid>, radius: f64, centres: &[Point3]) -> Result<()>;

        include!("levelset-grid/cpp/surface_mesh.h");
        /// A triangle mesh of a grid's iso surface, owned through a private implementation.
        type SurfaceMesh;
        /// The surface at `isovalue` (world units) by volumeToMesh with `adaptivity` in
        /// [0, 1]; quads split into triangles, all counter-clockwise seen from outside.
        fn surface_mesh(g: &Grid, isovalue: f64, adaptivity: f64)
            -> Result<UniquePtr<SurfaceMesh>>;
        fn mesh_points(m: &SurfaceMesh) -> &[MeshPoint];
        fn mesh_triangles(m: &SurfaceMesh) -> &[MeshTriangle];

        include!("levelset-grid/cpp/sign.h");
        /// meshToVolume with its closest-polygon index grid, every active voxel's sign decided
        /// from the mesh (`params.method`), then a signed flood fill; `stats` says what changed.
        fn mesh_to_level_set_signed(
            points: &[MeshPoint],
            triangles: &[MeshTriangle],
            features: &[SignTriangle],
            vertex_normals: &[Point3],
            params: &SignParams,
            progress: &ProgressSink,
            stats: &mut SignStats,
        ) -> Result<UniquePtr<Grid>>;
        /// Generalized winding numbers of the triangles at `queries` (world units), by a BVH
        /// with dipole far fields.
        fn winding_numbers(
            points: &[MeshPoint],
            triangles: &[MeshTriangle],
            queries: &[Point3],
            out: &mut [f64],
        ) -> Result<()>;
    }
}

// SAFETY (all four): cxx lays out shared structs as `#[repr(C)]`, and these hold only numbers
// (no padding, every bit pattern valid), so they may be reinterpreted to and from the glam
// types of the same layout (DVec3, IVec3, Vec3, [u32; 3]) without copying.
unsafe impl bytemuck::Zeroable for bridge::Point3 {}
unsafe impl bytemuck::Pod for bridge::Point3 {}
unsafe impl bytemuck::Zeroable for bridge::Ijk {}
unsafe impl bytemuck::Pod for bridge::Ijk {}
unsafe impl bytemuck::Zeroable for bridge::MeshPoint {}
unsafe impl bytemuck::Pod for bridge::MeshPoint {}
unsafe impl bytemuck::Zeroable for bridge::MeshTriangle {}
unsafe impl bytemuck::Pod for bridge::MeshTriangle {}

// SAFETY: a Grid owns its OpenVDB grid exclusively (no other handle to it exists), so moving it
// to another thread is sound.
unsafe impl Send for bridge::Grid {}
// SAFETY: every `&Grid` function of the shim only reads the tree, and each read builds its own
// ValueAccessor (accessors cache node pointers and are the only non-thread-safe part of a read).
// The one lazily built cache (the leaf array) is guarded by std::call_once. Mutation needs
// `Pin<&mut Grid>`, which Rust's borrow rules make exclusive.
unsafe impl Sync for bridge::Grid {}
