// Signs decided from the mesh. OpenVDB's meshToVolume signs its band by a flood fill from
// the exterior: a gap narrower than about three voxels fills, and an open mesh leaks. Here
// every active voxel's sign is taken again from its closest triangle (meshToVolume's polygon
// index grid), by the angle-weighted pseudonormal of the closest feature (exact for a closed,
// consistently oriented mesh); for open or broken meshes by the generalized winding number,
// evaluated hierarchically (Barill et al. 2018: a BVH whose nodes far from the query count as
// one dipole), once per group of voxels of one leaf on one side of one manifold patch, and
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
#include <tbb/parallel_sort.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <limits>
#include <numeric>
#include <unordered_map>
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

// Sums arguments of complex numbers as the argument of their product, with one atan2 in the
// end, counting the turns the partial sums make.
class AngleSum {
public:
    // Adds arg(x + i y); a zero (the origin on a vertex or an edge's line) adds 0, as atan2.
    void add(double x, double y) {
        if ((x == 0.0 && y == 0.0) || !std::isfinite(x) || !std::isfinite(y)) return;
        const double r = re_ * x - im_ * y, i = re_ * y + im_ * x;
        // The arguments' sum left (-π, π] when two in the upper half plane give a product in
        // the lower one, or two in the lower one a product in the upper one.
        if (upper(re_, im_) && upper(x, y) && !upper(r, i)) ++turns_;
        else if (!upper(re_, im_) && !upper(x, y) && upper(r, i)) --turns_;
        re_ = r, im_ = i;
        // Scaled by a power of two (exactly, and the argument stays), the product of any
        // number of factors neither overflows nor underflows.
        const double m = std::max(std::abs(r), std::abs(i));
        if (m > 0x1p300 || m < 0x1p-300) {
            const int e = std::ilogb(m);
            re_ = std::ldexp(re_, -e), im_ = std::ldexp(im_, -e);
        }
    }
    // The sum of the arguments added, radians.
    double angle() const { return std::atan2(im_, re_) + TWO_PI * turns_; }

private:
    // Argument in (0, π]; the others in (-π, 0].
    static bool upper(double x, double y) { return y > 0.0 || (y == 0.0 && x < 0.0); }
    static constexpr double TWO_PI = 6.283185307179586476925286766559;
    double re_ = 1.0, im_ = 0.0;
    int turns_ = 0;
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

// Whether segment p-q passes within `tol` of triangle (a, b, c): where it crosses the
// triangle's plane, or at an end, for a segment within `tol` of the plane.
bool segment_meets(const Vec3d &p, const Vec3d &q, const Vec3d &a, const Vec3d &b,
                   const Vec3d &c, double tol) {
    Vec3d n = (b - a).cross(c - a);
    const double len = n.length();
    if (!(len > 0.0)) return false;  // no area: nothing to cross
    n /= len;
    const double dp = (p - a).dot(n), dq = (q - a).dot(n);
    if ((dp > tol && dq > tol) || (dp < -tol && dq < -tol)) return false;
    Feature f;
    int which = 0;
    const auto near = [&](const Vec3d &x) {
        return (closest_on_triangle(x, a, b, c, f, which) - x).lengthSqr() <= tol * tol;
    };
    if ((dp < 0.0) != (dq < 0.0) && dp != dq && near(p + (q - p) * (dp / (dp - dq))))
        return true;
    return (std::abs(dp) <= tol && near(p)) || (std::abs(dq) <= tol && near(q));
}

// A bounding volume hierarchy over the triangles; each node knows its area-weighted normal
// sum (the dipole of its triangles seen from afar), its centre and radius.
class WindingTree {
public:
    explicit WindingTree(const Triangles &tris) : WindingTree(tris, all_of(tris)) {}

    // Over the triangles `subset` only.
    WindingTree(const Triangles &tris, std::vector<uint32_t> subset)
        : tris_(tris), order_(std::move(subset)) {
        centroid_.resize(tris.count);
        for (size_t t = 0; t < tris.count; ++t)
            centroid_[t] = (tris.corner(t, 0) + tris.corner(t, 1) + tris.corner(t, 2)) / 3.0;
        if (!order_.empty()) {
            nodes_.reserve(4 * order_.size() / LEAF_SIZE + 4);
            nodes_.emplace_back();
            build(0, 0, uint32_t(order_.size()));
        }
        // What the winding number reads, packed in the order it reads it: the vertices are
        // f32 on input, so single precision holds them exactly.
        far_.reserve(nodes_.size());
        for (const Node &n : nodes_)
            far_.push_back({n.center, BETA * BETA * n.radius * n.radius, n.dipole / FOUR_PI,
                            n.left, n.first, n.count});
        for (auto &axis : corners_) axis.reserve(order_.size());
        for (const uint32_t t : order_)
            for (int c = 0; c < 3; ++c)
                for (int k = 0; k < 3; ++k) corners_[3 * c + k].push_back(float(tris.corner(t, c)[k]));
        for (int k = 0; k < 9; ++k) corner_axes_[k] = corners_[k].data();
    }

