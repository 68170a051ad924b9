// Hybrid manufacturing on grids: the grid's values handed to Rust for tool queries, level-set
// measures, and the partial part of a build (the part where built, outside elsewhere), updated
// in place deposit by deposit.
#include "levelset-grid/cpp/grid_impl.h"
#include "levelset-grid/src/ffi.rs.h"

#include <openvdb/tools/LevelSetMeasure.h>
#include <openvdb/math/Stencils.h>
#include <openvdb/tree/LeafManager.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <vector>

namespace levelset_grid {

using openvdb::Coord;
using openvdb::CoordBBox;
using openvdb::FloatGrid;
using openvdb::Vec3d;
using LeafT = openvdb::FloatTree::LeafNodeType;

namespace {
// Every leaf, in the tree's order (the order of export_leaves).
std::vector<const LeafT *> leaves_of(const FloatGrid &g) {
    std::vector<const LeafT *> out;
    out.reserve(g.tree().leafCount());
    for (auto it = g.tree().cbeginLeaf(); it; ++it) out.push_back(it.getLeaf());
    return out;
}

// Calls f(bbox, value) for every tile above the leaf level (active or not).
template <typename F>
void for_each_tile(const FloatGrid &g, F f) {
    auto it = g.tree().cbeginValueAll();
    it.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; it; ++it) {
        CoordBBox box;
        if (it.getBoundingBox(box)) f(box, *it);
    }
}
// Calls leaf(const LeafT &) for every leaf and tile(bbox, value) for every tile above the leaf
// level (active or not) whose extent along axis a meets [kmin, kmax]. Nodes beyond that slab
// are skipped unvisited: a deposit's thin slab of a large part costs what the slab holds.
template <typename LeafF, typename TileF>
void for_each_in_slab(const FloatGrid &g, int a, int kmin, int kmax, LeafF leaf, TileF tile) {
    using Upper = openvdb::FloatTree::RootNodeType::ChildNodeType;
    using Lower = Upper::ChildNodeType;
    const auto meets = [&](const Coord &origin, int dim) {
        return origin[a] <= kmax && origin[a] + dim - 1 >= kmin;
    };
    // The slots of an internal node that meets the slab: its children to `child`, its tiles to
    // `tile`.
    const auto slots = [&](const auto &node, const auto &child) {
        using Node = std::decay_t<decltype(node)>;
        constexpr int n = 1 << Node::LOG2DIM, cdim = Node::ChildNodeType::DIM;
        const int o = node.origin()[a];
        const int lo = std::max(kmin - o, 0) / cdim;
        const int hi = std::min(kmax - o, int(Node::DIM) - 1) / cdim;
        const int b = (a + 1) % 3, c = (a + 2) % 3;
        int at[3];
        for (at[b] = 0; at[b] < n; ++at[b])
            for (at[c] = 0; at[c] < n; ++at[c])
                for (at[a] = lo; at[a] <= hi; ++at[a]) {
                    const openvdb::Index i =
                        (at[0] << (2 * Node::LOG2DIM)) + (at[1] << Node::LOG2DIM) + at[2];
                    const auto &slot = node.getTable()[i];
                    if (node.isChildMaskOn(i))
                        child(*slot.getChild());
                    else
                        tile(CoordBBox::createCube(node.offsetToGlobalCoord(i), cdim), slot.getValue());
                }
    };
    const auto &root = g.tree().root();
    for (auto it = root.cbeginValueAll(); it; ++it)
        if (meets(it.getCoord(), Upper::DIM)) tile(CoordBBox::createCube(it.getCoord(), Upper::DIM), *it);
    for (auto it = root.cbeginChildOn(); it; ++it)
        if (meets(it->origin(), Upper::DIM))
            slots(*it, [&](const Lower &lower) { slots(lower, leaf); });
}

// What bounds the built part: removed material stays removed (max with −removed) and a base
// (stock, build plate) stays material (min with base). Empty grids bound nothing and cost no
// lookups.
class Bounds {
public:
    Bounds(const Grid &removed, const Grid &base, const FloatGrid &part)
        : removed_(G(removed)), base_(G(base)),
          with_removed_(!removed_.tree().empty()), with_base_(!base_.tree().empty()) {
        check_same_transform(part, removed_);
        check_same_transform(part, base_);
    }
    class Access {
    public:
        explicit Access(const Bounds &b)
            : b_(b), removed_(b.removed_.getConstAccessor()), base_(b.base_.getConstAccessor()) {}
        float apply(float built, const Coord &ijk) {
            if (b_.with_removed_) built = std::max(built, -removed_.getValue(ijk));
            if (b_.with_base_) built = std::min(built, base_.getValue(ijk));
            return built;
        }

