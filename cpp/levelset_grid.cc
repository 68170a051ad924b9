// The only translation unit that includes OpenVDB. It uses OpenVDB's explicitly instantiated
// entry points (meshToVolume with a NullInterrupter&, createLevelSetSphere/Box, clip, the CSG
// copies) so that it compiles in seconds rather than re-instantiating those templates.
#include "levelset-grid/cpp/levelset_grid.h"
#include "levelset-grid/cpp/grid_impl.h"
#include "levelset-grid/cpp/stencil_avx512.h"
#include "levelset-grid/src/ffi.rs.h"

#include <openvdb/openvdb.h>
#include <openvdb/tools/ChangeBackground.h>
#include <openvdb/tools/Clip.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/Dense.h>
#include <openvdb/tools/FastSweeping.h>
#include <openvdb/tools/Interpolation.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/util/NullInterrupter.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <unordered_map>
#include <cmath>
#include <cstdio>
#include <cerrno>
#include <dlfcn.h>
#include <iostream>
#include <cstring>
#include <fstream>
#include <limits>
#include <mutex>
#include <stdexcept>
#include <vector>

namespace levelset_grid {

using openvdb::Coord;
using openvdb::FloatGrid;
using openvdb::FloatTree;
using openvdb::Vec3d;
using openvdb::Vec3s;
using LeafT = FloatTree::LeafNodeType;
// An accessor that does not register itself with the tree (registration takes a lock on
// creation and destruction): grids are never modified after construction, so there is nothing
// to be notified of.
using ReadAccessor = openvdb::tree::ValueAccessor<const FloatTree, /*IsSafe=*/false>;

// Leaf values by leaf origin, in one open-addressing table. A point kernel that changes leaf
// finds the values here in one probe of a compact table, where the tree would lead through
// the internal nodes to the leaf node and only then to its buffer: two cache misses more.
class LeafIndex {
public:
    explicit LeafIndex(const std::vector<const LeafT *> &leaves) {
        size_t n = 16;
        while (n < 2 * leaves.size()) n *= 2;
        slots_.resize(n);
        mask_ = n - 1;
        for (const LeafT *leaf : leaves) {
            const Coord o = leaf->origin();
            size_t i = hash(o);
            while (slots_[i].data) i = (i + 1) & mask_;
            slots_[i] = {o[0], o[1], o[2], leaf->buffer().data()};
        }
    }
    // f(origin, values) for every leaf, in table order: a sequential read of the table, where
    // the leaf nodes themselves are scattered over the heap.
    template <typename F>
    void for_each(F f) const {
        for (const Slot &s : slots_)
            if (s.data) f(Coord(s.x, s.y, s.z), s.data);
    }
    // The values of the leaf at `origin` (a multiple of 8), or null where there is no leaf.
    const float *find(const Coord &origin) const {
        for (size_t i = hash(origin);; i = (i + 1) & mask_) {
            const Slot &s = slots_[i];
            if (!s.data || (s.x == origin[0] && s.y == origin[1] && s.z == origin[2]))
                return s.data;
        }
    }

private:
    struct Slot {
        int32_t x, y, z;
        const float *data;
    };
    size_t hash(const Coord &o) const {
        const uint64_t h = uint64_t(uint32_t(o[0] >> 3)) * 0x9E3779B97F4A7C15ull ^
                           uint64_t(uint32_t(o[1] >> 3)) * 0xC2B2AE3D27D4EB4Full ^
                           uint64_t(uint32_t(o[2] >> 3)) * 0x165667B19E3779F9ull;
        return size_t(h >> 32) & mask_;
    }
    std::vector<Slot> slots_;
    size_t mask_ = 0;
};

// Buffers of 512 copies of one value, for the regions without a leaf (a tile or the
// background), so that kernels index every region like a leaf: one per distinct value, matched
// by bits (so that a NaN tile, too, finds its buffer). A level set has two values.
class ConstantBuffers {
public:
    // The buffer of v; null when v would be value number limit + 1.
    const float *get(float v, size_t limit = std::numeric_limits<size_t>::max()) {
        for (const auto &b : buffers_)
            if (std::memcmp(&b[0], &v, sizeof v) == 0) return b.get();
        if (buffers_.size() == limit) return nullptr;
        buffers_.emplace_back(new float[LeafT::SIZE]);
        std::fill(buffers_.back().get(), buffers_.back().get() + LeafT::SIZE, v);
        return buffers_.back().get();
    }

private:
    std::vector<std::unique_ptr<float[]>> buffers_;
};

// The grid's 8^3 regions as a dense array for the AVX-512 kernels (DenseLeaves). Only
// where that is compact: a bounding box that holds at most 64 regions per leaf (table: at most
// a quarter of the leaves' memory) and regions without a leaf of at most 64 distinct values (a
// level set has two, the backgrounds inside and outside).
class LeafTable {
public:
    static std::unique_ptr<LeafTable> build(const FloatTree &tree, const LeafIndex &leaves) {
        Coord lo(std::numeric_limits<int>::max()), hi(std::numeric_limits<int>::min());
        size_t count = 0;
        leaves.for_each([&](const Coord &origin, const float *) {
            lo.minComponent(origin >> 3);
            hi.maxComponent(origin >> 3);
            ++count;
        });
        if (count == 0) return nullptr;
        lo -= Coord(1), hi += Coord(1);  // the margin a stencil at the band's edge reaches
        const Coord size = hi - lo + Coord(1);
        const uint64_t total = uint64_t(size[0]) * uint64_t(size[1]) * uint64_t(size[2]);
        if (total > 64 * uint64_t(count) + 4096 || total >= (uint64_t(1) << 31)) return nullptr;
        auto t = std::unique_ptr<LeafTable>(new LeafTable);
        t->lo_ = lo, t->size_ = size;
        // Regions in no node hold the background; then the tiles of the nodes over the table,
        // top down, then the leaves: one walk over the nodes, no look-up per region.
        const auto &root = tree.root();
        t->entries_.assign(total, t->buffer_for(root.background()));
        for (auto it = root.cbeginValueAll(); it; ++it)
            if (!t->fill(it.getCoord(), Int2::DIM, *it)) return nullptr;
        for (auto n2 = root.cbeginChildOn(); n2; ++n2)
            if (!t->walk(*n2)) return nullptr;
        leaves.for_each([&](const Coord &origin, const float *values) {
            t->entries_[t->entry(origin >> 3)] = reinterpret_cast<uintptr_t>(values);
        });
        t->view_ = {{lo[0], lo[1], lo[2]}, {size[0], size[1], size[2]}, t->entries_.data()};
        return t;
    }
    const DenseLeaves &view() const { return view_; }

private:
    using Int2 = FloatTree::RootNodeType::ChildNodeType;
    LeafTable() = default;

