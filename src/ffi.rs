//! The one bridge to the C++ shim in `cpp/` (private). Every function that can throw returns
//! `Result`; the shim's `trycatch` turns any C++ exception into the `Err` message, which
//! [`crate::Error::from_cxx`] maps onto the public error type.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};

/// Progress callback type: receives a fraction in [0, 1].
pub(crate) type ProgressFn = Arc<dyn Fn(f32) + Send + Sync>;

/// Receives OpenVDB's interrupter calls during a build: reports progress and answers whether
/// to stop. OpenVDB calls it from its worker threads, hence only shared, thread-safe state.
pub(crate) struct ProgressSink {
    progress: Option<ProgressFn>,
    cancel: Option<Arc<AtomicBool>>,
    /// Set when the callback panicked: it is not called again (its panic is reported once).
    failed: Mutex<bool>,
}

impl ProgressSink {
    pub(crate) fn new(progress: Option<ProgressFn>, cancel: Option<Arc<AtomicBool>>) -> Self {
        Self {
            progress,
            cancel,
            failed: Mutex::new(false),
        }
    }

    /// Whether the caller's cancel flag is set (checked again after OpenVDB returns, since an
    /// interrupted meshToVolume hands back a partial grid without any error).
    pub(crate) fn cancelled(&self) -> bool {
        self.cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
    }
}

/// Calls a user callback unless it panicked before: a panic is caught (it must not unwind into
/// C++ or abort the work; the panic hook has reported it) and sets `failed`, so it is reported
/// once. Calls from worker threads are serialized by the lock, so that none starts while
/// another is panicking.
pub(crate) fn call_user(failed: &Mutex<bool>, f: impl FnOnce()) {
    // The callback runs inside catch_unwind, so the lock is never poisoned by it.
    let mut failed = failed.lock().unwrap_or_else(|e| e.into_inner());
    if !*failed && std::panic::catch_unwind(std::panic::AssertUnwindSafe(f)).is_err() {
        *failed = true;
    }
}

fn progress_report(sink: &ProgressSink, percent: i32) -> bool {
    if let (Some(f), true) = (&sink.progress, percent >= 0) {
        call_user(&sink.failed, || f(percent.clamp(0, 100) as f32 / 100.0));
    }
    sink.cancelled()
}

#[cxx::bridge(namespace = "levelset_grid")]
pub(crate) mod bridge {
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

    /// A vertex of a mesh made from a grid, world units.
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

    extern "Rust" {
        type ProgressSink;
        fn progress_report(sink: &ProgressSink, percent: i32) -> bool;
    }