    private:
        const Bounds &b_;
        FloatGrid::ConstAccessor removed_, base_;
    };
    Access access() const { return Access(*this); }
    // Whether anything bounds the part (else a copy of it is the built part).
    bool active() const { return with_removed_ || with_base_; }

private:
    const FloatGrid &removed_, &base_;
    bool with_removed_, with_base_;
};
}  // namespace

void export_leaves(const Grid &g, rust::Slice<Ijk> origins, rust::Slice<float> values) {
    const auto leaves = leaves_of(G(g));
    require(origins.size() == leaves.size() && values.size() == 512 * leaves.size(),
            "leaf export sizes");
    Ijk *o = origins.data();
    float *v = values.data();
    tbb::parallel_for(size_t(0), leaves.size(), [&](size_t i) {
        const Coord c = leaves[i]->origin();
        o[i] = Ijk{c[0], c[1], c[2]};
        std::copy(leaves[i]->buffer().data(), leaves[i]->buffer().data() + 512, v + 512 * i);
    });
}

size_t tile_count(const Grid &g) {
    size_t n = 0;
    for_each_tile(G(g), [&](const CoordBBox &, float) { ++n; });
    return n;
}

void export_tiles(const Grid &g, rust::Slice<Tile> out) {
    size_t n = 0;
    Tile *t = out.data();
    for_each_tile(G(g), [&](const CoordBBox &box, float value) {
        require(n < out.size(), "tile export size");
        t[n++] = Tile{Ijk{box.min()[0], box.min()[1], box.min()[2]}, box.dim()[0], value};
    });
    require(n == out.size(), "tile export size");
}

namespace {
// Smeared Heavisides of a raised-cosine delta (1 + cos(πx/w)) / 2w of half width w voxels. For
// w a multiple of 1/2 its shifts by whole voxels sum to 1 (its Fourier transform vanishes at
// the nonzero integers), so the Heaviside summed over voxel centres gives an axis-aligned
// plane's volume exactly at any offset.
constexpr double kWidths[] = {1.0, 1.5, 2.0, 3.0};
constexpr int kKernels = 4;

// How much of a voxel at signed distance x (voxel units) lies outside, by the kernel of half
// width w.
double outside(double x, double w) {
    if (x <= -w) return 0.0;
    if (x >= w) return 1.0;
    const double pi = openvdb::math::pi<double>();
    return (x + w) / (2.0 * w) + std::sin(pi * x / w) / (2.0 * pi);
}

// The delta's second moment, voxels².
double second_moment(double w) {
    const double pi = openvdb::math::pi<double>();
    return w * w * (1.0 / 3.0 - 2.0 / (pi * pi));
}

// The voxels inside from the sums of each kernel's Heaviside: by the widest pair whose second
// moments cancel that a band of `band` voxels holds (how far the grid's distances are exact),
// else by the one kernel it holds.
double inside_voxels(const double (&sums)[kKernels], double band) {
    const auto pair = [&](int i, int j) {
        const double mi = second_moment(kWidths[i]), mj = second_moment(kWidths[j]);
        return (mj * sums[i] - mi * sums[j]) / (mj - mi);
    };
    const double eps = 1e-6;
    if (band + eps >= kWidths[3]) return pair(1, 3);
    if (band + eps >= kWidths[2]) return pair(0, 2);
    return band + eps >= kWidths[1] ? sums[1] : sums[0];
}
}  // namespace

