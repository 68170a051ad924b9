// Signs decided from the mesh. OpenVDB's meshToVolume signs its band by a flood fill from
// the exterior: a gap narrower than about three voxels fills, and an open mesh leaks. Here
// every active voxel's sign is taken again from its closest triangle (meshToVolume's polygon
// index grid), by the angle-weighted pseudonormal of the closest feature (exact for a closed,
// consistently oriented mesh); for open or broken meshes by the generalized winding number,
// evaluated hierarchically (Barill et al. 2018: a BVH whose nodes far from the query count as
// one dipole), once per group of voxels of one leaf on one side of one closest triangle, and
// per voxel only where that cheap answer can be wrong.
#include "levelset-grid/cpp/sign.h"

#include "levelset-grid/cpp/grid_impl.h"
#include "levelset-grid/src/ffi.rs.h"

#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/SignedFloodFill.h>
#include <openvdb/util/NullInterrupter.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

namespace levelset_grid {


namespace {

constexpr double FOUR_PI = 4.0 * 3.14159265358979323846;

struct SignInterrupter : openvdb::util::NullInterrupter {
    explicit SignInterrupter(const ProgressSink &s) : sink(s) {}
    bool wasInterrupted(int percent) override { return progress_report(sink, percent); }
    const ProgressSink &sink;
};

Vec3d vec(const Point3 &p) { return Vec3d(p.x, p.y, p.z); }

struct Triangles {
    std::vector<Vec3d> p;          // vertices, world units
    const uint32_t *idx = nullptr;  // 3 per triangle
    size_t count = 0;
    Vec3d corner(size_t t, int c) const { return p[idx[3 * t + c]]; }
};

Triangles triangles_of(rust::Slice<const MeshPoint> points,
                       rust::Slice<const MeshTriangle> triangles) {
    static_assert(sizeof(MeshTriangle) == 3 * sizeof(uint32_t), "MeshTriangle layout");
    Triangles t;
    const size_t n = points.size();
    const MeshPoint *xyz = points.data();
    t.p.resize(n);
    for (size_t i = 0; i < n; ++i) t.p[i] = Vec3d(xyz[i].x, xyz[i].y, xyz[i].z);
    t.idx = reinterpret_cast<const uint32_t *>(triangles.data());
    t.count = triangles.size();
    for (size_t i = 0; i < 3 * t.count; ++i) require(t.idx[i] < n, "triangle index out of range");
    return t;
}

// The solid angle of triangle (a, b, c) seen from the origin, over 4π (Van Oosterom and
// Strackee): positive when the origin is behind the triangle's counter-clockwise normal, so
// that a closed mesh wound outward sums to 1 inside and 0 outside.
double triangle_winding(const Vec3d &a, const Vec3d &b, const Vec3d &c) {
    const double la = a.length(), lb = b.length(), lc = c.length();
    const double num = a.dot(b.cross(c));
    const double den = la * lb * lc + a.dot(b) * lc + b.dot(c) * la + c.dot(a) * lb;
    return 2.0 * std::atan2(num, den) / FOUR_PI;
}

// A bounding volume hierarchy over the triangles; each node knows its area-weighted normal
// sum (the dipole of its triangles seen from afar), its centre and radius.
class WindingTree {
public:
    explicit WindingTree(const Triangles &tris) : tris_(tris) {
        order_.resize(tris.count);
        std::iota(order_.begin(), order_.end(), 0u);
        centroid_.resize(tris.count);
        for (size_t t = 0; t < tris.count; ++t)
            centroid_[t] = (tris.corner(t, 0) + tris.corner(t, 1) + tris.corner(t, 2)) / 3.0;
        if (tris.count > 0) {
            nodes_.reserve(4 * tris.count / LEAF_SIZE + 4);
            nodes_.emplace_back();
            build(0, 0, uint32_t(tris.count));
        }
    }