    // The generalized winding number at q: far nodes (distance > BETA · radius) by their
    // dipole, near leaves exactly (their solid angles summed as one product, one atan2).
    double operator()(const Vec3d &q) const {
        if (far_.empty()) return 0.0;
        double w = 0.0;
        AngleSum sum;
        uint32_t stack[128];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Far &n = far_[stack[--top]];
            const Vec3d d = n.center - q;
            const double r2 = d.lengthSqr();
            if (r2 > n.reach2) {
                w += n.dipole.dot(d) / (r2 * std::sqrt(r2));
            } else if (n.count > 0) {
                // Half the solid angle of each triangle (a, b, c) seen from q is
                // arg(den + i num) (Van Oosterom and Strackee): positive when q is behind
                // the triangle's counter-clockwise normal, so that the halves of a closed
                // mesh wound outward sum to 2π inside and 0 outside. Computed for a leaf's
                // triangles at once (the compiler's vectors), then multiplied in.
                double num[LEAF_SIZE], den[LEAF_SIZE];
                const float *const *x = corner_axes_.data();
                for (uint32_t j = 0; j < n.count; ++j) {
                    const uint32_t i = n.first + j;
                    const double ax = x[0][i] - q[0], ay = x[1][i] - q[1], az = x[2][i] - q[2];
                    const double bx = x[3][i] - q[0], by = x[4][i] - q[1], bz = x[5][i] - q[2];
                    const double cx = x[6][i] - q[0], cy = x[7][i] - q[1], cz = x[8][i] - q[2];
                    const double la = std::sqrt(ax * ax + ay * ay + az * az);
                    const double lb = std::sqrt(bx * bx + by * by + bz * bz);
                    const double lc = std::sqrt(cx * cx + cy * cy + cz * cz);
                    num[j] = ax * (by * cz - bz * cy) + ay * (bz * cx - bx * cz) + az * (bx * cy - by * cx);
                    den[j] = la * lb * lc + (ax * bx + ay * by + az * bz) * lc +
                             (bx * cx + by * cy + bz * cz) * la + (cx * ax + cy * ay + cz * az) * lb;
                }
                for (uint32_t j = 0; j < n.count; ++j)
                    if (num[j] != 0.0 || den[j] != 0.0) sum.add(den[j], num[j]);
            } else {
                // Median splits keep the depth under 32 for 2^32 triangles: 128 entries hold
                // the pending siblings of any path.
                stack[top++] = n.left;
                stack[top++] = n.left + 1;
            }
        }
        return w + sum.angle() / (0.5 * FOUR_PI);
    }

    // The closest triangle to `nearest`'s point over the whole mesh: nodes nearest first,
    // skipping those whose bounding box lies beyond the closest triangle found so far.
    template <typename N> void find_nearest(N &nearest) const {
        if (nodes_.empty()) return;
        const Vec3d q = nearest.point();
        const auto gap = [&](const Node &n) {
            const Vec3d d = openvdb::math::maxComponent(
                openvdb::math::maxComponent(n.lo - q, q - n.hi), Vec3d(0.0));
            return d.lengthSqr();
        };
        uint32_t stack[128];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node &n = nodes_[stack[--top]];
            if (gap(n) >= nearest.distance_sq()) continue;
            if (n.count > 0) {
                for (uint32_t i = n.first; i < n.first + n.count; ++i)
                    nearest.consider(int32_t(order_[i]));
            } else {
                const bool left_first = gap(nodes_[n.left]) <= gap(nodes_[n.left + 1]);
                stack[top++] = left_first ? n.left + 1 : n.left;
                stack[top++] = left_first ? n.left : n.left + 1;
            }
        }
    }

    // Whether the segment p-q passes within `tol` of a triangle: nodes whose bounding box
    // meets the segment's, then each triangle's plane crossing (or the ends, for a segment
    // along the plane) against the triangle grown by `tol`, so that a segment through a
    // shared edge or vertex is caught by one of its triangles.
    bool crosses(const Vec3d &p, const Vec3d &q, double tol) const {
        if (nodes_.empty()) return false;
        const Vec3d lo = openvdb::math::minComponent(p, q) - Vec3d(tol),
                    hi = openvdb::math::maxComponent(p, q) + Vec3d(tol);
        uint32_t stack[128];
        int top = 0;
        stack[top++] = 0;
        while (top > 0) {
            const Node &n = nodes_[stack[--top]];
            if (n.lo[0] > hi[0] || n.lo[1] > hi[1] || n.lo[2] > hi[2] || n.hi[0] < lo[0] ||
                n.hi[1] < lo[1] || n.hi[2] < lo[2])
                continue;
            if (n.count == 0) {
                stack[top++] = n.left;
                stack[top++] = n.left + 1;
                continue;
            }
            for (uint32_t i = n.first; i < n.first + n.count; ++i) {
                const size_t t = order_[i];
                if (segment_meets(p, q, tris_.corner(t, 0), tris_.corner(t, 1),
                                  tris_.corner(t, 2), tol))
                    return true;
            }
        }
        return false;
    }