// The area as OpenVDB's levelSetMeasure sums it (a Dirac delta 3 voxels wide times |∇φ|).
//
// The volume sums a smeared Heaviside over the voxels, not levelSetMeasure's divergence sum of
// x·∇φ: that sum's first moment is off by up to 0.04 voxels for a plane at most offsets within a
// voxel, and x grows with the distance from the index origin, so a build front's volume swung by
// a percent as the front moved within a voxel. A Heaviside of a symmetric delta over a signed
// distance exceeds the volume by the delta's second moment times the total mean curvature
// (Steiner: the volume within t of the surface grows as A·t + M·t² + …), and at a sharp edge by
// a second moment times a term that differs inside (sharp offsets) from outside (rounded ones),
// which no curvature estimate catches. So the volume combines two kernels, of half widths w₁ <
// w₂, with weights that sum to 1 and cancel the second moment: curved faces and edges then
// carry no bias to second order, and planes stay exact. The widest pair that the grid's exact
// band covers on both sides is used (beyond it a voxel reads ±background, not its distance).
Measure measure(const Grid &g) {
    const FloatGrid &grid = G(g);
    openvdb::tree::LeafManager<const openvdb::FloatTree> leaves(grid.tree());
    const size_t count = leaves.leafCount();
    struct Sums {
        double area = 0.0, inside[kKernels] = {}, deepest = 0.0;
        bool band_ends = false;  // an inactive voxel inside
    };
    std::vector<Sums> sums(count);
    const double dx = grid.voxelSize()[0];
    const openvdb::tools::DiracDelta<double> delta(1.5);  // in voxel units, as levelSetMeasure
    tbb::parallel_for(tbb::blocked_range<size_t>(0, count, 16), [&](const auto &r) {
        openvdb::math::GradStencil<FloatGrid, false> stencil(grid);
        for (size_t n = r.begin(); n < r.end(); ++n) {
            Sums &s = sums[n];
            for (auto it = leaves.leaf(n).cbeginValueAll(); it; ++it) {
                const double x = double(*it) / dx;
                if (!it.isValueOn()) {
                    if (x < 0.0) {
                        for (double &v : s.inside) v += 1.0;
                        s.band_ends = true;
                    }
                    continue;
                }
                s.deepest = std::max(s.deepest, -x);
                for (int k = 0; k < kKernels; ++k) s.inside[k] += 1.0 - outside(x, kWidths[k]);
                const double dd = delta(x);
                if (dd <= 0.0) continue;
                stencil.moveTo(it);
                s.area += dd * Vec3d(stencil.gradient()).length();
            }
        }
    });
    // Summed in leaf order: the same result on every run.
    Sums total;
    for (const Sums &s : sums) {
        total.area += s.area;
        for (int k = 0; k < kKernels; ++k) total.inside[k] += s.inside[k];
        total.deepest = std::max(total.deepest, s.deepest);
        total.band_ends = total.band_ends || s.band_ends;
    }
    // Tiles inside: the interior above the leaf level.
    double tiles_inside = 0.0;
    auto tiles = grid.tree().cbeginValueAll();
    tiles.setMaxDepth(grid.tree().treeDepth() - 2);
    for (; tiles; ++tiles)
        if (tiles.isTileValue() && *tiles < 0.0f) tiles_inside += double(tiles.getVoxelCount());
    // How far the distances are exact: outside, the background; inside, where the band ends
    // before the interior does, the band's width w. A band w voxels wide holds voxels at depths
    // from w − 1 to below w (a face through voxel centres puts the deepest at exactly 2 in a
    // 3-voxel band).
    double band = double(grid.background()) / dx;
    if (total.band_ends || tiles_inside > 0.0)
        band = std::min(band, std::floor(total.deepest + 1e-6) + 1.0);
    const double inside = inside_voxels(total.inside, band);
    const double area = total.area * dx * dx;
    const double volume = (inside + tiles_inside) * dx * dx * dx;
    return Measure{area, volume};
}

std::unique_ptr<Grid> empty_like(const Grid &g) {
    FloatGrid::Ptr out = FloatGrid::create(G(g).background());
    out->setTransform(G(g).transform().copy());
    out->setName(G(g).getName());
    return wrap(out);
}