    // The generalized winding number at q: far nodes (distance > BETA · radius) by their
    // dipole, near leaves exactly.
    double operator()(const Vec3d &q) const {
        if (nodes_.empty()) return 0.0;
        double w = 0.0;
        uint32_t stack[128];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node &n = nodes_[stack[--top]];
            const Vec3d d = n.center - q;
            const double r2 = d.lengthSqr();
            if (r2 > BETA * BETA * n.radius * n.radius) {
                w += n.dipole.dot(d) / (r2 * std::sqrt(r2) * FOUR_PI);
            } else if (n.count > 0) {
                for (uint32_t i = n.first; i < n.first + n.count; ++i) {
                    const size_t t = order_[i];
                    w += triangle_winding(tris_.corner(t, 0) - q, tris_.corner(t, 1) - q,
                                          tris_.corner(t, 2) - q);
                }
            } else {
                // Median splits keep the depth under 32 for 2^32 triangles: 128 entries hold
                // the pending siblings of any path.
                stack[top++] = n.left;
                stack[top++] = n.left + 1;
            }
        }
        return w;
    }

private:
    static constexpr uint32_t LEAF_SIZE = 8;
    // Far-field accuracy: the dipole term's relative error is about (1/BETA)²; the
    // decisions it feeds compare w with thresholds 0.25 apart from the values 0 and 1.
    static constexpr double BETA = 2.0;

    struct Node {
        Vec3d center, dipole;
        double radius = 0.0;
        uint32_t left = 0;   // children at left, left + 1 (inner nodes)
        uint32_t first = 0;  // triangles order_[first, first + count) (leaves)
        uint32_t count = 0;
    };

    // Fills node `id` with the triangles order_[first, last), splitting at the median
    // centroid along the longest axis; the two children of a node are adjacent.
    void build(uint32_t id, uint32_t first, uint32_t last) {
        Vec3d lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
        Vec3d dipole(0.0), weighted(0.0);
        double area = 0.0;
        for (uint32_t i = first; i < last; ++i) {
            const size_t t = order_[i];
            const Vec3d a = tris_.corner(t, 0), b = tris_.corner(t, 1), c = tris_.corner(t, 2);
            for (const Vec3d &v : {a, b, c}) {
                lo = openvdb::math::minComponent(lo, v);
                hi = openvdb::math::maxComponent(hi, v);
            }
            const Vec3d an = 0.5 * (b - a).cross(c - a);
            dipole += an;
            const double ar = an.length();
            area += ar;
            weighted += ar * centroid_[t];
        }
        Node n;
        n.center = area > 0.0 ? weighted / area : 0.5 * (lo + hi);
        n.dipole = dipole;
        for (uint32_t i = first; i < last; ++i)
            for (int c = 0; c < 3; ++c)
                n.radius = std::max(n.radius, (tris_.corner(order_[i], c) - n.center).length());
        if (last - first <= LEAF_SIZE) {
            n.first = first;
            n.count = last - first;
            nodes_[id] = n;
            return;
        }
        const Vec3d ext = hi - lo;
        const int axis = ext[0] >= ext[1] && ext[0] >= ext[2] ? 0 : (ext[1] >= ext[2] ? 1 : 2);
        const uint32_t mid = first + (last - first) / 2;
        std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + last,
                         [&](uint32_t x, uint32_t y) { return centroid_[x][axis] < centroid_[y][axis]; });
        n.left = uint32_t(nodes_.size());
        nodes_[id] = n;
        nodes_.emplace_back();
        nodes_.emplace_back();
        build(n.left, first, mid);
        build(n.left + 1, mid, last);
    }

    const Triangles &tris_;
    std::vector<uint32_t> order_;
    std::vector<Vec3d> centroid_;
    std::vector<Node> nodes_;
};

enum class Feature { Face, Vertex, Edge };