    size_t entry(const Coord &c) const {  // c in leaf units, inside the table
        return (size_t(c[0] - lo_[0]) * size_[1] + size_t(c[1] - lo_[1])) * size_[2] +
               size_t(c[2] - lo_[2]);
    }
    bool overlaps(const Coord &origin, int dim) const {
        for (int a = 0; a < 3; ++a)
            if (origin[a] / 8 + dim / 8 <= lo_[a] || origin[a] / 8 >= lo_[a] + size_[a])
                return false;
        return true;
    }
    // The regions of the tile at origin (dim voxels a side) that lie in the table hold value v;
    // false past 64 distinct tile values.
    bool fill(const Coord &origin, int dim, float v) {
        if (!overlaps(origin, dim)) return true;
        const uintptr_t b = buffer_for(v);
        if (!b) return false;
        Coord from, to;  // leaf units, clipped to the table, half open
        for (int a = 0; a < 3; ++a) {
            from[a] = std::max(origin[a] / 8, lo_[a]);
            to[a] = std::min(origin[a] / 8 + dim / 8, lo_[a] + size_[a]);
        }
        for (int x = from[0]; x < to[0]; ++x)
            for (int y = from[1]; y < to[1]; ++y) {
                const size_t row = entry(Coord(x, y, from[2]));
                std::fill_n(entries_.begin() + row, to[2] - from[2], b);
            }
        return true;
    }
    // The tiles of an internal node's children over the table, down to the leaves' parents.
    template <typename NodeT>
    bool walk(const NodeT &node) {
        using ChildT = typename NodeT::ChildNodeType;
        constexpr int N = 1 << NodeT::LOG2DIM, D = int(ChildT::DIM);
        const Coord o = node.origin();
        Coord from, to;  // child indices over the table, half open
        for (int a = 0; a < 3; ++a) {
            from[a] = std::clamp((lo_[a] * 8 - o[a]) / D, 0, N);
            to[a] = std::clamp(((lo_[a] + size_[a]) * 8 - o[a] + D - 1) / D, 0, N);
        }
        const auto &mask = node.getChildMask();
        for (int i = from[0]; i < to[0]; ++i)
            for (int j = from[1]; j < to[1]; ++j) {
                // Children of the leaves' parents are one region each: their entries are
                // consecutive along k (the leaves' own are written afterwards).
                size_t e = 0;
                if constexpr (std::is_same_v<ChildT, LeafT>)
                    e = entry((o >> 3).offsetBy(i, j, from[2]));
                for (int k = from[2]; k < to[2]; ++k, ++e) {
                    const openvdb::Index n = openvdb::Index((i * N + j) * N + k);
                    const auto &child = node.getTable()[n];
                    if constexpr (std::is_same_v<ChildT, LeafT>) {
                        if (mask.isOn(n)) continue;
                        const uintptr_t b = buffer_for(child.getValue());
                        if (!b) return false;
                        entries_[e] = b;
                    } else if (!mask.isOn(n)) {
                        if (!fill(o.offsetBy(i * D, j * D, k * D), D, child.getValue()))
                            return false;
                    } else if (!walk(*child.getChild())) {
                        return false;
                    }
                }
            }
        return true;
    }
    // The address of v's constant buffer (0 past 64 distinct values), looked up only when v
    // differs from the last value: consecutive tiles mostly share one.
    uintptr_t buffer_for(float v) {
        if (!last_buffer_ || std::memcmp(&v, &last_value_, sizeof v) != 0) {
            last_buffer_ = reinterpret_cast<uintptr_t>(constants_.get(v, 64));
            last_value_ = v;
        }
        return last_buffer_;
    }
    Coord lo_, size_;  // leaf units
    DenseLeaves view_{};
    std::vector<uintptr_t> entries_;
    ConstantBuffers constants_;
    float last_value_ = 0;
    uintptr_t last_buffer_ = 0;
};

struct Grid::Impl {
    explicit Impl(FloatGrid::Ptr g) : grid(std::move(g)), caches(std::make_unique<Caches>()) {}
    FloatGrid::Ptr grid;

    // What is built from the tree on first use. A grid modified in place (modify()) gets a
    // fresh set: the Pin<&mut Grid> that modification needs guarantees no reader holds these.
    struct Caches {
        std::once_flag leaves_once;
        std::vector<const LeafT *> leaves;
        std::once_flag index_once;
        std::unique_ptr<LeafIndex> index;
        // Null where the grid is too sparse for it.
        std::once_flag table_once;
        std::unique_ptr<LeafTable> table;
    };
    std::unique_ptr<Caches> caches;

    const std::vector<const LeafT *> &leaf_array() const {
        Caches &c = *caches;
        std::call_once(c.leaves_once, [&] {
            c.leaves.reserve(grid->tree().leafCount());
            for (auto it = grid->tree().cbeginLeaf(); it; ++it) c.leaves.push_back(it.getLeaf());
        });
        return c.leaves;
    }

    const LeafIndex &leaf_index() const {
        Caches &c = *caches;
        std::call_once(c.index_once, [&] { c.index = std::make_unique<LeafIndex>(leaf_array()); });
        return *c.index;
    }