void deposit_layers(Grid &partial, const Grid &part, const Grid &beads, const Grid &removed, const Grid &base,
                    GridAxis axis, double from, double to) {
    const FloatGrid &src = G(part);
    FloatGrid &dst = modify(partial);
    check_same_transform(src, dst);
    const FloatGrid &bead_grid = G(beads);
    const bool with_beads = bead_grid.tree().leafCount() > 0;
    const Bounds bounds(removed, base, src);
    require(std::isfinite(to) && !(from > to), "deposit range");
    const int a = int(axis);
    require(a >= 0 && a < 3, "axis");
    const float bg = src.background();
    const double h = src.voxelSize()[0];
    // The voxels whose partial value changes: from the old front's band to the new one's
    // (only the part's leaves and tiles are visited, so an open end costs nothing).
    const double band = double(bg) / h + 1.0;
    const double limit = double(1 << 30);
    const int kmin = int(std::max(std::isfinite(from) ? std::floor(from / h - band) : -limit, -limit));
    const int kmax = int(std::min(std::ceil(to / h + band), limit));
    // Below this index the layers' distance is at most -bg: the part's values hold as they are.
    const int k_done = int(std::floor((to - double(bg)) / h));


    // Leaf by leaf: the destination leaves are made first (the tree is not thread-safe), then
    // filled in parallel through their buffers and masks.
    struct Job {
        LeafT *dst;
        const LeafT *src;  // null: a tile of value `tile`
        float tile;
    };
    std::vector<Job> jobs;
    openvdb::FloatGrid::Accessor acc = dst.getAccessor();
    const auto leaf_job = [&](const LeafT &leaf) {
        if (leaf.origin()[a] + 7 <= k_done && !bounds.active()) {
            // Wholly below the front's band: a copy of the part's leaf.
            dst.tree().addLeaf(new LeafT(leaf));
            return;
        }
        jobs.push_back({acc.touchLeaf(leaf.origin()), &leaf, 0.0f});
    };
    // The tiles' and leaves' regions are disjoint, so each one's changes to the partial part
    // leave the others' jobs alone.
    for_each_in_slab(src, a, kmin, kmax, leaf_job, [&](const CoordBBox &tile, float p) {
        CoordBBox box = tile;
        box.min()[a] = std::max(box.min()[a], kmin);
        box.max()[a] = std::min(box.max()[a], kmax);
        if (box.empty() || p > 0) return;  // outside the part: the partial part is too
        CoordBBox below = box;
        below.max()[a] = std::min(box.max()[a], k_done);
        if (!below.empty() && !bounds.active()) dst.tree().fill(below, -bg, false);
        CoordBBox cap = box;
        if (!bounds.active()) cap.min()[a] = std::max(box.min()[a], k_done + 1);
        if (cap.empty()) return;
        // Tiles are whole leaves (or more) and leaf-aligned.
        for (int x = cap.min()[0] & ~7; x <= cap.max()[0]; x += 8)
            for (int y = cap.min()[1] & ~7; y <= cap.max()[1]; y += 8)
                for (int z = cap.min()[2] & ~7; z <= cap.max()[2]; z += 8)
                    jobs.push_back({acc.touchLeaf(Coord(x, y, z)), nullptr, p});
    });
    // Offsets of voxel (u, v, w) of a leaf, w along the axis.
    const int stride[3] = {64, 8, 1};
    const int su = stride[(a + 1) % 3], sv = stride[(a + 2) % 3], sw = stride[a];
    tbb::parallel_for(tbb::blocked_range<size_t>(0, jobs.size(), 16), [&](const auto &r) {
        openvdb::FloatGrid::ConstAccessor bead_acc = bead_grid.getConstAccessor();
        Bounds::Access lim = bounds.access();
        for (size_t j = r.begin(); j < r.end(); ++j) {
            const Job &job = jobs[j];
            const int base = job.dst->origin()[a];
            const int w0 = std::max(kmin, base) - base, w1 = std::min(kmax, base + 7) - base;
            const float *in = job.src ? job.src->buffer().data() : nullptr;
            float *out = job.dst->buffer().data();
            auto &mask = job.dst->getValueMask();
            for (int w = w0; w <= w1; ++w) {
                const float front = float(double(base + w) * h - to);
                for (int u = 0; u < 8; ++u)
                    for (int v = 0; v < 8; ++v) {
                        const int n = u * su + v * sv + w * sw;
                        const float p = in ? in[n] : job.tile;
                        // Built: below the front, or where a bead went.
                        const float d = with_beads
                            ? std::min(front, bead_acc.getValue(job.dst->offsetToGlobalCoord(n)))
                            : front;
                        const float x =
                            std::min(lim.apply(std::max(p, d), job.dst->offsetToGlobalCoord(n)), bg);
                        const bool on = std::abs(x) < bg;
                        out[n] = on ? x : (x < 0 ? -bg : bg);
                        mask.set(n, on);
                    }
            }
        }
    });
    // Leaves made from tiles that stayed uniform (wholly inside or outside) are tiles again.
    for (const Job &job : jobs) {
        const float *v = job.dst->buffer().data();
        // A copy: addTile deletes the leaf before it stores the value.
        const float value = v[0];
        if (job.dst->isEmpty() && std::all_of(v, v + 512, [&](float x) { return x == value; }))
            acc.addTile(1, job.dst->origin(), value, false);
    }
}

