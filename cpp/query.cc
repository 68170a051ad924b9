// The point-query engine: batched samples, gradients and normals (scalar kernels here, the
// AVX-512 ones in stencil_avx512.cc), voxel reads, and scans of the active voxels; with the
// caches they build from a grid's tree (leaf array, leaf index, dense region table).
#include "levelset-grid/cpp/query.h"

#include "levelset-grid/cpp/grid_impl.h"
#include "levelset-grid/src/ffi.rs.h"

#include <openvdb/tools/Interpolation.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstring>
#include <limits>
#include <mutex>
#include <vector>

namespace levelset_grid {

// Points cross as three packed doubles, read in place.
static_assert(sizeof(Point3) == 3 * sizeof(double), "Point3 layout");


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

struct Grid::Impl::Caches {
    std::once_flag leaves_once;
    std::vector<const LeafT *> leaves;
    std::once_flag index_once;
    std::unique_ptr<LeafIndex> index;
    // Null where the grid is too sparse for it.
    std::once_flag table_once;
    std::unique_ptr<LeafTable> table;
};

Grid::Impl::Impl(FloatGrid::Ptr g) : grid(std::move(g)), caches(std::make_unique<Caches>()) {}
Grid::Impl::~Impl() = default;

void Grid::Impl::reset_caches() { caches = std::make_unique<Caches>(); }

const std::vector<const LeafT *> &Grid::Impl::leaf_array() const {
    Caches &c = *caches;
    std::call_once(c.leaves_once, [&] {
        c.leaves.reserve(grid->tree().leafCount());
        for (auto it = grid->tree().cbeginLeaf(); it; ++it) c.leaves.push_back(it.getLeaf());
    });
    return c.leaves;
}

const LeafIndex &Grid::Impl::leaf_index() const {
    Caches &c = *caches;
    std::call_once(c.index_once, [&] { c.index = std::make_unique<LeafIndex>(leaf_array()); });
    return *c.index;
}

const DenseLeaves *Grid::Impl::dense_leaves() const {
    Caches &c = *caches;
    std::call_once(c.table_once, [&] { c.table = LeafTable::build(grid->tree(), leaf_index()); });
    return c.table ? &c.table->view() : nullptr;
}

void values_at(const Grid &g, rust::Slice<const Ijk> ijk, rust::Slice<float> out) {
    require(ijk.size() == out.size(), "values_at sizes");
    ReadAccessor acc(G(g).constTree());
    const Ijk *c = ijk.data();
    float *o = out.data();
    for (size_t i = 0; i < out.size(); ++i) o[i] = acc.getValue(Coord(c[i].i, c[i].j, c[i].k));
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
// where the runs end (the last end - n mod 8 points are left to the caller), and adds the
// points the kernel computed to `vector_points`.
template <typename Kernel, typename Point, typename After>
size_t vector_runs(size_t n, size_t end, Kernel kernel, Point point, After after,
                   std::atomic<size_t> &vector_points) {
    uint8_t done[kVectorRun / 8];
    size_t computed = 0;
    while (end - n >= 8) {
        const size_t run = std::min(kVectorRun, (end - n) / 8 * 8);
        kernel(n, run, done);
        for (size_t c = 0; c < run / 8; ++c) computed += done[c] ? 8 : 0;
        for (size_t i = 0; i < run; ++i)
            if (!done[i / 8]) point(n + i, i);  // a chunk with a point off the table
        after(n, run);
        n += run;
    }
    vector_points.fetch_add(computed, std::memory_order_relaxed);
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

size_t sample_world(const Grid &g, rust::Slice<const Point3> points, rust::Slice<double> out,
                    PointKernel kernel) {
    require(points.size() == out.size(), "sample sizes");
    const FloatGrid &grid = G(g);
    const auto &x = grid.transform();
    const double *xyz = reinterpret_cast<const double *>(points.data());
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
    if (kernel == PointKernel::Auto && out.size() >= 8 && avx512() && scale_map()) {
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
        for_point_blocks(out.size(), [&](size_t begin, size_t end) {
            LeafCache leaves(g);
            for (size_t i = begin; i < end; ++i) point(leaves, i);
        });
        return 0;
    }
    std::atomic<size_t> vector_points{0};
    for_point_blocks(out.size(), [&](size_t begin, size_t end) {
        LeafCache leaves(g);
        const auto samples = [&](size_t n, size_t run, uint8_t *done) {
            samples_avx512(*table, xyz + 3 * n, run, inv_h, o + n, done);
        };
        const auto fallback = [&](size_t m, size_t) { point(leaves, m); };
        size_t i = vector_runs(begin, end, samples, fallback, [](size_t, size_t) {}, vector_points);
        for (; i < end; ++i) point(leaves, i);
    });
    return vector_points.load();
}

// Four floats, one SIMD register (GCC/Clang vector extension: SSE on x86-64, NEON on ARM).
typedef float v4f __attribute__((vector_size(16)));

inline v4f load4(const float *p) {
    v4f v;
    std::memcpy(&v, p, sizeof v);
    return v;
}

// Lanes S..S+3 of the eight lanes of a then b. __builtin_shufflevector is Clang's and GCC's
// from 12 on; GCC 11 has only __builtin_shuffle, which takes the lane indices as a vector.
template <int S>
inline v4f lanes_from(v4f a, v4f b) {
#if defined(__clang__) || __GNUC__ >= 12
    return __builtin_shufflevector(a, b, S, S + 1, S + 2, S + 3);
#else
    typedef int32_t v4i_mask __attribute__((vector_size(16)));
    return __builtin_shuffle(a, b, v4i_mask{S, S + 1, S + 2, S + 3});
#endif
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
            R[i][j] = lanes_from<S>(at(q[0] + o + 4 * sizeof(float)),
                                    at(q[1] + o + 8 * sizeof(float)));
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
size_t index_gradients(const Grid &g, const Point3 *points, size_t count, PointKernel kernel,
                       Finish finish) {
    const FloatGrid &grid = G(g);
    const double *xyz = reinterpret_cast<const double *>(points);
    const double inv_h = 1.0 / grid.voxelSize()[0];  // as OpenVDB's scale map: check_transform
    // Batches go eight points at a time through the AVX-512 kernel where the CPU has it and the
    // grid a dense leaf table; its results are this kernel's bit for bit.
    const DenseLeaves *table = kernel == PointKernel::Auto && avx512() && count >= 8
                                   ? g.impl().dense_leaves()
                                   : nullptr;
    std::atomic<size_t> vector_points{0};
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
            const auto gradients = [&](size_t first, size_t run, uint8_t *done) {
                gradients_avx512(*table, in + 3 * first, run, scale, d, done);
            };
            const auto fallback = [&](size_t m, size_t i) { point(m, d + 3 * i); };
            const auto after = [&](size_t first, size_t run) {
                done_run(first, run, static_cast<const float *>(d));
            };
            n = vector_runs(begin, end, gradients, fallback, after, vector_points);
        }
        for (; n < end; ++n) {
            float d[3];
            point(n, d);
            done_run(n, 1, static_cast<const float *>(d));
        }
    });
    return vector_points.load();
}

size_t gradient_world(const Grid &g, rust::Slice<const Point3> points, rust::Slice<Point3> out,
                      PointKernel kernel) {
    require(points.size() == out.size(), "gradient sizes");
    const double inv2h = 0.5 / G(g).voxelSize()[0];
    double *o = reinterpret_cast<double *>(out.data());
    const auto finish = [=](size_t first, size_t n, const float *d) {
        for (size_t i = 0; i < 3 * n; ++i) o[3 * first + i] = double(d[i]) * inv2h;
    };
    return index_gradients(g, points.data(), out.size(), kernel, finish);
}

size_t normal_world(const Grid &g, rust::Slice<const Point3> points, rust::Slice<Point3> normals,
                    rust::Slice<double> magnitudes, PointKernel kernel) {
    require(points.size() == normals.size() && points.size() == magnitudes.size(),
            "normal sizes");
    const double inv2h = 0.5 / G(g).voxelSize()[0];
    double *o = reinterpret_cast<double *>(normals.data());
    double *m = magnitudes.data();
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
    return index_gradients(g, points.data(), magnitudes.size(), kernel, finish);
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

Extent surface_extent(const Grid &g, GridAxis grid_axis) {
    const int axis = int(grid_axis);
    require(axis >= 0 && axis < 3, "axis");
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
    return Extent{r.first, r.second, r.first <= r.second};
}

struct ActiveVoxels::Impl {
    std::vector<Ijk> ijk;
    std::vector<float> values;
    size_t next_leaf = 0;
};

ActiveVoxels::ActiveVoxels(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
ActiveVoxels::~ActiveVoxels() = default;

std::unique_ptr<ActiveVoxels> active_voxels(const Grid &g, size_t first_leaf, size_t max_leaves) {
    const auto &leaves = g.impl().leaf_array();
    const size_t end = std::min(leaves.size(), first_leaf + std::min(max_leaves, leaves.size()));
    auto out = std::make_unique<ActiveVoxels::Impl>();
    for (size_t l = first_leaf; l < end; ++l) {
        for (auto it = leaves[l]->cbeginValueOn(); it; ++it) {
            const Coord c = it.getCoord();
            out->ijk.push_back(Ijk{c[0], c[1], c[2]});
            out->values.push_back(*it);
        }
    }
    out->next_leaf = end;
    return std::make_unique<ActiveVoxels>(std::move(out));
}

rust::Slice<const Ijk> active_ijk(const ActiveVoxels &a) {
    return {a.impl().ijk.data(), a.impl().ijk.size()};
}
rust::Slice<const float> active_values(const ActiveVoxels &a) {
    return {a.impl().values.data(), a.impl().values.size()};
}
size_t active_next_leaf(const ActiveVoxels &a) { return a.impl().next_leaf; }

}  // namespace levelset_grid
