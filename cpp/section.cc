// Cross-sections: the voxel planes of a grid as 8x8 blocks read straight from the leaves the
// plane cuts (sparse), and the paper's route through a clipped slab (dense).
#include "levelset-grid/cpp/section.h"

#include "levelset-grid/cpp/grid_impl.h"
#include "levelset-grid/src/ffi.rs.h"

#include <openvdb/tools/Clip.h>
#include <openvdb/tools/Dense.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <unordered_map>
#include <utility>
#include <vector>

namespace levelset_grid {

struct SectionTiles::Impl {
    std::vector<DenseTile> dense;
    std::vector<ConstantTile> constant;
};

SectionTiles::SectionTiles(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SectionTiles::~SectionTiles() = default;

struct DensePlane::Impl {
    PlaneWindow window{TileKey{0, 0}, 0, 0};
    std::vector<float> values;
};

DensePlane::DensePlane(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
DensePlane::~DensePlane() = default;

namespace {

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

std::unique_ptr<SectionTiles> section_tiles(const Grid &g, GridAxis axis, int32_t k, double t) {
    const int a = int(axis);
    require(a >= 0 && a < 3 && t >= 0.0 && t < 1.0, "section arguments");
    const FloatGrid &grid = G(g);
    check_transform(grid);
    const int u = axis_u(a), v = axis_v(a);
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
    auto out = std::make_unique<SectionTiles::Impl>();
    auto &dense = out->dense;
    auto &constant = out->constant;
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
    dense.resize(dense_count);
    constant.reserve(nk - dense_count);
    for (size_t n = 0; n < nk; ++n) {
        const TileKey key{keys[n].first, keys[n].second};
        if (is_dense[n]) dense[slot[n]].key = key;
        else constant.push_back(ConstantTile{key, flat_value[n]});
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
            auto &dst = dense[slot[n]].values;
            for (int q = 0; q < 64; ++q) dst[q] = mix(vals[0][q], vals[planes - 1][q]);
        }
    });
    if (keys.empty()) return std::make_unique<SectionTiles>(std::move(out));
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
                constant.push_back(ConstantTile{TileKey{tu, tv}, mix(c2[0], c2[planes - 1])});
            }
        }
    }
    return std::make_unique<SectionTiles>(std::move(out));
}

rust::Slice<const DenseTile> dense_tiles(const SectionTiles &s) {
    return {s.impl().dense.data(), s.impl().dense.size()};
}
rust::Slice<const ConstantTile> constant_tiles(const SectionTiles &s) {
    return {s.impl().constant.data(), s.impl().constant.size()};
}

std::unique_ptr<DensePlane> dense_plane_via_clip(const Grid &g, GridAxis axis, int32_t k) {
    const int a = int(axis);
    require(a >= 0 && a < 3, "axis");
    auto out = std::make_unique<DensePlane::Impl>();
    const auto done = [&] { return std::make_unique<DensePlane>(std::move(out)); };
    const FloatGrid &grid = G(g);
    check_transform(grid);
    const int u = axis_u(a), v = axis_v(a);
    const double h = grid.voxelSize()[0];
    openvdb::CoordBBox all = grid.evalActiveVoxelBoundingBox();
    if (all.empty()) return done();
    // The paper's route: clip a one-voxel slab (k*h + h/2: clip floors both corners to index k),
    // then copy the slab densely.
    Vec3d lo = grid.indexToWorld(all.min().asVec3d()), hi = grid.indexToWorld(all.max().asVec3d());
    lo[a] = hi[a] = k * h + 0.5 * h;
    const FloatGrid::Ptr slab = openvdb::tools::clip(grid, openvdb::BBoxd(lo, hi), true);
    openvdb::CoordBBox box = slab->evalActiveVoxelBoundingBox();
    if (box.empty()) return done();
    openvdb::tools::Dense<float, openvdb::tools::LayoutXYZ> dense(box);
    openvdb::tools::copyToDense(*slab, dense);
    const int nu = box.max()[u] - box.min()[u] + 1, nv = box.max()[v] - box.min()[v] + 1;
    out->window = PlaneWindow{TileKey{box.min()[u], box.min()[v]}, uint32_t(nu), uint32_t(nv)};
    auto &values = out->values;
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
    return done();
}

PlaneWindow plane_window(const DensePlane &p) { return p.impl().window; }
rust::Slice<const float> plane_values(const DensePlane &p) {
    return {p.impl().values.data(), p.impl().values.size()};
}

}  // namespace levelset_grid
