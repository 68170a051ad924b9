// The C++ side of the levelset-grid bridge: the Grid and what grid.cc declares (construction,
// properties, files). The other headers of cpp/ declare one .cc file each. None includes
// OpenVDB: cxx needs the complete type of every class Rust owns through a UniquePtr, so each
// class holds only a pointer to a private implementation.
#pragma once

#include <cstdint>
#include <exception>
#include <memory>
#include <new>
#include <string>

#include "rust/cxx.h"

namespace levelset_grid {
// Arms the reserve that the unwinding after a std::bad_alloc allocates from (memory.cc).
void arm_memory_reserve() noexcept;
}  // namespace levelset_grid

// Every bridge function returning Result goes through this: any exception (OpenVDB's,
// std::bad_alloc, or anything else) becomes an Err with its message, never std::terminate.
// std::bad_alloc is marked "OutOfMemory: " for Error::from_cxx.
namespace rust {
namespace behavior {
template <typename Try, typename Fail>
static void trycatch(Try &&func, Fail &&fail) noexcept try {
    levelset_grid::arm_memory_reserve();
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
// Shared types (defined by the bridge, src/ffi.rs).
struct Point3;
struct MeshPoint;
struct MeshTriangle;
struct IndexBounds;
enum class CsgOp : uint8_t;

class Grid {
public:
    struct Impl;
    explicit Grid(std::unique_ptr<Impl> impl);
    ~Grid();
    Impl &impl() const { return *impl_; }

private:
    std::unique_ptr<Impl> impl_;
};

// Construction (grid.cc)
std::unique_ptr<Grid> mesh_to_level_set(rust::Slice<const MeshPoint> points,
                                        rust::Slice<const MeshTriangle> triangles,
                                        double voxel_size, float exterior_width,
                                        float interior_width, const ProgressSink &progress);
std::unique_ptr<Grid> reference_mesh_to_level_set(rust::Slice<const MeshPoint> points,
                                                  rust::Slice<const MeshTriangle> triangles,
                                                  double voxel_size, float half_width);
std::unique_ptr<Grid> make_sphere(double radius, Point3 center, double voxel_size,
                                  double half_width);
std::unique_ptr<Grid> make_box(Point3 min, Point3 max, double voxel_size, double half_width);
std::unique_ptr<Grid> csg(const Grid &a, const Grid &b, CsgOp op);
std::unique_ptr<Grid> deep_copy(const Grid &g);
std::unique_ptr<Grid> clip(const Grid &g, Point3 min, Point3 max);

// Properties
double voxel_size(const Grid &g);
float background(const Grid &g);
uint64_t active_voxel_count(const Grid &g);
uint64_t leaf_count(const Grid &g);
uint64_t memory_usage(const Grid &g);
IndexBounds index_bounds(const Grid &g);
// Whether any value, active or inactive (tiles included), is below threshold.
bool has_value_below(const Grid &g, float threshold);
rust::String grid_name(const Grid &g);
void set_grid_name(Grid &g, rust::Str name);
bool identical(const Grid &a, const Grid &b);

// Files
// Returns the bytes written (0 when the target cannot seek: a FIFO or device); errors carry
// the OS error as "errno N: ...".
uint64_t write_vdb(const Grid &g, rust::Str path, bool seekable);
// Reads the named float level set (or the first one) from the bytes of a .vdb file, which
// the caller has validated.
std::unique_ptr<Grid> read_vdb(rust::Slice<const uint8_t> bytes, rust::Str name);
void log_openvdb_warning(rust::Str message);

// Surface pathing: the narrow band widened by `dilation` voxels each side (tools::dilateSdf,
// fast sweeping from the existing band), background set to half_width * h.
std::unique_ptr<Grid> widen_level_set(const Grid &g, int32_t dilation, double half_width);
void shift_level_set(Grid &g, double distance, double half_width);

}  // namespace levelset_grid