void deposit_bead(Grid &partial, const Grid &part, Grid &beads, const Grid &removed, const Grid &base,
                  GridAxis axis, double front, rust::Slice<const Point3> polyline, double width,
                  double height) {
    const FloatGrid &src = G(part);
    FloatGrid &dst = modify(partial);
    FloatGrid &bead = modify(beads);
    check_same_transform(src, dst);
    check_same_transform(src, bead);
    const Bounds bounds(removed, base, src);
    Bounds::Access lim = bounds.access();
    const int a = int(axis);
    require(a >= 0 && a < 3 && polyline.size() >= 2, "bead path");
    require(width > 0 && height > 0, "bead size");
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const float bg = src.background();
    const double h = src.voxelSize()[0];
    const Point3 *path = polyline.data();
    auto part_acc = src.getConstAccessor();
    auto bead_acc = bead.getAccessor();
    auto out = dst.getAccessor();
    for (size_t s = 0; s + 1 < polyline.size(); ++s) {
        const Vec3d p0(path[s].x, path[s].y, path[s].z), p1(path[s + 1].x, path[s + 1].y, path[s + 1].z);
        // The bead: points within width/2 of the segment across the axis, and in the height
        // below the path along it (the path is the bead's top). Outside, the maximum of the
        // two distances bounds the true distance from below.
        Vec3d lo, hi;
        const double reach = 0.5 * width + double(bg);
        for (int k : {b, c}) {
            lo[k] = std::min(p0[k], p1[k]) - reach;
            hi[k] = std::max(p0[k], p1[k]) + reach;
        }
        lo[a] = std::min(p0[a], p1[a]) - height - double(bg);
        hi[a] = std::max(p0[a], p1[a]) + double(bg);
        const CoordBBox box(Coord::floor(lo / h), Coord::floor(hi / h).offsetBy(1));
        const double ub = p1[b] - p0[b], uc = p1[c] - p0[c], len2 = ub * ub + uc * uc;
        for (auto it = box.begin(); it; ++it) {
            const Coord ijk = *it;
            const Vec3d x = ijk.asVec3d() * h;
            const double t = len2 > 0
                ? std::clamp(((x[b] - p0[b]) * ub + (x[c] - p0[c]) * uc) / len2, 0.0, 1.0)
                : 0.0;
            const double across = std::hypot(x[b] - (p0[b] + t * ub), x[c] - (p0[c] + t * uc));
            const double top = p0[a] + t * (p1[a] - p0[a]);
            const double along = std::abs(x[a] - (top - 0.5 * height)) - 0.5 * height;
            const float d = float(std::max(across - 0.5 * width, along));
            if (d >= bg) continue;
            const float nd = std::min(bead_acc.getValue(ijk), d);
            if (std::abs(nd) < bg) bead_acc.setValueOn(ijk, nd);
            else bead_acc.setValueOff(ijk, -bg);
            // The partial part there: the part where built (below the front, or in a bead).
            const float built = std::min(float(double(ijk[a]) * h - front), nd);
            const float v = std::min(lim.apply(std::max(part_acc.getValue(ijk), built), ijk), bg);
            if (std::abs(v) < bg) out.setValueOn(ijk, v);
            else out.setValueOff(ijk, v < 0 ? -bg : bg);
        }
    }
}

}  // namespace levelset_grid