// The closest point of triangle (a, b, c) to p (Ericson, Real-Time Collision Detection 5.1.5)
// and the feature it lies on: the face, vertex `which` or edge `which` (from corner `which` to
// the next).
Vec3d closest_on_triangle(const Vec3d &p, const Vec3d &a, const Vec3d &b, const Vec3d &c,
                          Feature &feature, int &which) {
    const Vec3d ab = b - a, ac = c - a, ap = p - a;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    if (d1 <= 0.0 && d2 <= 0.0) return feature = Feature::Vertex, which = 0, a;
    const Vec3d bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    if (d3 >= 0.0 && d4 <= d3) return feature = Feature::Vertex, which = 1, b;
    const double vc = d1 * d4 - d3 * d2;
    if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) {
        feature = Feature::Edge, which = 0;
        return a + ab * (d1 / (d1 - d3));
    }
    const Vec3d cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    if (d6 >= 0.0 && d5 <= d6) return feature = Feature::Vertex, which = 2, c;
    const double vb = d5 * d2 - d1 * d6;
    if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) {
        feature = Feature::Edge, which = 2;
        return a + ac * (d2 / (d2 - d6));
    }
    const double va = d3 * d6 - d5 * d4;
    if (va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0) {
        feature = Feature::Edge, which = 1;
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)));
    }
    const double denom = 1.0 / (va + vb + vc);
    feature = Feature::Face, which = 0;
    return a + ab * (vb * denom) + ac * (vc * denom);
}

// One active voxel's view of its closest triangle.
struct VoxelSide {
    openvdb::Index offset;
    double distance;  // to the closest point, world units
    bool inside;      // by the closest feature's pseudonormal
    bool uncertain;   // the feature's pseudonormal says nothing (open or non-manifold edge)
    uint32_t triangle;
};

}  // namespace