    unsafe extern "C++" {
        include!("levelset-grid/cpp/levelset_grid.h");

        /// An OpenVDB float grid (level set), owned through a private implementation.
        type Grid;
        /// Bulk results (integers, floats, a split index) read as slices.
        type Buffers;

        fn buffer_ints(b: &Buffers) -> &[i32];
        fn buffer_floats(b: &Buffers) -> &[f32];
        fn buffer_split(b: &Buffers) -> usize;

        fn mesh_to_level_set(
            points: &[f32],
            triangles: &[u32],
            voxel_size: f64,
            exterior_width: f32,
            interior_width: f32,
            progress: &ProgressSink,
        ) -> Result<UniquePtr<Grid>>;
        fn reference_mesh_to_level_set(
            points: &[f32],
            triangles: &[u32],
            voxel_size: f64,
            half_width: f32,
        ) -> Result<UniquePtr<Grid>>;
        fn make_sphere(
            radius: f64,
            center: &[f64],
            voxel_size: f64,
            half_width: f64,
        ) -> Result<UniquePtr<Grid>>;
        fn make_box(
            min: &[f64],
            max: &[f64],
            voxel_size: f64,
            half_width: f64,
        ) -> Result<UniquePtr<Grid>>;
        fn csg(a: &Grid, b: &Grid, op: u8) -> Result<UniquePtr<Grid>>;
        fn deep_copy(g: &Grid) -> Result<UniquePtr<Grid>>;
        fn clip(g: &Grid, min: &[f64], max: &[f64]) -> Result<UniquePtr<Grid>>;

        fn voxel_size(g: &Grid) -> f64;
        fn background(g: &Grid) -> f32;
        fn active_voxel_count(g: &Grid) -> u64;
        fn leaf_count(g: &Grid) -> u64;
        fn memory_usage(g: &Grid) -> u64;
        fn index_bbox(g: &Grid, out: &mut [i32]) -> Result<bool>;
        fn has_value_below(g: &Grid, threshold: f32) -> bool;
        fn surface_extent(g: &Grid, axis: u8, out: &mut [f64]) -> Result<bool>;
        fn grid_name(g: &Grid) -> Result<String>;
        fn set_grid_name(g: Pin<&mut Grid>, name: &str) -> Result<()>;
        fn identical(a: &Grid, b: &Grid) -> Result<bool>;

        fn values_at(g: &Grid, ijk: &[i32], out: &mut [f32]) -> Result<()>;
        fn sample_world(g: &Grid, xyz: &[f64], out: &mut [f64]) -> Result<()>;
        fn gradient_world(g: &Grid, xyz: &[f64], out: &mut [f64]) -> Result<()>;
        fn normal_world(
            g: &Grid,
            xyz: &[f64],
            normals: &mut [f64],
            magnitudes: &mut [f64],
        ) -> Result<()>;
        fn active_voxels(
            g: &Grid,
            first_leaf: usize,
            max_leaves: usize,
        ) -> Result<UniquePtr<Buffers>>;

        fn section_tiles(g: &Grid, axis: u8, k: i32, t: f64) -> Result<UniquePtr<Buffers>>;
        fn dense_plane_via_clip(g: &Grid, axis: u8, k: i32) -> Result<UniquePtr<Buffers>>;

        fn write_vdb(g: &Grid, path: &str, seekable: bool) -> Result<u64>;
        fn read_vdb(path: &str, name: &str) -> Result<UniquePtr<Grid>>;
        fn log_openvdb_warning(message: &str);

        fn widen_level_set(g: &Grid, dilation: i32, half_width: f64) -> Result<UniquePtr<Grid>>;
        /// Moves the zero surface `distance` outward (φ − distance), in place, and narrows the
        /// band to `half_width` voxels.
        fn shift_level_set(g: Pin<&mut Grid>, distance: f64, half_width: f64) -> Result<()>;

        include!("levelset-grid/cpp/hybrid.h");
        /// Every leaf's origin and 512 values (x-major: 64x + 8y + z), in the tree's order.
        fn export_leaves(g: &Grid, origins: &mut [Ijk], values: &mut [f32]) -> Result<()>;
        /// The number of tiles above the leaf level.
        fn tile_count(g: &Grid) -> usize;
        fn export_tiles(g: &Grid, out: &mut [Tile]) -> Result<()>;
        /// Area and volume (OpenVDB's levelSetMeasure).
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
        /// Adds a bead along `polyline` (x, y, z triples; the bead's top) of `width` across
        /// the axis and `height` along it to `beads`, and updates `partial` around it (bounded
        /// by `removed` and `base` as in `deposit_layers`).
        #[allow(clippy::too_many_arguments)]
        fn deposit_bead(
            partial: Pin<&mut Grid>,
            part: &Grid,
            beads: Pin<&mut Grid>,
            removed: &Grid,
            base: &Grid,
            axis: GridAxis,
            front: f64,
            polyline: &[f64],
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
    }
}

// SAFETY: a Grid owns its OpenVDB grid exclusively (no other handle to it exists), so moving it
// to another thread is sound.
unsafe impl Send for bridge::Grid {}
// SAFETY: every `&Grid` function of the shim only reads the tree, and each read builds its own
// ValueAccessor (accessors cache node pointers and are the only non-thread-safe part of a read).
// The one lazily built cache (the leaf array) is guarded by std::call_once. Mutation needs
// `Pin<&mut Grid>`, which Rust's borrow rules make exclusive.
unsafe impl Sync for bridge::Grid {}