private:
    static std::vector<uint32_t> all_of(const Triangles &tris) {
        std::vector<uint32_t> all(tris.count);
        std::iota(all.begin(), all.end(), 0u);
        return all;
    }

    static constexpr uint32_t LEAF_SIZE = 8;
    // Far-field accuracy: the dipole term's relative error is about (1/BETA)²; the
    // decisions it feeds compare w with thresholds 0.25 apart from the values 0 and 1.
    static constexpr double BETA = 2.0;

    struct Node {
        Vec3d center, dipole;
        Vec3d lo, hi;  // bounding box of the triangles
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
        n.lo = lo, n.hi = hi;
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

    // A node as the winding number reads it: squared distance beyond which its dipole
    // (divided by 4π) stands for it.
    struct Far {
        Vec3d center;
        double reach2;
        Vec3d dipole;
        uint32_t left, first, count;
    };

    const Triangles &tris_;
    std::vector<uint32_t> order_;
    std::vector<Vec3d> centroid_;
    std::vector<Node> nodes_;
    std::vector<Far> far_;
    // order_'s triangles' corners, axis by axis: a x, y, z, then b's, then c's.
    std::array<std::vector<float>, 9> corners_;
    std::array<const float *, 9> corner_axes_{};
};

// The band repair's decision for one inactive voxel: its value and closest triangle when it
// joins the band (triangle -1 when it does not), and whether a winding number was evaluated.
struct Restoration {
    float value = 0.0f;
    int32_t triangle = -1;
    bool evaluated = false;
    bool ambiguous = false;
    bool joined = false;
};

// One active voxel's view of its closest triangle.
struct VoxelSide {
    openvdb::Index offset;
    double distance;  // to the closest point, world units
    bool inside;      // by the closest feature's pseudonormal
    bool uncertain;   // the feature's pseudonormal says nothing (open or non-manifold edge)
    bool suspect;     // the closest triangle needs a search over the whole mesh
    bool flooded;     // inside by OpenVDB's flood fill
    uint32_t patch;   // the closest triangle's (SignTriangle::patch)
};

const Coord FACE_STEPS[6] = {Coord(1, 0, 0),  Coord(-1, 0, 0), Coord(0, 1, 0),
                             Coord(0, -1, 0), Coord(0, 0, 1),  Coord(0, 0, -1)};

// The closest of a few candidate triangles to a world point, and what its closest feature's
// pseudonormal says of the point's side.
class Nearest {
public:
    Nearest(const Triangles &tris, rust::Slice<const SignTriangle> features,
            rust::Slice<const Point3> vertex_normals, const Vec3d &p)
        : tris_(tris), features_(features), vertex_normals_(vertex_normals), p_(p) {}

    void consider(int32_t c) {
        if (c < 0 || size_t(c) >= tris_.count || c == t_) return;
        Feature f;
        int w = 0;
        const Vec3d q = closest_on_triangle(p_, tris_.corner(c, 0), tris_.corner(c, 1),
                                            tris_.corner(c, 2), f, w);
        const double d = (p_ - q).lengthSqr();
        if (d < best_) best_ = d, t_ = c, q_ = q, feature_ = f, which_ = w;
    }

    int32_t triangle() const { return t_; }
    double distance() const { return std::sqrt(best_); }
    double distance_sq() const { return best_; }
    bool on_face() const { return feature_ == Feature::Face; }
    const Vec3d &point() const { return p_; }