std::unique_ptr<Grid> mesh_to_level_set_signed(rust::Slice<const MeshPoint> points,
                                               rust::Slice<const MeshTriangle> triangles,
                                               rust::Slice<const SignTriangle> features,
                                               rust::Slice<const Point3> vertex_normals,
                                               const SignParams &params,
                                               const ProgressSink &progress, SignStats &stats) {
    ensure_init();
    const Triangles tris = triangles_of(points, triangles);
    require(features.size() == tris.count, "one SignTriangle per triangle");
    require(vertex_normals.size() == tris.p.size(), "one vertex normal per vertex");
    const double h = params.voxel_size;
    auto xform = openvdb::math::Transform::createLinearTransform(h);
    // To index space exactly as mesh_to_level_set (and tools::meshToLevelSet) does, so that
    // the voxels whose sign stands are bit for bit those of the plain build.
    const size_t n = tris.p.size();
    std::vector<Vec3s> index_points(n);
    const MeshPoint *xyz = points.data();
    for (size_t i = 0; i < n; ++i) {
        const Vec3d p = xform->worldToIndex(
            Vec3d(double(xyz[i].x), double(xyz[i].y), double(xyz[i].z)));
        index_points[i] = Vec3s(float(p[0]), float(p[1]), float(p[2]));
    }
    openvdb::tools::QuadAndTriangleDataAdapter<Vec3s, openvdb::Vec3I> mesh(
        index_points.data(), n, reinterpret_cast<const openvdb::Vec3I *>(tris.idx), tris.count);
    SignInterrupter interrupter(progress);
    openvdb::util::NullInterrupter &base = interrupter;
    openvdb::Int32Grid index_grid(int32_t(openvdb::util::INVALID_IDX));
    FloatGrid::Ptr grid = openvdb::tools::meshToVolume<FloatGrid>(
        base, mesh, *xform, params.exterior_width, params.interior_width, 0, &index_grid);
    if (!grid) throw std::runtime_error("OpenVDB returned no grid");
    stats = SignStats{};
    auto &tree = grid->tree();
    std::vector<openvdb::FloatTree::LeafNodeType *> leaves;
    leaves.reserve(tree.leafCount());
    tree.getNodes(leaves);
    if (leaves.empty() || progress_report(progress, 95)) return wrap(grid);
    if (index_grid.tree().activeVoxelCount() == 0)
        throw std::runtime_error(
            "OpenVDB's meshToVolume returned no closest-polygon indices for a non-empty grid");

    const bool winding = params.method == SignMethod::Winding;
    std::unique_ptr<WindingTree> wtree;
    if (winding) wtree = std::make_unique<WindingTree>(tris);
    const float background = tree.background();
    // Centres this near the surface are on it within OpenVDB's f32 index arithmetic: either
    // sign is right, and the plain build's stands.
    const double on_surface = 1e-3 * h;
    const double threshold = params.threshold;
    const auto ambiguous = [](double w) { return w > 0.25 && w < 0.75; };

    std::atomic<uint64_t> band{0}, unindexed{0}, corrected{0}, to_inside{0}, evaluations{0},
        ambiguous_count{0};
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t> &r) {
        openvdb::Int32Grid::ConstAccessor index = index_grid.getConstAccessor();
        std::vector<VoxelSide> sides;
        uint64_t n_band = 0, n_unindexed = 0, n_corrected = 0, n_inside = 0, n_eval = 0, n_amb = 0;
        for (size_t li = r.begin(); li < r.end(); ++li) {
            auto &leaf = *leaves[li];
            sides.clear();
            for (auto it = leaf.cbeginValueOn(); it; ++it) {
                ++n_band;
                const Coord ijk = it.getCoord();
                const Vec3d p = xform->indexToWorld(ijk);
                // meshToVolume's closest polygon of a voxel is exact only near the surface;
                // beyond, it is carried over from a neighbour. The nearest of the voxel's and
                // its six neighbours' polygons is the closest one.
                int32_t t = -1;
                double best = std::numeric_limits<double>::infinity();
                Vec3d q(0.0);
                Feature f = Feature::Face;
                int which = 0;
                static const Coord steps[7] = {Coord(0, 0, 0),  Coord(1, 0, 0), Coord(-1, 0, 0),
                                               Coord(0, 1, 0),  Coord(0, -1, 0), Coord(0, 0, 1),
                                               Coord(0, 0, -1)};
                for (const Coord &step : steps) {
                    int32_t c = 0;
                    if (!index.probeValue(ijk + step, c) && step != Coord(0, 0, 0)) continue;
                    if (c < 0 || size_t(c) >= tris.count || c == t) continue;
                    Feature cf;
                    int cw = 0;
                    const Vec3d cq = closest_on_triangle(p, tris.corner(c, 0), tris.corner(c, 1),
                                                         tris.corner(c, 2), cf, cw);
                    const double d = (p - cq).lengthSqr();
                    if (d < best) best = d, t = c, q = cq, f = cf, which = cw;
                }
                if (t < 0) {
                    ++n_unindexed;
                    continue;
                }
                const Vec3d a = tris.corner(t, 0), b = tris.corner(t, 1), c = tris.corner(t, 2);
                const SignTriangle &st = features[size_t(t)];
                Vec3d normal;
                bool uncertain = false;
                switch (f) {
                case Feature::Face: normal = (b - a).cross(c - a); break;
                case Feature::Edge:
                    normal = vec(st.edge_normals[which]);
                    uncertain = st.uncertain_edges[which];
                    break;
                case Feature::Vertex:
                    normal = vec(vertex_normals[tris.idx[3 * size_t(t) + which]]);
                    uncertain = st.uncertain_vertices[which];
                    break;
                }
                const double dist = (p - q).length();
                const double side = (p - q).dot(normal);
                // On the surface, or a degenerate feature: the plain build's sign stands.
                if (dist <= on_surface || side == 0.0 || !std::isfinite(side)) continue;
                sides.push_back({it.pos(), dist, side < 0.0, uncertain, uint32_t(t)});
            }
            // Decisions: inside or not, per voxel.
            std::array<bool, 512> decide_inside{};
            std::array<bool, 512> decided{};
            if (!winding) {
                for (const VoxelSide &s : sides) decide_inside[s.offset] = s.inside, decided[s.offset] = true;
            } else {
                const auto per_voxel = [&](const VoxelSide &s) {
                    const double w = (*wtree)(xform->indexToWorld(leaf.offsetToGlobalCoord(s.offset)));
                    ++n_eval;
                    n_amb += ambiguous(w);
                    decide_inside[s.offset] = w > threshold;
                    decided[s.offset] = true;
                };
                // Groups: the voxels on one side of one closest triangle. No other surface
                // separates them (it would be closer), so they see one smooth w: two samples
                // that agree decide the group; else, or where the feature is open or
                // non-manifold, every voxel is evaluated.
                std::sort(sides.begin(), sides.end(), [](const VoxelSide &x, const VoxelSide &y) {
                    return x.triangle != y.triangle ? x.triangle < y.triangle : x.inside < y.inside;
                });
                for (size_t first = 0; first < sides.size();) {
                    size_t last = first;
                    bool mixed = false;
                    const VoxelSide *near = &sides[first], *far = &sides[first];
                    while (last < sides.size() && sides[last].triangle == sides[first].triangle &&
                           sides[last].inside == sides[first].inside) {
                        const VoxelSide &s = sides[last++];
                        mixed |= s.uncertain;
                        if (s.distance < near->distance) near = &s;
                        if (s.distance > far->distance) far = &s;
                    }
                    double wn = 0.0, wf = 0.0;
                    if (!mixed) {
                        wn = (*wtree)(xform->indexToWorld(leaf.offsetToGlobalCoord(near->offset)));
                        wf = near == far ? wn
                                         : (*wtree)(xform->indexToWorld(
                                               leaf.offsetToGlobalCoord(far->offset)));
                        n_eval += near == far ? 1 : 2;
                        mixed = (wn > threshold) != (wf > threshold);
                    }
                    if (mixed) {
                        for (size_t i = first; i < last; ++i) per_voxel(sides[i]);
                    } else {
                        if (ambiguous(wn) || ambiguous(wf)) n_amb += last - first;
                        for (size_t i = first; i < last; ++i)
                            decide_inside[sides[i].offset] = wn > threshold,
                            decided[sides[i].offset] = true;
                    }
                    first = last;
                }
            }
            for (const VoxelSide &s : sides) {
                if (!decided[s.offset]) continue;
                const float v = leaf.getValue(s.offset);
                const bool inside = decide_inside[s.offset];
                if ((v < 0.0f) == inside) continue;
                const float mag = std::min(float(s.distance), background);
                leaf.setValueOnly(s.offset, inside ? -mag : mag);
                ++n_corrected;
                n_inside += inside;
            }
        }
        band += n_band, unindexed += n_unindexed, corrected += n_corrected, to_inside += n_inside;
        evaluations += n_eval, ambiguous_count += n_amb;
    });
    stats.band_voxels = band;
    stats.unindexed_voxels = unindexed;
    stats.corrected_voxels = corrected;
    stats.to_inside = to_inside;
    stats.winding_evaluations = evaluations;
    stats.ambiguous_voxels = ambiguous_count;
    // The inactive voxels and tiles take the sign of the corrected band around them.
    if (stats.corrected_voxels > 0) openvdb::tools::signedFloodFill(tree);
    return wrap(grid);
}

void winding_numbers(rust::Slice<const MeshPoint> points,
                     rust::Slice<const MeshTriangle> triangles,
                     rust::Slice<const Point3> queries, rust::Slice<double> out) {
    require(queries.size() == out.size(), "one output per query");
    const Triangles tris = triangles_of(points, triangles);
    const WindingTree tree(tris);
    const Point3 *q = queries.data();
    double *w = out.data();
    tbb::parallel_for(tbb::blocked_range<size_t>(0, queries.size()), [&](const tbb::blocked_range<size_t> &r) {
        for (size_t i = r.begin(); i < r.end(); ++i) w[i] = tree(vec(q[i]));
    });
}

}  // namespace levelset_grid