    const DenseLeaves *dense_leaves() const {
        Caches &c = *caches;
        std::call_once(c.table_once,
                       [&] { c.table = LeafTable::build(grid->tree(), leaf_index()); });
        return c.table ? &c.table->view() : nullptr;
    }
};

rust::Slice<const int32_t> buffer_ints(const Buffers &b) { return {b.ints.data(), b.ints.size()}; }
rust::Slice<const float> buffer_floats(const Buffers &b) { return {b.floats.data(), b.floats.size()}; }
size_t buffer_split(const Buffers &b) { return b.split; }

Grid::Grid(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
Grid::~Grid() = default;

namespace {
// openvdb::initialize() gives OpenVDB's logger (when the library is built with log4cplus, as
// Debian's is) a console appender on stdout: its warnings ("... has more than one grid named")
// would mix into our programs' output. Reconfigure that logger onto stderr, through log4cplus's
// C API found at run time: its headers are not needed, and a build without log4cplus (whose
// warnings go to std::cerr already) simply has no such symbol.
void log_to_stderr() {
    using Configure = int (*)(const char *);
    void *sym = dlsym(RTLD_DEFAULT, "log4cplus_str_reconfigure");
    if (!sym) return;
    reinterpret_cast<Configure>(sym)(
        "log4cplus.logger.openvdb=WARN, OPENVDB\n"
        "log4cplus.additivity.openvdb=false\n"
        "log4cplus.appender.OPENVDB=log4cplus::ConsoleAppender\n"
        "log4cplus.appender.OPENVDB.logToStdErr=true\n"
        "log4cplus.appender.OPENVDB.layout=log4cplus::PatternLayout\n"
        "log4cplus.appender.OPENVDB.layout.ConversionPattern=OpenVDB %p: %m%n\n");
}
}  // namespace

// A warning through OpenVDB's own logger, as libopenvdb logs them (the tests check where
// it goes).
void log_openvdb_warning(rust::Str message) {
    ensure_init();
    const std::string text(message);
    using Log = int (*)(const char *, int, const char *);
    void *sym = dlsym(RTLD_DEFAULT, "log4cplus_logger_log_str");
    // 30000 is log4cplus's WARN_LOG_LEVEL; without log4cplus OpenVDB warns on std::cerr.
    if (!sym || reinterpret_cast<Log>(sym)("openvdb", 30000, text.c_str()) != 0)
        std::cerr << "WARNING: " << text << std::endl;
}

void ensure_init() {
    static std::once_flag once;
    std::call_once(once, [] {
        openvdb::initialize();
        log_to_stderr();
    });
}

std::unique_ptr<Grid> wrap(FloatGrid::Ptr g) {
    if (!g) throw std::runtime_error("OpenVDB returned no grid");
    g->setGridClass(openvdb::GRID_LEVEL_SET);
    if (g->getName().empty()) g->setName("levelset");
    return std::make_unique<Grid>(std::make_unique<Grid::Impl>(std::move(g)));
}

const FloatGrid &G(const Grid &g) { return *g.impl().grid; }

FloatGrid &modify(Grid &g) {
    g.impl().caches = std::make_unique<Grid::Impl::Caches>();
    return *g.impl().grid;
}

// The Rust wrappers size every slice; these checks keep a wrong size an error, never UB.
void require(bool ok, const char *what) {
    if (!ok) throw openvdb::ValueError(std::string("bridge misuse: ") + what);
}

namespace {

// Forwards OpenVDB's interrupter calls to Rust (progress bar, cancel flag). OpenVDB calls
// wasInterrupted from worker threads; the Rust side is Sync.
struct RustInterrupter : openvdb::util::NullInterrupter {
    explicit RustInterrupter(const ProgressSink &s) : sink(s) {}
    bool wasInterrupted(int percent) override { return progress_report(sink, percent); }
    const ProgressSink &sink;
};

}  // namespace

// Sections assume the project's convention: voxel (i,j,k) is centred at (i,j,k)*h.
void check_transform(const FloatGrid &g) {
    const auto &x = g.transform();
    const double h = x.voxelSize()[0];
    const Vec3d o = x.indexToWorld(Vec3d(0, 0, 0));
    // Also no rotation: each index axis maps onto the same world axis, scaled by h.
    const auto aligned = [&](int a) {
        Vec3d e(0.0), w(0.0);
        e[a] = 1.0, w[a] = h;
        return (x.indexToWorld(e) - o - w).length() < 1e-9 * h;
    };
    if (!x.isLinear() || !x.hasUniformScale() || !aligned(0) || !aligned(1) || !aligned(2) ||
        o.length() > 1e-12 * h) {
        throw openvdb::ValueError(
            "grid transform is not an axis-aligned uniform scale without offset (voxel "
            "(i,j,k) must be centred at (i,j,k)*h)");
    }
}

void check_same_transform(const FloatGrid &a, const FloatGrid &b) {
    if (a.transform() != b.transform()) {
        throw openvdb::ValueError("CSG needs both grids on the same transform (voxel size)");
    }
}

namespace {

openvdb::math::Transform::Ptr transform_for(double voxel_size) {
    return openvdb::math::Transform::createLinearTransform(voxel_size);
}

int axis_u(int a) { return (a + 1) % 3; }
int axis_v(int a) { return (a + 2) % 3; }

// Calls f(leaf, origin) for every leaf of `node` whose extent along `axis` contains index
// plane k, descending only into the children in that plane: the cost grows with the nodes the
// plane cuts. The child mask is tested at offsets stepped by strides (offset = x N^2 + y N + z),
// with no coordinate arithmetic until a child is found.
template <typename NodeT, typename F>
void visit_plane_leaves(const NodeT &node, int axis, int k, F &f) {
    using ChildT = typename NodeT::ChildNodeType;
    constexpr int N = 1 << NodeT::LOG2DIM;
    constexpr int D = int(ChildT::DIM);
    const int stride[3] = {N * N, N, 1};
    const int u = axis_u(axis), v = axis_v(axis);
    const Coord o = node.origin();
    const int ia = (k - o[axis]) / D;  // the plane's child index along the axis
    const auto &mask = node.getChildMask();
    for (int i = 0; i < N; ++i) {
        const int row = ia * stride[axis] + i * stride[u];
        for (int j = 0; j < N; ++j) {
            const openvdb::Index n = openvdb::Index(row + j * stride[v]);
            if (!mask.isOn(n)) continue;
            const ChildT *child = node.getTable()[n].getChild();
            if constexpr (std::is_same_v<ChildT, LeafT>) {
                Coord c;  // the origin, known here without touching the leaf's memory
                c[axis] = o[axis] + ia * D;
                c[u] = o[u] + i * D;
                c[v] = o[v] + j * D;
                f(*child, c);
            } else {
                visit_plane_leaves(*child, axis, k, f);
            }
        }
    }
}

int64_t tile_key(int32_t tu, int32_t tv) {
    return (int64_t(tu) << 32) ^ int64_t(uint32_t(tv));
}

}  // namespace

std::unique_ptr<Grid> mesh_to_level_set(rust::Slice<const float> points,
                                        rust::Slice<const uint32_t> triangles, double voxel_size,
                                        float exterior_width, float interior_width,
                                        const ProgressSink &progress) {
    ensure_init();
    require(points.size() % 3 == 0 && triangles.size() % 3 == 0, "mesh slices not triples");
    const size_t n = points.size() / 3;
    for (uint32_t t : triangles) require(t < n, "triangle index out of range");
    auto xform = transform_for(voxel_size);
    // rust::Slice::operator[] calls into Rust for the pointer: index raw pointers in loops.
    const float *xyz = points.data();
    // To index space exactly as tools::meshToLevelSet does (in double, then to float), so the
    // result is identical to OpenVDB's own entry point.
    std::vector<Vec3s> index_points(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t> &r) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
            const Vec3d p = xform->worldToIndex(
                Vec3d(double(xyz[3 * i]), double(xyz[3 * i + 1]), double(xyz[3 * i + 2])));
            index_points[i] = Vec3s(float(p[0]), float(p[1]), float(p[2]));
        }
    });
    // Triangles are read in place from Rust memory: openvdb::Vec3I is three packed uint32.
    static_assert(sizeof(openvdb::Vec3I) == 3 * sizeof(uint32_t), "Vec3I layout");
    openvdb::tools::QuadAndTriangleDataAdapter<Vec3s, openvdb::Vec3I> mesh(
        index_points.data(), n, reinterpret_cast<const openvdb::Vec3I *>(triangles.data()),
        triangles.size() / 3);
    RustInterrupter interrupter(progress);
    // Passed as the NullInterrupter base so the precompiled instantiation is used.
    openvdb::util::NullInterrupter &base = interrupter;
    return wrap(openvdb::tools::meshToVolume<FloatGrid>(base, mesh, *xform, exterior_width,
                                                       interior_width, 0, nullptr));
}

std::unique_ptr<Grid> reference_mesh_to_level_set(rust::Slice<const float> points,
                                                  rust::Slice<const uint32_t> triangles,
                                                  double voxel_size, float half_width) {
    ensure_init();
    require(points.size() % 3 == 0 && triangles.size() % 3 == 0, "mesh slices not triples");
    for (uint32_t t : triangles) require(t < points.size() / 3, "triangle index out of range");
    auto xform = transform_for(voxel_size);
    const float *xyz = points.data();
    const uint32_t *idx = triangles.data();
    std::vector<Vec3s> pts(points.size() / 3);
    for (size_t i = 0; i < pts.size(); ++i) pts[i] = Vec3s(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]);
    std::vector<openvdb::Vec3I> tris(triangles.size() / 3);
    for (size_t i = 0; i < tris.size(); ++i)
        tris[i] = openvdb::Vec3I(idx[3 * i], idx[3 * i + 1], idx[3 * i + 2]);
    openvdb::util::NullInterrupter none;
    return wrap(openvdb::tools::meshToLevelSet<FloatGrid>(none, *xform, pts, tris, half_width));
}

std::unique_ptr<Grid> make_sphere(double radius, rust::Slice<const double> center,
                                  double voxel_size, double half_width) {
    ensure_init();
    require(center.size() == 3, "center");
    return wrap(openvdb::tools::createLevelSetSphere<FloatGrid>(
        float(radius), openvdb::Vec3f(float(center[0]), float(center[1]), float(center[2])),
        float(voxel_size), float(half_width)));
}

std::unique_ptr<Grid> make_box(rust::Slice<const double> min, rust::Slice<const double> max,
                               double voxel_size, double half_width) {
    ensure_init();
    require(min.size() == 3 && max.size() == 3, "box corners");
    const openvdb::math::BBox<Vec3d> box(Vec3d(min[0], min[1], min[2]),
                                         Vec3d(max[0], max[1], max[2]));
    return wrap(openvdb::tools::createLevelSetBox<FloatGrid>(box, *transform_for(voxel_size),
                                                            half_width));
}

std::unique_ptr<Grid> csg(const Grid &a, const Grid &b, uint8_t op) {
    check_same_transform(G(a), G(b));
    switch (op) {
        case 0: return wrap(openvdb::tools::csgUnionCopy(G(a), G(b)));
        case 1: return wrap(openvdb::tools::csgDifferenceCopy(G(a), G(b)));
        case 2: return wrap(openvdb::tools::csgIntersectionCopy(G(a), G(b)));
        default: throw openvdb::ValueError("unknown CSG operation");
    }
}

std::unique_ptr<Grid> deep_copy(const Grid &g) { return wrap(G(g).deepCopy()); }

std::unique_ptr<Grid> clip(const Grid &g, rust::Slice<const double> min,
                           rust::Slice<const double> max) {
    require(min.size() == 3 && max.size() == 3, "clip corners");
    const openvdb::BBoxd box(Vec3d(min[0], min[1], min[2]), Vec3d(max[0], max[1], max[2]));
    return wrap(openvdb::tools::clip(G(g), box, true));
}

