// The C++ side of the levelset-grid bridge. This header never includes OpenVDB: cxx needs the
// complete type of every class Rust owns through a UniquePtr, so each class holds only a
// pointer to a private implementation defined in levelset_grid.cc.
#pragma once

#include <cstdint>
#include <exception>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "rust/cxx.h"

// Every bridge function returning Result goes through this: any exception (OpenVDB's,
// std::bad_alloc, or anything else) becomes an Err with its message, never std::terminate.
// std::bad_alloc is marked "OutOfMemory: " for Error::from_cxx.
namespace rust {
namespace behavior {
template <typename Try, typename Fail>
static void trycatch(Try &&func, Fail &&fail) noexcept try {
    func();
} catch (const std::bad_alloc &e) {
    fail((std::string("OutOfMemory: ") + e.what()).c_str());
} catch (const std::exception &e) {
    fail(e.what());
} catch (...) {
    fail("unknown C++ exception");
}
}  // namespace behavior
}  // namespace rust

namespace levelset_grid {

struct ProgressSink;  // Rust type: progress callback and cancel flag (thread-safe)

// Bulk results handed to Rust as slices: filling a rust::Vec element by element would cost
// several FFI calls per element.
class Buffers {
public:
    std::vector<int32_t> ints;
    std::vector<float> floats;
    size_t split = 0;  // meaning depends on the producer (documented there)
};
rust::Slice<const int32_t> buffer_ints(const Buffers &b);
rust::Slice<const float> buffer_floats(const Buffers &b);
size_t buffer_split(const Buffers &b);

class Grid {
public:
    struct Impl;
    explicit Grid(std::unique_ptr<Impl> impl);
    ~Grid();
    Impl &impl() const { return *impl_; }

private:
    std::unique_ptr<Impl> impl_;
};

// Construction
std::unique_ptr<Grid> mesh_to_level_set(rust::Slice<const float> points,
                                        rust::Slice<const uint32_t> triangles, double voxel_size,
                                        float exterior_width, float interior_width,
                                        const ProgressSink &progress);
std::unique_ptr<Grid> reference_mesh_to_level_set(rust::Slice<const float> points,
                                                  rust::Slice<const uint32_t> triangles,
                                                  double voxel_size, float half_width);
std::unique_ptr<Grid> make_sphere(double radius, rust::Slice<const double> center,
                                  double voxel_size, double half_width);
std::unique_ptr<Grid> make_box(rust::Slice<const double> min, rust::Slice<const double> max,
                               double voxel_size, double half_width);
std::unique_ptr<Grid> csg(const Grid &a, const Grid &b, uint8_t op);
std::unique_ptr<Grid> deep_copy(const Grid &g);
std::unique_ptr<Grid> clip(const Grid &g, rust::Slice<const double> min,
                           rust::Slice<const double> max);

// Properties
double voxel_size(const Grid &g);
float background(const Grid &g);
uint64_t active_voxel_count(const Grid &g);
uint64_t leaf_count(const Grid &g);
uint64_t memory_usage(const Grid &g);
bool index_bbox(const Grid &g, rust::Slice<int32_t> out);
// Whether any value, active or inactive (tiles included), is below threshold.
bool has_value_below(const Grid &g, float threshold);
rust::String grid_name(const Grid &g);
void set_grid_name(Grid &g, rust::Str name);
bool identical(const Grid &a, const Grid &b);

// Along axis: min of x + phi and max of x - phi (world units) over the active voxels inside
// (phi < 0), in out[0], out[1]; false when no active voxel is inside.
bool surface_extent(const Grid &g, uint8_t axis, rust::Slice<double> out);

// Batched reads (one FFI crossing per batch)
void values_at(const Grid &g, rust::Slice<const int32_t> ijk, rust::Slice<float> out);
void sample_world(const Grid &g, rust::Slice<const double> xyz, rust::Slice<double> out);
void gradient_world(const Grid &g, rust::Slice<const double> xyz, rust::Slice<double> out);
// Unit gradients (zero where the gradient is zero) and gradient magnitudes per unit length.
void normal_world(const Grid &g, rust::Slice<const double> xyz, rust::Slice<double> normals,
                  rust::Slice<double> magnitudes);
// Active voxels of leaves [first_leaf, first_leaf + max_leaves): ints = i,j,k triples,
// floats = values, split = the next leaf index.
std::unique_ptr<Buffers> active_voxels(const Grid &g, size_t first_leaf, size_t max_leaves);

// Cross-sections: the 8x8 tiles of voxel plane k, or (t > 0) of (1-t)*plane k + t*plane k+1
// (sparse); or plane k from a clipped slab, copied densely (the paper's route)
// ints = (tu, tv) keys of the dense tiles, then of the constant tiles; split = number of dense
// tiles; floats = 64 values per dense tile (u fastest), then one per constant tile.
std::unique_ptr<Buffers> section_tiles(const Grid &g, uint8_t axis, int32_t k, double t);
// ints = umin, vmin, umax, vmax (empty when the slab is empty); floats = values, u fastest.
std::unique_ptr<Buffers> dense_plane_via_clip(const Grid &g, uint8_t axis, int32_t k);

// Files
// Returns the bytes written (0 when the target cannot seek: a FIFO or device); errors carry
// the OS error as "errno N: ...".
uint64_t write_vdb(const Grid &g, rust::Str path, bool seekable);
std::unique_ptr<Grid> read_vdb(rust::Str path, rust::Str name);
void log_openvdb_warning(rust::Str message);

// Surface pathing: the narrow band widened by `dilation` voxels each side (tools::dilateSdf,
// fast sweeping from the existing band), background set to half_width * h.
std::unique_ptr<Grid> widen_level_set(const Grid &g, int32_t dilation, double half_width);
void shift_level_set(Grid &g, double distance, double half_width);

}  // namespace levelset_grid