    // (p - q) · pseudonormal: negative inside; `uncertain` where the feature is an open or
    // non-manifold edge or vertex.
    double side(bool &uncertain) const {
        const size_t t = size_t(t_);
        const Vec3d a = tris_.corner(t, 0), b = tris_.corner(t, 1), c = tris_.corner(t, 2);
        const SignTriangle &st = features_[t];
        Vec3d normal;
        uncertain = false;
        switch (feature_) {
        case Feature::Face: normal = (b - a).cross(c - a); break;
        case Feature::Edge:
            normal = vec(st.edge_normals[which_]);
            uncertain = st.uncertain_edges[which_];
            break;
        case Feature::Vertex:
            normal = vec(vertex_normals_[tris_.idx[3 * t + which_]]);
            uncertain = st.uncertain_vertices[which_];
            break;
        }
        return (p_ - q_).dot(normal);
    }

private:
    const Triangles &tris_;
    rust::Slice<const SignTriangle> features_;
    rust::Slice<const Point3> vertex_normals_;
    Vec3d p_, q_{0.0};
    double best_ = std::numeric_limits<double>::infinity();
    int32_t t_ = -1;
    Feature feature_ = Feature::Face;
    int which_ = 0;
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
    // The triangles' hierarchy: closest triangles (exact and repair), winding numbers.
    const WindingTree mesh_tree(tris);
    // A closed patch (no open, non-manifold or misoriented edge) wound outward around a
    // volume adds exactly 1 to w inside it and 0 outside, as its closest feature's
    // pseudonormal says: near it, w is that plus the winding number of the rest of the mesh,
    // often a small part (a stray sheet beside a closed body). A tree per such patch (for
    // its closest features) and one over the other triangles give it; with many closed
    // patches, the whole tree does.
    std::vector<int32_t> own_tree_of;  // by patch: index in own_trees, or -1
    std::vector<WindingTree> own_trees;
    std::unique_ptr<WindingTree> rest_tree;
    if (winding) {
        uint32_t patches = 0;
        for (size_t t = 0; t < tris.count; ++t) patches = std::max(patches, features[t].patch + 1);
        std::vector<char> open(patches, 0);
        std::vector<double> volume(patches, 0.0);
        Vec3d lo(std::numeric_limits<double>::max()), hi(-std::numeric_limits<double>::max());
        for (size_t t = 0; t < tris.count; ++t) {
            const SignTriangle &f = features[t];
            open[f.patch] |= f.uncertain_edges[0] || f.uncertain_edges[1] || f.uncertain_edges[2];
            const Vec3d a = tris.corner(t, 0), b = tris.corner(t, 1), c = tris.corner(t, 2);
            volume[f.patch] += a.dot(b.cross(c)) / 6.0;
            for (const Vec3d &v : {a, b, c})
                lo = openvdb::math::minComponent(lo, v), hi = openvdb::math::maxComponent(hi, v);
        }
        // Wound outward around a volume: not a flat double-sided sheet, nor inside out.
        const double some_volume = 1e-6 * std::pow((hi - lo).length(), 3);
        constexpr uint32_t MOST_OWN_TREES = 16;
        std::vector<std::vector<uint32_t>> members;
        std::vector<uint32_t> rest;
        own_tree_of.assign(patches, -1);
        for (uint32_t p = 0; p < patches; ++p)
            if (!open[p] && volume[p] > some_volume) {
                own_tree_of[p] = int32_t(members.size());
                members.emplace_back();
            }
        if (!members.empty() && members.size() <= MOST_OWN_TREES) {
            for (size_t t = 0; t < tris.count; ++t) {
                const int32_t k = own_tree_of[features[t].patch];
                (k < 0 ? rest : members[size_t(k)]).push_back(uint32_t(t));
            }
            own_trees.reserve(members.size());
            for (auto &m : members) own_trees.emplace_back(tris, std::move(m));
            rest_tree = std::make_unique<WindingTree>(tris, std::move(rest));
        } else {
            own_tree_of.clear();
        }
    }
    // Whether q lies inside own tree j's patch, by the patch's own closest feature (exact for
    // a closed patch that does not cross itself); -1 where that feature says nothing.
    const auto inside_own = [&](const Vec3d &q, size_t j) {
        Nearest own(tris, features, vertex_normals, q);
        own_trees[j].find_nearest(own);
        bool uncertain = false;
        const double side = own.triangle() < 0 ? 0.0 : own.side(uncertain);
        return side == 0.0 || !std::isfinite(side) ? -1 : int(side < 0.0);
    };
    // w at q, a voxel's centre nearest the given patch (-1: unknown). Inside a closed patch
    // it is material whatever the rest of the mesh adds: a stray sheet does not take
    // material from a closed body (w reads 1 there then, or more).
    const auto winding_at = [&](const Vec3d &q, int32_t patch) {
        if (own_trees.empty()) return mesh_tree(q);
        if (patch < 0 || own_tree_of[size_t(patch)] < 0) {
            const double w = mesh_tree(q);
            if (w > params.threshold) return w;
            for (size_t j = 0; j < own_trees.size(); ++j)
                if (inside_own(q, j) == 1) return 1.0;
            return w;
        }
        double w = (*rest_tree)(q);
        bool in_closed = false;
        for (size_t j = 0; j < own_trees.size(); ++j) {
            const int in = inside_own(q, j);
            if (in < 0) return mesh_tree(q);
            w += in, in_closed |= in == 1;
        }
        return in_closed ? std::max(w, 1.0) : w;
    };
    const float background = tree.background();
    // Centres this near the surface are on it within OpenVDB's f32 index arithmetic: either
    // sign is right, and the plain build's stands.
    const double on_surface = 1e-3 * h;
    const double threshold = params.threshold;
    const auto ambiguous = [](double w) { return w > 0.25 && w < 0.75; };
    // The winding route's view of each band voxel, for the join below: outside with w ≤ ½,
    // outside with ½ < w ≤ threshold (under a hole's cap, or beside a stray sheet), inside;
    // outside, w on either side of ½ (a group's samples were); NO_CLASS where w was not what
    // decided.
    enum : uint8_t { NO_CLASS = 0, LOW, HIGH, MATERIAL, UNSURE, CLASS = 7, CORRECTED = 8 };
    const auto bin = [&](double w) -> uint8_t {
        return w > threshold ? MATERIAL : (w > 0.5 ? HIGH : LOW);
    };
    std::vector<std::array<uint8_t, 512>> classes(winding ? leaves.size() : 0);