double voxel_size(const Grid &g) { return G(g).voxelSize()[0]; }
float background(const Grid &g) { return G(g).background(); }
uint64_t active_voxel_count(const Grid &g) { return G(g).activeVoxelCount(); }
uint64_t leaf_count(const Grid &g) { return G(g).tree().leafCount(); }
uint64_t memory_usage(const Grid &g) { return G(g).memUsage(); }

bool index_bbox(const Grid &g, rust::Slice<int32_t> out) {
    require(out.size() == 6, "bbox");
    const openvdb::CoordBBox b = G(g).evalActiveVoxelBoundingBox();
    if (b.empty()) return false;
    for (int i = 0; i < 3; ++i) {
        out[i] = b.min()[i];
        out[3 + i] = b.max()[i];
    }
    return true;
}

bool has_value_below(const Grid &g, float threshold) {
    // A built level set meets an inside voxel in its first leaves: stop there. Inactive values
    // and tiles count (the inside of a thin band is all inactive -background).
    for (auto it = G(g).cbeginValueAll(); it; ++it)
        if (*it < threshold) return true;
    return false;
}

rust::String grid_name(const Grid &g) { return rust::String(G(g).getName()); }
void set_grid_name(Grid &g, rust::Str name) { g.impl().grid->setName(std::string(name)); }

bool identical(const Grid &a, const Grid &b) {
    const FloatGrid &ga = G(a), &gb = G(b);
    if (ga.transform() != gb.transform() || ga.background() != gb.background() ||
        ga.activeVoxelCount() != gb.activeVoxelCount())
        return false;
    ReadAccessor acc(gb.constTree());
    for (auto it = ga.cbeginValueOn(); it; ++it) {
        float v;
        if (!acc.probeValue(it.getCoord(), v) || v != *it) return false;
    }
    return true;
}

void values_at(const Grid &g, rust::Slice<const int32_t> ijk, rust::Slice<float> out) {
    require(ijk.size() == 3 * out.size(), "values_at sizes");
    ReadAccessor acc(G(g).constTree());
    const int32_t *c = ijk.data();
    float *o = out.data();
    for (size_t i = 0; i < out.size(); ++i)
        o[i] = acc.getValue(Coord(c[3 * i], c[3 * i + 1], c[3 * i + 2]));
}

namespace {
// Runs f(begin, end) over n points in blocks of 1024, in parallel; a batch of one block runs
// on the calling thread, as starting a TBB task would cost more than a few points' work. Each
// block makes its own accessor: accessors cache tree paths and are not thread-safe, the grid
// itself is only read.
template <typename F>
void for_point_blocks(size_t n, F f) {
    constexpr size_t kBlock = 1024;
    if (n <= kBlock) return f(size_t(0), n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n, kBlock),
                      [&](const tbb::blocked_range<size_t> &r) { f(r.begin(), r.end()); });
}
}  // namespace

// Whether the AVX-512 kernels (stencil_avx512.cc) run on this CPU, asked once.
inline bool avx512() {
    static const bool yes = has_avx512();
    return yes;
}

constexpr size_t kVectorRun = 256;

// The points [n, end) in runs of at most kVectorRun, each a multiple of 8, for an AVX-512
// kernel: kernel(n, run, done) computes the chunks of eight it can and says which in done;
// point(n + i, i) computes the points of the others; after(n, run) follows each run. Returns
// where the runs end (the last end - n mod 8 points are left to the caller).
template <typename Kernel, typename Point, typename After>
size_t vector_runs(size_t n, size_t end, Kernel kernel, Point point, After after) {
    uint8_t done[kVectorRun / 8];
    while (end - n >= 8) {
        const size_t run = std::min(kVectorRun, (end - n) / 8 * 8);
        kernel(n, run, done);
        for (size_t i = 0; i < run; ++i)
            if (!done[i / 8]) point(n + i, i);  // a chunk with a point off the table
        after(n, run);
        n += run;
    }
    return n;
}

// Whether index-space coordinates fit the integer voxel grid with room for a stencil (NaN does
// not): converting anything else to int would be undefined.
inline bool in_index_range(const Vec3d &p) {
    constexpr double kLimit = 1 << 30;
    return std::abs(p[0]) < kLimit && std::abs(p[1]) < kLimit && std::abs(p[2]) < kLimit;
}

// floor(x) for |x| < 2^31 (in_index_range): one conversion and a compare, where std::floor
// without SSE4.1 takes a dozen instructions.
inline int floor_int(double x) {
    const int i = int(x);
    return i - int(x < double(i));
}

// Leaf values by leaf origin for a run of nearby points. A block straddles up to eight
// leaves, and the accessor caches only one, so most of its probes would descend the tree
// again; the leaves around consecutive contour points stay the same, and a direct-mapped table
// of the 4x4x4 leaves around them answers those probes at once.
class LeafCache {
public:
    explicit LeafCache(const Grid &g) : index_(g.impl().leaf_index()), acc_(G(g).constTree()) {}
    // The 512 values (x, y, z) at 64x + 8y + z of the leaf holding voxel c. A region without a
    // leaf (a tile or the background) is one constant: a buffer of 512 copies of it, so that
    // callers index every region alike.
    // Inlined: as a call it took a third of the gradient kernel's time.
    __attribute__((always_inline)) const float *get(const Coord &c) {
        const int slot = ((c[0] >> 3) & 3) | ((c[1] >> 3) & 3) << 2 | ((c[2] >> 3) & 3) << 4;
        const int32_t *key = keys_[slot];
        const Coord origin(c[0] & ~7, c[1] & ~7, c[2] & ~7);
        if (!(filled_ >> slot & 1) || key[0] != origin[0] || key[1] != origin[1] ||
            key[2] != origin[2])
            load(slot, origin);
        return data_[slot];
    }

private:
    __attribute__((noinline)) void load(int slot, const Coord &origin) {
        filled_ |= uint64_t(1) << slot;
        std::copy(origin.data(), origin.data() + 3, keys_[slot]);
        if (const float *values = index_.find(origin)) {
            data_[slot] = values;
            return;
        }
        data_[slot] = constants_.get(acc_.getValue(origin));
    }

    const LeafIndex &index_;
    ReadAccessor acc_;     // for the values of the regions without a leaf
    // Slots are written on first use only (a one-point batch must not pay for 64): bit s of
    // filled_ says whether slot s holds a leaf origin and its values.
    uint64_t filled_ = 0;
    int32_t keys_[64][3];
    const float *data_[64];
    ConstantBuffers constants_;
};

// The leaves an N^3 block of voxels from lo reaches (N <= 8): P[a][b][d] for side a, b, d of
// the leaf boundaries along x, y, z, looked up only where the block crosses that boundary
// (null otherwise; for the gradient's 4^3 blocks, 2.6 leaves of 8 on average). Written out
// and inlined: as a loop over the eight sides, its flags and indices lived on the stack.
template <int N>
__attribute__((always_inline)) inline void block_leaves(LeafCache &leaves, const Coord &lo,
                                                        const float *(&P)[2][2][2]) {
    constexpr int D = N - 1;
    const bool cx = (lo[0] & 7) > 8 - N, cy = (lo[1] & 7) > 8 - N, cz = (lo[2] & 7) > 8 - N;
    const auto at = [&](bool crossed, int a, int b, int d) __attribute__((always_inline)) {
        return crossed ? leaves.get(lo.offsetBy(D * a, D * b, D * d)) : nullptr;
    };
    P[0][0][0] = leaves.get(lo);
    P[0][0][1] = at(cz, 0, 0, 1);
    P[0][1][0] = at(cy, 0, 1, 0);
    P[0][1][1] = at(cy && cz, 0, 1, 1);
    P[1][0][0] = at(cx, 1, 0, 0);
    P[1][0][1] = at(cx && cz, 1, 0, 1);
    P[1][1][0] = at(cx && cy, 1, 1, 0);
    P[1][1][1] = at(cx && cy && cz, 1, 1, 1);
}

// BoxSampler::sample, bitwise the same (its trilinearInterpolation on the same eight values),
// with the corners read from the leaves' buffers through the cache instead of eight accessor
// look-ups.
inline float box_sample(LeafCache &leaves, const Vec3d &p) {
    const Coord c(floor_int(p[0]), floor_int(p[1]), floor_int(p[2]));
    const int l0 = c[0] & 7, l1 = c[1] & 7, l2 = c[2] & 7;
    const float *P[2][2][2];
    block_leaves<2>(leaves, c, P);
    float v[2][2][2];
    for (int i = 0; i < 2; ++i)
        for (int j = 0; j < 2; ++j)
            for (int k = 0; k < 2; ++k) {
                const int x = l0 + i, y = l1 + j, z = l2 + k;
                v[i][j][k] = P[x >> 3][y >> 3][z >> 3][64 * (x & 7) + 8 * (y & 7) + (z & 7)];
            }
    return openvdb::tools::BoxSampler::trilinearInterpolation(v, p - c.asVec3d());
}

void sample_world(const Grid &g, rust::Slice<const double> points, rust::Slice<double> out) {
    require(points.size() == 3 * out.size(), "sample sizes");
    const FloatGrid &grid = G(g);
    const auto &x = grid.transform();
    const double *xyz = points.data();
    double *o = out.data();
    // The AVX-512 kernel maps world to index space by 1 / h, which is worldToIndex bit for bit
    // only for a scale map (the transform of every grid this library makes). Asked per batch
    // only: the map's type is a string.
    const auto scale_map = [&] {
        const auto map = x.baseMap();
        return map->isType<openvdb::math::UniformScaleMap>() ||
               map->isType<openvdb::math::ScaleMap>();
    };
    const DenseLeaves *table = nullptr;
    double inv_h = 0.0;
    if (out.size() >= 8 && avx512() && scale_map()) {
        table = g.impl().dense_leaves();
        inv_h = 1.0 / grid.voxelSize()[0];
    }
    const auto point = [&](LeafCache &leaves, size_t i) __attribute__((always_inline)) {
        const Vec3d p = x.worldToIndex(Vec3d(xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]));
        if (in_index_range(p)) {
            o[i] = box_sample(leaves, p);
        } else {
            // Far outside every leaf the background holds; a non-finite point has no value.
            o[i] = std::isfinite(p[0] + p[1] + p[2]) ? double(grid.background())
                                                     : std::numeric_limits<double>::quiet_NaN();
        }
    };
    // Two loops, not one with a branch: one point a call took 76 ns so, 80 with the branch
    // (74 before there was a vector path).
    if (!table) {
        return for_point_blocks(out.size(), [&](size_t begin, size_t end) {
            LeafCache leaves(g);
            for (size_t i = begin; i < end; ++i) point(leaves, i);
        });
    }
    for_point_blocks(out.size(), [&](size_t begin, size_t end) {
        LeafCache leaves(g);
        const auto kernel = [&](size_t n, size_t run, uint8_t *done) {
            samples_avx512(*table, xyz + 3 * n, run, inv_h, o + n, done);
        };
        const auto fallback = [&](size_t m, size_t) { point(leaves, m); };
        size_t i = vector_runs(begin, end, kernel, fallback, [](size_t, size_t) {});
        for (; i < end; ++i) point(leaves, i);
    });
}

// Four floats, one SIMD register (GCC/Clang vector extension: SSE on x86-64, NEON on ARM).
typedef float v4f __attribute__((vector_size(16)));

inline v4f load4(const float *p) {
    v4f v;
    std::memcpy(&v, p, sizeof v);
    return v;
}

// The leaves of a stencil block addressed as one array: voxel (x, y, z) of the block's frame,
// counted from the origin of lo's leaf (each index below 16), is at address
// Q[x >> 3][y >> 3][z >> 3] + sizeof(float) (64x + 8y + z). A row's address is then a table
// entry plus an offset, with no per-voxel leaf arithmetic. Integers, not pointers: the shifted
// addresses lie outside their leaves, and forming such a pointer is undefined. (Entries for
// leaves the block does not reach come from null and are never read.)
using BlockAddresses = uintptr_t[2][2][2];

inline void block_addresses(const float *const (&P)[2][2][2], BlockAddresses &Q) {
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
            for (int d = 0; d < 2; ++d)
                Q[a][b][d] = reinterpret_cast<uintptr_t>(P[a][b][d]) -
                             sizeof(float) * (512 * a + 64 * b + 8 * d);
}

// The twelve z-rows of four that the gradient stencil of a cell reads, R[i][j][k] = voxel
// lo + (i, j, k) (the four corner rows are not read). Shift S > 0: the rows cross the z
// boundary, and are lanes S.. of z = 4..7 of the first leaf followed by z = 0..3 of the second.
// Inlined: out of line, the shifted versions spilled to the stack and took a quarter of the
// kernel's time.
template <int S>
__attribute__((always_inline)) inline void gather_rows(v4f (&R)[4][4], const BlockAddresses &Q,
                                                       int l0, int l1, int l2) {
    const uintptr_t base = sizeof(float) * uintptr_t(64 * l0 + 8 * l1);
    const auto at = [](uintptr_t address) __attribute__((always_inline)) {
        return load4(reinterpret_cast<const float *>(address));
    };
    const auto row = [&](int i, int j) __attribute__((always_inline)) {
        const uintptr_t *q = Q[(l0 + i) >> 3][(l1 + j) >> 3];
        const uintptr_t o = base + sizeof(float) * (64 * i + 8 * j);
        if constexpr (S == 0) {
            R[i][j] = at(q[0] + o + sizeof(float) * l2);
        } else {
            R[i][j] = __builtin_shufflevector(at(q[0] + o + 4 * sizeof(float)),
                                              at(q[1] + o + 8 * sizeof(float)), S, S + 1, S + 2,
                                              S + 3);
        }
    };
    for (int t = 1; t < 3; ++t) {
        row(0, t), row(3, t), row(t, 0), row(t, 3), row(t, 1), row(t, 2);
    }
}