    std::atomic<uint64_t> band{0}, unindexed{0}, corrected{0}, to_inside{0}, evaluations{0},
        ambiguous_count{0};
    tbb::enumerable_thread_specific<std::vector<Coord>> corrected_at;
    tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t> &r) {
        openvdb::Int32Grid::ConstAccessor index = index_grid.getConstAccessor();
        std::vector<VoxelSide> sides;
        uint64_t n_band = 0, n_unindexed = 0, n_corrected = 0, n_inside = 0, n_eval = 0, n_amb = 0;
        std::vector<Coord> &fixed = corrected_at.local();
        for (size_t li = r.begin(); li < r.end(); ++li) {
            auto &leaf = *leaves[li];
            sides.clear();
            if (winding) classes[li].fill(NO_CLASS);
            for (auto it = leaf.cbeginValueOn(); it; ++it) {
                ++n_band;
                const Coord ijk = it.getCoord();
                const Vec3d p = xform->indexToWorld(ijk);
                // meshToVolume's closest polygon of a voxel is exact only near the surface;
                // beyond, it is carried over from a neighbour. The nearest of the voxel's and
                // its six neighbours' polygons is the closest one.
                Nearest nearest(tris, features, vertex_normals, p);
                // Neighbours mostly share a polygon: each is measured once.
                std::array<int32_t, 7> seen;
                size_t n_seen = 0;
                const auto candidate = [&](int32_t c) {
                    if (std::find(seen.begin(), seen.begin() + n_seen, c) != seen.begin() + n_seen) return;
                    seen[n_seen++] = c;
                    nearest.consider(c);
                };
                int32_t c = 0;
                index.probeValue(ijk, c);  // the voxel's own polygon, active or not
                candidate(c);
                for (const Coord &step : FACE_STEPS)
                    if (index.probeValue(ijk + step, c)) candidate(c);
                const int32_t t = nearest.triangle();
                if (t < 0) {
                    ++n_unindexed;
                    continue;
                }
                bool uncertain = false;
                const double dist = nearest.distance();
                const double side = nearest.side(uncertain);
                // On the surface, or a degenerate feature: the plain build's sign stands.
                if (dist <= on_surface || side == 0.0 || !std::isfinite(side)) continue;
                // Seen at an edge or corner from near the surface, a neighbour's triangle is
                // often a facet beside the closest one, and its pseudonormal can be wrong.
                const bool suspect = !nearest.on_face() && dist < h;
                sides.push_back({it.pos(), dist, side < 0.0, uncertain, suspect, *it < 0.0f,
                                 features[t].patch});
            }
            // Decisions: inside or not, per voxel.
            std::array<bool, 512> decide_inside{};
            std::array<bool, 512> decided{};
            if (!winding) {
                // Where the pseudonormal overturns the flood fill, or its triangle is suspect,
                // the closest triangle is looked up over the whole mesh: meshToVolume's guess
                // from the neighbours can be a neighbouring facet of the wall in a narrow gap.
                for (VoxelSide &s : sides) {
                    const bool flood_inside = leaf.getValue(s.offset) < 0.0f;
                    bool inside = s.inside;
                    if (inside != flood_inside || s.suspect) {
                        const Vec3d p = xform->indexToWorld(leaf.offsetToGlobalCoord(s.offset));
                        Nearest exact(tris, features, vertex_normals, p);
                        mesh_tree.find_nearest(exact);
                        bool uncertain = false;
                        const double side = exact.side(uncertain);
                        s.distance = exact.distance();
                        if (side != 0.0 && std::isfinite(side)) inside = side < 0.0;
                    }
                    decide_inside[s.offset] = inside, decided[s.offset] = true;
                }
            } else {
                const auto per_voxel = [&](const VoxelSide &s) {
                    const double w =
                        winding_at(xform->indexToWorld(leaf.offsetToGlobalCoord(s.offset)), int32_t(s.patch));
                    ++n_eval;
                    n_amb += ambiguous(w);
                    decide_inside[s.offset] = w > threshold;
                    decided[s.offset] = true;
                    classes[li][s.offset] = bin(w);
                };
                // Groups: the voxels on one side of one patch, whose closest triangles join
                // across manifold, consistently oriented edges. The points nearest that side
                // of the patch form one region, joined across those edges, that no other
                // surface enters (it would be nearer), so they see one smooth w: two samples
                // that agree decide the group; else, or where the feature is open or
                // non-manifold, every voxel is evaluated. Voxel centres are no region, though:
                // two can be nearest the patch on either side of another surface that passes
                // between them farther off; where that is a closed patch, the check below
                // catches a voxel the group calls outside.
                std::sort(sides.begin(), sides.end(), [](const VoxelSide &x, const VoxelSide &y) {
                    return x.patch != y.patch ? x.patch < y.patch : x.inside < y.inside;
                });
                for (size_t first = 0; first < sides.size();) {
                    size_t last = first;
                    bool mixed = false;
                    const VoxelSide *near = &sides[first], *far = &sides[first];
                    while (last < sides.size() && sides[last].patch == sides[first].patch &&
                           sides[last].inside == sides[first].inside) {
                        const VoxelSide &s = sides[last++];
                        mixed |= s.uncertain;
                        if (s.distance < near->distance) near = &s;
                        if (s.distance > far->distance) far = &s;
                    }
                    double wn = 0.0, wf = 0.0;
                    if (!mixed) {
                        const auto at = [&](const VoxelSide *v) {
                            return winding_at(xform->indexToWorld(leaf.offsetToGlobalCoord(v->offset)),
                                              int32_t(v->patch));
                        };
                        wn = at(near);
                        wf = near == far ? wn : at(far);
                        n_eval += near == far ? 1 : 2;
                        mixed = (wn > threshold) != (wf > threshold);
                    }
                    if (mixed) {
                        for (size_t i = first; i < last; ++i) per_voxel(sides[i]);
                    } else {
                        if (ambiguous(wn) || ambiguous(wf)) n_amb += last - first;
                        // Which voxels of a group outside lie above ½ matters only if the
                        // join reaches them: it evaluates them then.
                        const uint8_t k = bin(wn) == bin(wf) ? bin(wn) : uint8_t(UNSURE);
                        for (size_t i = first; i < last; ++i)
                            decide_inside[sides[i].offset] = wn > threshold,
                            decided[sides[i].offset] = true, classes[li][sides[i].offset] = k;
                    }
                    first = last;
                }
            }
            for (const VoxelSide &s : sides) {
                if (!decided[s.offset]) continue;
                const float v = leaf.getValue(s.offset);
                // Inside a closed patch is material (see winding_at); the flood fill, right
                // inside closed patches, says where to look.
                if (winding && !decide_inside[s.offset] && s.flooded && !own_trees.empty()) {
                    const Vec3d p = xform->indexToWorld(leaf.offsetToGlobalCoord(s.offset));
                    for (size_t j = 0; j < own_trees.size() && !decide_inside[s.offset]; ++j)
                        if (inside_own(p, j) == 1)
                            decide_inside[s.offset] = true, classes[li][s.offset] = MATERIAL;
                }
                const bool inside = decide_inside[s.offset];
                if ((v < 0.0f) == inside) continue;
                const float mag = std::min(float(s.distance), background);
                leaf.setValueOnly(s.offset, inside ? -mag : mag);
                fixed.push_back(leaf.offsetToGlobalCoord(s.offset));
                ++n_corrected;
                n_inside += inside;
                if (winding) classes[li][s.offset] |= CORRECTED;
            }
        }
        band += n_band, unindexed += n_unindexed, corrected += n_corrected, to_inside += n_inside;
        evaluations += n_eval, ambiguous_count += n_amb;
    });

    // The join. Under a hole in the mesh (an open-topped vessel, a slit between two patches)
    // w falls from 1 to 0 across the opening, so that the material just under it reads
    // below the threshold. A voxel with w > 1/2 that reaches a voxel inside material without
    // crossing the mesh, through face neighbours of such voxels, is inside: the material
    // ends at the hole's cap, the surface w = 1/2 spanning it. Beside a stray open sheet w
    // exceeds 1/2 too, but such a region meets the material only across the mesh.
    uint64_t joined = 0;
    // Segments between voxel centres this near a triangle cross the mesh.
    const double join_tol = 1e-4 * h;
    if (winding) {
        std::unordered_map<Coord, uint32_t> leaf_at;
        for (size_t li = 0; li < leaves.size(); ++li) leaf_at.emplace(leaves[li]->origin(), uint32_t(li));
        const auto class_of = [&](const Coord &ijk) -> uint8_t * {
            const auto it = leaf_at.find(ijk & ~(openvdb::FloatTree::LeafNodeType::DIM - 1));
            if (it == leaf_at.end()) return nullptr;
            return &classes[it->second][openvdb::FloatTree::LeafNodeType::coordToOffset(ijk)];
        };
        const auto is = [&](const Coord &ijk, uint8_t c) {
            const uint8_t *k = class_of(ijk);
            return k && (*k & CLASS) == c;
        };
        // Voxels with w > 1/2 (or perhaps) beside material: the first front.
        tbb::enumerable_thread_specific<std::vector<Coord>> starts;
        tbb::parallel_for(tbb::blocked_range<size_t>(0, leaves.size()), [&](const tbb::blocked_range<size_t> &r) {
            std::vector<Coord> &out = starts.local();
            for (size_t li = r.begin(); li < r.end(); ++li)
                for (openvdb::Index off = 0; off < 512; ++off) {
                    const uint8_t k = classes[li][off] & CLASS;
                    if (k != HIGH && k != UNSURE) continue;
                    const Coord ijk = leaves[li]->offsetToGlobalCoord(off);
                    for (const Coord &step : FACE_STEPS)
                        if (is(ijk + step, MATERIAL)) {
                            out.push_back(ijk);
                            break;
                        }
                }
        });
        std::vector<Coord> front;
        for (const auto &v : starts) front.insert(front.end(), v.begin(), v.end());
        // Per voxel of the front: its class, once evaluated where unsure; whether it joins.
        std::vector<std::pair<uint8_t, bool>> joins;
        std::atomic<uint64_t> lazy{0};
        while (!front.empty()) {
            tbb::parallel_sort(front.begin(), front.end());
            front.erase(std::unique(front.begin(), front.end()), front.end());
            joins.assign(front.size(), {NO_CLASS, false});
            // Decided against the classes as they stand, so that the result does not depend
            // on the threads' schedule.
            tbb::parallel_for(tbb::blocked_range<size_t>(0, front.size()), [&](const tbb::blocked_range<size_t> &r) {
                for (size_t i = r.begin(); i < r.end(); ++i) {
                    const Coord &ijk = front[i];
                    const Vec3d p = xform->indexToWorld(ijk);
                    uint8_t k = *class_of(ijk) & CLASS;
                    if (k == UNSURE) k = bin(winding_at(p, -1)), ++lazy;
                    joins[i].first = k;
                    if (k != HIGH) continue;
                    for (const Coord &step : FACE_STEPS)
                        if (is(ijk + step, MATERIAL) &&
                            !mesh_tree.crosses(p, xform->indexToWorld(ijk + step), join_tol)) {
                            joins[i].second = true;
                            break;
                        }
                }
            });
            std::vector<Coord> next;
            FloatGrid::Accessor acc = grid->getAccessor();
            for (size_t i = 0; i < front.size(); ++i) {
                const Coord &ijk = front[i];
                uint8_t &k = *class_of(ijk);
                const uint8_t evaluated = joins[i].first;
                if ((k & CLASS) != HIGH && (k & CLASS) != UNSURE) continue;
                k = uint8_t((k & ~CLASS) | evaluated);
                if (!joins[i].second) continue;
                acc.setValueOnly(ijk, -std::abs(acc.getValue(ijk)));
                // Joined, the voxel has the flood fill's sign again, or a new correction.
                if (k & CORRECTED) {
                    --corrected;
                } else {
                    ++corrected, ++to_inside;
                    corrected_at.local().push_back(ijk);
                }
                k = MATERIAL;
                ++joined;
                for (const Coord &step : FACE_STEPS)
                    if (is(ijk + step, HIGH) || is(ijk + step, UNSURE)) next.push_back(ijk + step);
            }
            front.swap(next);
        }
        evaluations += lazy;
    }

    // Band repair. meshToVolume's self-intersection cleanup drops the band voxels that its
    // flood fill calls interior and that touch no exterior voxel: in a filled gap, voxels a
    // fraction of a voxel from the walls are left inactive, and the signed flood fill below
    // would carry the gap's corrected sign through those holes into the material. From the
    // corrected voxels on, every inactive face neighbour nearer the mesh than the band width
    // is made active with its distance and sign, and the search goes on from it.
    // The cleanup also drops whole surfaces its flood fill calls interior: the walls of a
    // closed cavity (outside beyond them), or a shell inside another one (inside on both
    // sides). A triangle whose centre has no band is probed a step off its outer side: |w|
    // < 1/2 there is a cavity, whose band is restored from that triangle on; else it is
    // buried in material and only counted.
    std::vector<std::pair<Coord, int32_t>> seeds;
    uint64_t buried = 0;
    if (!winding) {
        tbb::enumerable_thread_specific<std::vector<std::pair<Coord, int32_t>>> seeds_at;
        std::atomic<uint64_t> buried_count{0};
        tbb::parallel_for(tbb::blocked_range<size_t>(0, tris.count), [&](const tbb::blocked_range<size_t> &r) {
            FloatGrid::ConstAccessor acc = grid->getConstAccessor();
            for (size_t t = r.begin(); t < r.end(); ++t) {
                const Vec3d a = tris.corner(t, 0), b = tris.corner(t, 1), c = tris.corner(t, 2);
                const Vec3d centre = (a + b + c) / 3.0;
                const Coord ijk = xform->worldToIndexNodeCentered(centre);
                if (acc.isValueOn(ijk)) continue;
                Vec3d normal = (b - a).cross(c - a);
                if (!(normal.lengthSqr() > 0.0)) continue;
                normal.normalize();
                if (std::abs(mesh_tree(centre + 1e-3 * h * normal)) < 0.5)
                    seeds_at.local().emplace_back(ijk, int32_t(t));
                else
                    ++buried_count;
            }
        });
        for (const auto &v : seeds_at) seeds.insert(seeds.end(), v.begin(), v.end());
        buried = buried_count;
    }
    uint64_t restored = 0;
    {
        const double widest = std::max(params.exterior_width, params.interior_width) * h;
        // What the inactive voxel ijk becomes: a band voxel when it lies within the band width.
        // Read-only, so that a whole front of voxels is decided at once.
        const auto decide = [&](const Coord &ijk, int32_t hint, FloatGrid::ConstAccessor &acc,
                                openvdb::Int32Grid::ConstAccessor &index, Restoration &out) {
            if (acc.isValueOn(ijk)) return;
            const Vec3d p = xform->indexToWorld(ijk);
            // The closest of the neighbours' triangles, as meshToVolume widens its band;
            // over the whole mesh where its side overturns the flood fill.
            Nearest nearest(tris, features, vertex_normals, p);
            nearest.consider(hint);
            int32_t c = 0;
            for (const Coord &near : FACE_STEPS)
                if (index.probeValue(ijk + near, c)) nearest.consider(c);
            if (nearest.triangle() < 0) return;
            bool uncertain = false;
            double side = nearest.side(uncertain);
            const bool flood_inside = acc.getValue(ijk) < 0.0f;
            // A seed's triangle alone is no closest triangle: over the whole mesh too.
            if (hint >= 0 || (side < 0.0) != flood_inside ||
                (!nearest.on_face() && nearest.distance() < h)) {
                mesh_tree.find_nearest(nearest);
                side = nearest.side(uncertain);
            }
            const double dist = nearest.distance();
            if (dist >= widest || side == 0.0 || !std::isfinite(side)) return;
            // On the surface either sign is right: the flood fill's stands, with the distance.
            const bool on_it = dist <= on_surface;
            bool inside = on_it ? flood_inside : side < 0.0;
            if (winding && !on_it) {
                const double w = winding_at(p, int32_t(features[size_t(nearest.triangle())].patch));
                out.evaluated = true;
                out.ambiguous = ambiguous(w);
                inside = w > threshold;
                // The join, as above: beside a band voxel inside, not across the mesh.
                for (const Coord &step : FACE_STEPS) {
                    if (inside || !(w > 0.5)) break;
                    const Coord q = ijk + step;
                    if (acc.isValueOn(q) && acc.getValue(q) < 0.0f &&
                        !mesh_tree.crosses(p, xform->indexToWorld(q), join_tol))
                        inside = out.joined = true;
                }
            }
            if (dist >= (inside ? params.interior_width : params.exterior_width) * h) return;
            const float mag = std::min(float(dist), background);
            out.value = inside ? -mag : mag;
            out.triangle = nearest.triangle();
        };
        // Breadth first, one front at a time: the front's voxels are decided in parallel
        // against the grid as it stands, then applied in coordinate order, so the grid does
        // not depend on the threads' schedule. Each restored voxel's inactive face
        // neighbours form the next front.
        std::vector<std::pair<Coord, int32_t>> front;  // a voxel and its triangle hint
        std::vector<Restoration> decided;
        const auto add_inactive_neighbours = [](auto &acc, const Coord &ijk, auto &to) {
            for (const Coord &step : FACE_STEPS)
                if (!acc.isValueOn(ijk + step)) to.emplace_back(ijk + step, -1);
        };
        const auto grow = [&] {
            while (!front.empty()) {
                tbb::parallel_sort(front.begin(), front.end());
                front.erase(std::unique(front.begin(), front.end()), front.end());
                decided.assign(front.size(), Restoration{});
                tbb::parallel_for(tbb::blocked_range<size_t>(0, front.size()), [&](const tbb::blocked_range<size_t> &r) {
                    FloatGrid::ConstAccessor acc = grid->getConstAccessor();
                    openvdb::Int32Grid::ConstAccessor index = index_grid.getConstAccessor();
                    for (size_t i = r.begin(); i < r.end(); ++i)
                        decide(front[i].first, front[i].second, acc, index, decided[i]);
                });
                std::vector<std::pair<Coord, int32_t>> next;
                FloatGrid::Accessor acc = grid->getAccessor();
                openvdb::Int32Grid::Accessor index = index_grid.getAccessor();
                for (size_t i = 0; i < front.size(); ++i) {
                    const Restoration &r = decided[i];
                    stats.winding_evaluations += r.evaluated;
                    stats.ambiguous_voxels += r.ambiguous;
                    joined += r.joined;
                    const Coord &ijk = front[i].first;
                    if (r.triangle < 0 || acc.isValueOn(ijk)) continue;
                    acc.setValueOn(ijk, r.value);
                    index.setValueOn(ijk, r.triangle);
                    ++restored;
                    add_inactive_neighbours(acc, ijk, next);
                }
                front.swap(next);
            }
        };
        {
            // Most corrected voxels' neighbours are band voxels already: only the others start.
            std::vector<Coord> fixed;
            for (const auto &v : corrected_at) fixed.insert(fixed.end(), v.begin(), v.end());
            tbb::enumerable_thread_specific<std::vector<std::pair<Coord, int32_t>>> starts;
            tbb::parallel_for(tbb::blocked_range<size_t>(0, fixed.size()), [&](const tbb::blocked_range<size_t> &r) {
                FloatGrid::ConstAccessor acc = grid->getConstAccessor();
                std::vector<std::pair<Coord, int32_t>> &out = starts.local();
                for (size_t i = r.begin(); i < r.end(); ++i) add_inactive_neighbours(acc, fixed[i], out);
            });
            for (const auto &v : starts) front.insert(front.end(), v.begin(), v.end());
        }
        grow();
        // The cavities last: the gaps' walls, restored above, are no seeds. A seed on the
        // surface (within f32 rounding) is restored, and its neighbours start.
        for (const auto &[ijk, t] : seeds) {
            front.emplace_back(ijk, t);
            for (const Coord &step : FACE_STEPS) front.emplace_back(ijk + step, t);
        }
        grow();
    }
    stats.band_voxels = band + restored;
    stats.unindexed_voxels = unindexed;
    stats.corrected_voxels = corrected;
    stats.to_inside = to_inside;
    stats.restored_voxels = restored;
    stats.buried_triangles = buried;
    stats.winding_evaluations += evaluations;
    stats.joined_voxels = joined;
    stats.ambiguous_voxels += ambiguous_count;
    // The inactive voxels and tiles take the sign of the corrected band around them.
    if (corrected > 0 || restored > 0) openvdb::tools::signedFloodFill(tree);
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