// Central differences of trilinear samples one voxel apart at points (twice the index-space
// gradient). Trilinear interpolation commutes with shifts, so that is the trilinear
// interpolation of the cell corners' central differences, which read 32 voxels of the 4x4x4
// block around the cell: gathered as z-rows of four, one vector load each, the differences
// taken on whole rows. Calls finish(first, n, d) for consecutive runs of n points from
// `first`, with their differences in d (x, y, z per point; floats, as the kernel computes
// them); points off the index range get NaN (non-finite input) or zero (far outside every
// leaf: the background is constant there).
template <typename Finish>
void index_gradients(const Grid &g, const double *xyz, size_t count, Finish finish) {
    const FloatGrid &grid = G(g);
    const double inv_h = 1.0 / grid.voxelSize()[0];  // as OpenVDB's scale map: check_transform
    // Batches go eight points at a time through the AVX-512 kernel where the CPU has it and the
    // grid a dense leaf table; its results are this kernel's bit for bit.
    const DenseLeaves *table = avx512() && count >= 8 ? g.impl().dense_leaves() : nullptr;
    for_point_blocks(count, [&, finish](size_t begin, size_t end) {
        // Locals, not captures: the output stores could alias captured values, which would
        // then be reloaded for every point.
        const double *const in = xyz;
        const double scale = inv_h;
        const Finish done_run = finish;
        LeafCache leaves(g);
        v4f R[4][4] = {};
        Coord last(std::numeric_limits<int>::min());
        const auto point = [&](size_t n, float *d) __attribute__((always_inline)) {
            const Vec3d p(in[3 * n] * scale, in[3 * n + 1] * scale, in[3 * n + 2] * scale);
            if (!in_index_range(p)) {
                const bool finite = std::isfinite(p[0] + p[1] + p[2]);
                std::fill(d, d + 3, finite ? 0.0f : std::numeric_limits<float>::quiet_NaN());
                return;
            }
            const Coord c(floor_int(p[0]), floor_int(p[1]), floor_int(p[2]));
            const Coord lo = c - Coord(1);
            if (lo != last) {
                // Consecutive contour points often share a cell: then the rows are already read.
                last = lo;
                const int l0 = lo[0] & 7, l1 = lo[1] & 7, l2 = lo[2] & 7;
                const float *P[2][2][2];
                block_leaves<4>(leaves, lo, P);
                BlockAddresses Q;
                block_addresses(P, Q);
                switch (l2 > 4 ? l2 - 4 : 0) {
                    case 0: gather_rows<0>(R, Q, l0, l1, l2); break;
                    case 1: gather_rows<1>(R, Q, l0, l1, l2); break;
                    case 2: gather_rows<2>(R, Q, l0, l1, l2); break;
                    default: gather_rows<3>(R, Q, l0, l1, l2); break;
                }
            }
            const float fx = float(p[0] - c[0]), fy = float(p[1] - c[1]), fz = float(p[2] - c[2]);
            const float gx = 1 - fx, gy = 1 - fy, gz = 1 - fz;
            // Lanes 1 and 2 (the cell's z corners) of the x and y differences.
            const v4f X = gy * (gx * (R[2][1] - R[0][1]) + fx * (R[3][1] - R[1][1])) +
                          fy * (gx * (R[2][2] - R[0][2]) + fx * (R[3][2] - R[1][2]));
            const v4f Y = gx * (gy * (R[1][2] - R[1][0]) + fy * (R[1][3] - R[1][1])) +
                          fx * (gy * (R[2][2] - R[2][0]) + fy * (R[2][3] - R[2][1]));
            // The cell's four z-rows interpolated in x and y; z differences within the row.
            const v4f S = gx * (gy * R[1][1] + fy * R[1][2]) + fx * (gy * R[2][1] + fy * R[2][2]);
            d[0] = gz * X[1] + fz * X[2];
            d[1] = gz * Y[1] + fz * Y[2];
            d[2] = gz * (S[2] - S[0]) + fz * (S[3] - S[1]);
        };
        size_t n = begin;
        if (table) {
            float d[3 * kVectorRun];  // a run's differences
            const auto kernel = [&](size_t first, size_t run, uint8_t *done) {
                gradients_avx512(*table, in + 3 * first, run, scale, d, done);
            };
            const auto fallback = [&](size_t m, size_t i) { point(m, d + 3 * i); };
            n = vector_runs(begin, end, kernel, fallback, [&](size_t first, size_t run) {
                done_run(first, run, static_cast<const float *>(d));
            });
        }
        for (; n < end; ++n) {
            float d[3];
            point(n, d);
            done_run(n, 1, static_cast<const float *>(d));
        }
    });
}

void gradient_world(const Grid &g, rust::Slice<const double> points, rust::Slice<double> out) {
    require(points.size() == out.size() && points.size() % 3 == 0, "gradient sizes");
    const double inv2h = 0.5 / G(g).voxelSize()[0];
    double *o = out.data();
    index_gradients(g, points.data(), out.size() / 3, [=](size_t first, size_t n, const float *d) {
        for (size_t i = 0; i < 3 * n; ++i) o[3 * first + i] = double(d[i]) * inv2h;
    });
}

void normal_world(const Grid &g, rust::Slice<const double> points, rust::Slice<double> normals,
                  rust::Slice<double> magnitudes) {
    require(points.size() == normals.size() && points.size() == 3 * magnitudes.size(),
            "normal sizes");
    const double inv2h = 0.5 / G(g).voxelSize()[0];
    double *o = normals.data(), *m = magnitudes.data();
    const auto finish = [=](size_t first, size_t n, const float *d) {
        for (size_t i = 0; i < n; ++i) {
            const Vec3d v(d[3 * i], d[3 * i + 1], d[3 * i + 2]);
            const double len = v.length();
            // A zero gradient has no direction: the zero vector. NaN (a non-finite point) stays
            // NaN.
            const double s = len > 0 ? 1 / len : 0;
            for (int a = 0; a < 3; ++a) o[3 * (first + i) + a] = v[a] * s;
            m[first + i] = len * inv2h;
        }
    };
    index_gradients(g, points.data(), magnitudes.size(), finish);
}

namespace {
typedef int32_t v4i __attribute__((vector_size(16)));

// Lane k all ones where bit k of the index is set: four bits of a value mask as a lane mask.
constexpr std::array<v4i, 16> kNibbleMasks = [] {
    std::array<v4i, 16> m{};
    for (int b = 0; b < 16; ++b) m[b] = v4i{-(b & 1), -(b >> 1 & 1), -(b >> 2 & 1), -(b >> 3 & 1)};
    return m;
}();

// The lowest active value of each voxel slab of a leaf along axis A, or 0 where none is below
// 0, taken on z-rows of four with the value mask as lane masks (a voxel at a time through the
// mask's set bits, the whole scan took 2.3 times as long).
template <int A>
void slab_minima(const LeafT &leaf, float (&low)[8]) {
    const float *d = leaf.buffer().data();
    const auto &mask = leaf.getValueMask();
    // Inactive voxels read as 0, which cannot lower a minimum that starts at 0.
    v4f acc[8] = {};
    const auto lower = [](v4f &m, v4f v) { m = v < m ? v : m; };
    for (int x = 0; x < 8; ++x) {
        const uint64_t word = mask.template getWord<uint64_t>(x);  // bit 8y + z: voxel (x,y,z)
        for (int y = 0; y < 8; ++y) {
            const unsigned bits = unsigned(word >> (8 * y)) & 0xff;
            const v4f a = v4f(v4i(load4(d + 64 * x + 8 * y)) & kNibbleMasks[bits & 15]);
            const v4f b = v4f(v4i(load4(d + 64 * x + 8 * y + 4)) & kNibbleMasks[bits >> 4]);
            if constexpr (A == 2) {
                lower(acc[0], a), lower(acc[1], b);
            } else {
                v4f m = a;
                lower(m, b);
                lower(acc[A == 0 ? x : y], m);
            }
        }
    }
    for (int s = 0; s < 8; ++s) {
        if constexpr (A == 2) {
            low[s] = acc[s >> 2][s & 3];
        } else {
            float m = 0.0f;
            for (int k = 0; k < 4; ++k) m = acc[s][k] < m ? acc[s][k] : m;
            low[s] = m;
        }
    }
}
}  // namespace

bool surface_extent(const Grid &g, uint8_t axis, rust::Slice<double> out) {
    require(axis < 3 && out.size() == 2, "surface_extent arguments");
    const auto &leaves = g.impl().leaf_array();
    const double h = G(g).voxelSize()[0];
    using Range = std::pair<double, double>;
    const Range none(std::numeric_limits<double>::infinity(),
                     -std::numeric_limits<double>::infinity());
    const Range r = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, leaves.size(), 64), none,
        [&](const tbb::blocked_range<size_t> &b, Range acc) {
            for (size_t l = b.begin(); l < b.end(); ++l) {
                // Per voxel slab along the axis, the lowest inside value: rounding is
                // monotone, so x + min(phi) and x - min(phi) are the slab's extremes exactly.
                const LeafT &leaf = *leaves[l];
                float low[8];
                switch (axis) {
                    case 0: slab_minima<0>(leaf, low); break;
                    case 1: slab_minima<1>(leaf, low); break;
                    default: slab_minima<2>(leaf, low); break;
                }
                for (int s = 0; s < 8; ++s) {
                    if (!(low[s] < 0.0f)) continue;
                    const double x = double(leaf.origin()[axis] + s) * h;
                    acc.first = std::min(acc.first, x + double(low[s]));
                    acc.second = std::max(acc.second, x - double(low[s]));
                }
            }
            return acc;
        },
        [](Range a, const Range &b) {
            return Range(std::min(a.first, b.first), std::max(a.second, b.second));
        });
    out.data()[0] = r.first;
    out.data()[1] = r.second;
    return r.first <= r.second;
}

std::unique_ptr<Buffers> active_voxels(const Grid &g, size_t first_leaf, size_t max_leaves) {
    const auto &leaves = g.impl().leaf_array();
    const size_t end = std::min(leaves.size(), first_leaf + std::min(max_leaves, leaves.size()));
    auto out = std::make_unique<Buffers>();
    auto &coords = out->ints;
    auto &values = out->floats;
    for (size_t l = first_leaf; l < end; ++l) {
        for (auto it = leaves[l]->cbeginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            coords.push_back(c[0]);
            coords.push_back(c[1]);
            coords.push_back(c[2]);
            values.push_back(*it);
        }
    }
    out->split = end;
    return out;
}

std::unique_ptr<Buffers> section_tiles(const Grid &g, uint8_t axis, int32_t k, double t) {
    require(axis < 3 && t >= 0.0 && t < 1.0, "section arguments");
    const FloatGrid &grid = G(g);
    check_transform(grid);
    const int a = axis, u = axis_u(a), v = axis_v(a);
    const int planes = t > 0.0 ? 2 : 1;
    // Planes k and k+1 cut the same leaves unless k+1 starts a new 8-voxel slab; only then are
    // the two planes' leaves matched by tile key.
    const bool same_slab = planes == 1 || ((k + 1) & 7) != 0;
    std::unordered_map<int64_t, size_t> index;
    std::vector<std::array<const LeafT *, 2>> leaves;
    std::vector<std::pair<int32_t, int32_t>> keys;
    for (int p = 0; p < (same_slab ? 1 : 2); ++p) {
        auto on_leaf = [&](const LeafT &leaf, const Coord &o) {
            const int32_t tu = o[u] >> 3, tv = o[v] >> 3;
            if (same_slab) {
                keys.emplace_back(tu, tv);
                leaves.push_back({&leaf, &leaf});
                return;
            }
            auto [it, fresh] = index.emplace(tile_key(tu, tv), keys.size());
            if (fresh) {
                keys.emplace_back(tu, tv);
                leaves.push_back({nullptr, nullptr});
            }
            leaves[it->second][p] = &leaf;
        };
        const int kp = k + p;
        const auto &root = grid.tree().root();
        for (auto it = root.cbeginChildOn(); it; ++it) {
            const Coord o = it->origin();
            if (kp >= o[a] && kp < o[a] + int(FloatTree::RootNodeType::ChildNodeType::DIM))
                visit_plane_leaves(*it, a, kp, on_leaf);
        }
    }
    auto out = std::make_unique<Buffers>();
    auto &ints = out->ints;
    auto &floats = out->floats;
    ReadAccessor acc(grid.constTree());
    const auto mix = [&](float lo, float hi) {
        return planes == 1 ? lo : float((1.0 - t) * double(lo) + t * double(hi));
    };
    // Local strides of u and v inside a leaf (offset = x*64 + y*8 + z).
    const int stride[3] = {64, 8, 1};
    // Leaf slices with no active voxel hold one signed background value: they become constant
    // tiles after one read, instead of 64 reads scattered over up to 32 cache lines (a plane
    // through a thin plate cuts leaves all over its area, nearly all inactive in the plane).
    const auto slice_inactive = [&](const LeafT &leaf, int local) {
        const auto &mask = leaf.getValueMask();
        const auto w = [&](int n) { return mask.template getWord<uint64_t>(n); };
        static constexpr uint64_t zbits = 0x0101010101010101ull;
        switch (a) {
            case 0: return w(local) == 0;
            case 1: {
                uint64_t any = 0;
                for (int x = 0; x < 8; ++x) any |= w(x) & (0xFFull << (8 * local));
                return any == 0;
            }
            default: {
                uint64_t any = 0;
                for (int x = 0; x < 8; ++x) any |= w(x) & (zbits << local);
                return any == 0;
            }
        }
    };
    // Two parallel passes over the tiles (a plane through a large part cuts tens of thousands
    // of leaves): classify each as flat (one value) or dense, then copy the dense ones to their
    // place, so the output order stays that of the traversal.
    const size_t nk = keys.size();
    std::vector<char> is_dense(nk, 0);
    std::vector<float> flat_value(nk, 0.0f);
    // Grains large enough that a small section stays on the calling thread: waking a worker
    // costs more than classifying a few thousand leaves.
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nk, 4096), [&](const tbb::blocked_range<size_t> &r) {
        for (size_t n = r.begin(); n < r.end(); ++n) {
            float first[2] = {0.0f, 0.0f};
            bool flat = true;
            for (int p = 0; p < planes && flat; ++p) {
                const LeafT *leaf = leaves[n][p];
                const int local = (k + p) & 7;
                flat = leaf && slice_inactive(*leaf, local);
                if (flat) first[p] = leaf->buffer().data()[local * stride[a]];
            }
            is_dense[n] = !flat;
            flat_value[n] = mix(first[0], first[planes - 1]);
        }
    });
    std::vector<size_t> slot(nk);
    size_t dense_count = 0;
    for (size_t n = 0; n < nk; ++n) slot[n] = is_dense[n] ? dense_count++ : 0;
    out->split = dense_count;
    ints.resize(2 * nk);
    floats.resize(64 * dense_count + (nk - dense_count));
    size_t flat_at = dense_count;
    for (size_t n = 0; n < nk; ++n) {
        const size_t at = is_dense[n] ? slot[n] : flat_at++;
        ints[2 * at] = keys[n].first;
        ints[2 * at + 1] = keys[n].second;
        if (!is_dense[n]) floats[64 * dense_count + (at - dense_count)] = flat_value[n];
    }
    tbb::parallel_for(tbb::blocked_range<size_t>(0, nk, 1024), [&](const tbb::blocked_range<size_t> &r) {
        ReadAccessor acc(grid.constTree());
        float vals[2][64];
        for (size_t n = r.begin(); n < r.end(); ++n) {
            if (!is_dense[n]) continue;
            for (int p = 0; p < planes; ++p) {
                const LeafT *leaf = leaves[n][p];
                if (leaf) {
                    const float *data = leaf->buffer().data();
                    const int base = ((k + p) & 7) * stride[a];
                    for (int j = 0; j < 8; ++j)
                        for (int i = 0; i < 8; ++i)
                            vals[p][i + 8 * j] = data[base + i * stride[u] + j * stride[v]];
                } else {
                    Coord c;
                    c[a] = k + p;
                    for (int j = 0; j < 8; ++j) {
                        c[v] = keys[n].second * 8 + j;
                        for (int i = 0; i < 8; ++i) {
                            c[u] = keys[n].first * 8 + i;
                            vals[p][i + 8 * j] = acc.getValue(c);
                        }
                    }
                }
            }
            float *dst = floats.data() + 64 * slot[n];
            for (int q = 0; q < 64; ++q) dst[q] = mix(vals[0][q], vals[planes - 1][q]);
        }
    });
    if (keys.empty()) return out;
    // Regions next to the band tiles hold one constant each (an inactive tile or the background,
    // signed): read it once per neighbouring 8x8 block so cells across tile borders see the sign.
    // A byte per tile position over the tiles' bounding box (the plane's area / 64) marks the
    // band tiles and the neighbours already emitted; a hash map does when that box is mostly
    // empty (parts far apart: 120 m of plane at 0.2 mm would be gigabytes of bytes).
    int32_t u0 = keys[0].first, u1 = u0, v0 = keys[0].second, v1 = v0;
    for (const auto &[tu, tv] : keys) {
        u0 = std::min(u0, tu), u1 = std::max(u1, tu), v0 = std::min(v0, tv), v1 = std::max(v1, tv);
    }
    const int64_t w = int64_t(u1) - u0 + 3, hgt = int64_t(v1) - v0 + 3;
    const bool compact = w * hgt <= int64_t(64 * keys.size()) + (int64_t(1) << 20);
    std::vector<uint8_t> mark(compact ? size_t(w * hgt) : 0, 0);
    std::unordered_map<int64_t, uint8_t> sparse_mark;
    const auto at = [&](int32_t tu, int32_t tv) -> uint8_t & {
        const int64_t n = (int64_t(tv) - v0 + 1) * w + (int64_t(tu) - u0 + 1);
        return compact ? mark[size_t(n)] : sparse_mark[n];
    };
    for (const auto &[tu, tv] : keys) at(tu, tv) = 1;
    for (size_t n = 0; n < keys.size(); ++n) {
        if (!is_dense[n]) continue;  // borders of constant tiles with absent ones are no borders
        for (int dv = -1; dv <= 1; ++dv) {
            for (int du = -1; du <= 1; ++du) {
                const int32_t tu = keys[n].first + du, tv = keys[n].second + dv;
                uint8_t &m = at(tu, tv);
                if (m) continue;
                m = 2;
                float c2[2];
                for (int p = 0; p < planes; ++p) {
                    Coord c;
                    c[a] = k + p;
                    c[u] = tu * 8;
                    c[v] = tv * 8;
                    c2[p] = acc.getValue(c);
                }
                ints.push_back(tu);
                ints.push_back(tv);
                floats.push_back(mix(c2[0], c2[planes - 1]));
            }
        }
    }
    return out;
}

std::unique_ptr<Buffers> dense_plane_via_clip(const Grid &g, uint8_t axis, int32_t k) {
    require(axis < 3, "axis");
    auto out = std::make_unique<Buffers>();
    const FloatGrid &grid = G(g);
    check_transform(grid);
    const int a = axis, u = axis_u(a), v = axis_v(a);
    const double h = grid.voxelSize()[0];
    openvdb::CoordBBox all = grid.evalActiveVoxelBoundingBox();
    if (all.empty()) return out;
    // The paper's route: clip a one-voxel slab (k*h + h/2: clip floors both corners to index k),
    // then copy the slab densely.
    Vec3d lo = grid.indexToWorld(all.min().asVec3d()), hi = grid.indexToWorld(all.max().asVec3d());
    lo[a] = hi[a] = k * h + 0.5 * h;
    const FloatGrid::Ptr slab = openvdb::tools::clip(grid, openvdb::BBoxd(lo, hi), true);
    openvdb::CoordBBox box = slab->evalActiveVoxelBoundingBox();
    if (box.empty()) return out;
    openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box);
    openvdb::tools::copyToDense(*slab, dense);
    out->ints = {box.min()[u], box.min()[v], box.max()[u], box.max()[v]};
    const int nu = box.max()[u] - box.min()[u] + 1, nv = box.max()[v] - box.min()[v] + 1;
    auto &values = out->floats;
    values.reserve(size_t(nu) * size_t(nv));
    Coord c;
    c[a] = k;
    for (int j = 0; j < nv; ++j) {
        c[v] = box.min()[v] + j;
        for (int i = 0; i < nu; ++i) {
            c[u] = box.min()[u] + i;
            values.push_back(dense.getValue(c));
        }
    }
    return out;
}

namespace {
// io::File::write checks neither the writes nor the close of its stream: a full disk leaves a
// short file without an error. This archive writes to a stream we own and check.
class CheckedArchive : public openvdb::io::Archive {
public:
    void write_to(std::ostream &os, const openvdb::GridCPtrVec &grids, bool seekable) const {
        Archive::write(os, grids, seekable);
    }
};

// The OS error of a failed stream operation, as "errno N: text" (read back by src/vdb.rs).
[[noreturn]] void throw_os_error(const std::string &what) {
    const int e = errno;
    throw openvdb::IoError("errno " + std::to_string(e) + ": " + what + ": " + std::strerror(e));
}
}  // namespace

uint64_t write_vdb(const Grid &g, rust::Str path, bool seekable) {
    ensure_init();
    const std::string name(path);
    std::ofstream os(name, std::ios_base::out | std::ios_base::binary | std::ios_base::trunc);
    if (!os) throw_os_error("cannot open " + name);
    errno = 0;
    CheckedArchive().write_to(os, openvdb::GridCPtrVec{g.impl().grid}, seekable);
    os.flush();
    if (!os) throw_os_error("writing " + name);
    const std::streamoff written = seekable ? std::streamoff(os.tellp()) : 0;
    os.close();
    if (os.fail()) throw_os_error("closing " + name);
    return uint64_t(written);
}

std::unique_ptr<Grid> read_vdb(rust::Str path, rust::Str name) {
    ensure_init();
    openvdb::io::File file{std::string(path)};
    // Read everything now: delayed loading maps the file and reads leaves later, trusting
    // the offsets and sizes in its "file_delayed_load" metadata.
    file.open(/*delayLoad=*/false);
    std::string wanted(name);
    for (auto it = file.beginName(); it != file.endName(); ++it) {
        const std::string gname = it.gridName();
        if (!wanted.empty() && gname != wanted) continue;
        const openvdb::GridBase::Ptr meta = file.readGridMetadata(gname);
        const bool ok = meta->isType<FloatGrid>() && meta->getGridClass() == openvdb::GRID_LEVEL_SET;
        if (!ok) {
            if (!wanted.empty())
                throw openvdb::TypeError("grid '" + gname + "' is not a float level set");
            continue;
        }
        FloatGrid::Ptr grid = openvdb::gridPtrCast<FloatGrid>(file.readGrid(gname));
        file.close();
        check_transform(*grid);
        return wrap(grid);
    }
    file.close();
    if (!wanted.empty()) throw openvdb::LookupError("no grid named '" + wanted + "' in the file");
    throw openvdb::LookupError("the file holds no float level-set grid");
}

// Surface pathing: a wider narrow band for gradients. tools::dilateSdf (fast sweeping, explicitly
// instantiated) adds `dilation` layers of voxels on both sides, solving the eikonal equation
// outwards from the existing band (values near the surface change by ~0.003 h at most on a
// sphere). Its result's background is wider than the band, so it is set to half_width * h:
// voxels beyond the new band then read the clamped distance.
std::unique_ptr<Grid> widen_level_set(const Grid &g, int32_t dilation, double half_width) {
    require(dilation >= 1, "dilation");
    const FloatGrid &src = G(g);
    FloatGrid::Ptr out =
        openvdb::tools::dilateSdf(src, int(dilation), openvdb::tools::NN_FACE_EDGE_VERTEX);
    if (!out) throw std::runtime_error("dilateSdf returned no grid");
    const float bg = float(half_width * src.voxelSize()[0]);
    openvdb::tools::changeLevelSetBackground(out->tree(), bg);
    out->setName(src.getName());
    return wrap(out);
}

void shift_level_set(Grid &g, double distance, double half_width) {
    FloatGrid &grid = modify(g);
    const float bg = float(half_width * grid.voxelSize()[0]);
    require(std::isfinite(distance) && bg > 0, "level set shift");
    const float d = float(distance);
    // φ − d is the distance to the offset surface (exact where φ is); values past the new band
    // become inactive ±bg, and uniform nodes tiles.
    for (auto it = grid.tree().beginValueAll(); it; ++it) {
        const float v = std::clamp(*it - d, -bg, bg);
        const bool on = std::abs(v) < bg;
        it.setValue(v);
        if (it.isVoxelValue()) it.setActiveState(on);
        else if (!on) it.setActiveState(false);
    }
    openvdb::tools::changeLevelSetBackground(grid.tree(), bg);
    openvdb::tools::pruneLevelSet(grid.tree());
}

}  // namespace levelset_grid
