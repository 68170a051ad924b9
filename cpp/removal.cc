// Material removal: the volume a tool body sweeps along straight moves, taken from a level set
// in place (or added to one: a build state records what was removed). The swept body's signed distance is evaluated analytically in the grid's band (a
// rounded cylinder swept along a segment is exact in closed form for moves across or along the
// axis, and a convex 1-D minimum otherwise), then combined by CSG difference, max(φ, −tool), or
// union, min(φ, tool).
#include "levelset-grid/cpp/grid_impl.h"
#include "levelset-grid/src/ffi.rs.h"

#include <openvdb/tools/Composite.h>
#include <openvdb/tools/ParticlesToLevelSet.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace levelset_grid {

using openvdb::Coord;
using openvdb::CoordBBox;
using openvdb::FloatGrid;
using openvdb::Vec3d;
using LeafT = openvdb::FloatTree::LeafNodeType;

namespace {

// One move in the tool frame: axis a with an orthonormal (u, v) across it, and the move d
// split into its part along the axis and its 2-D part across it.
struct Sweep {
    Vec3d p0, a, u, v;
    double along;      // d · a
    double eu, ev;     // d across the axis, in (u, v)
    Vec3d lo, hi;      // world box of the swept body
};

// Signed distance to the cylinder of radius rho over [s0, s1] along the axis, from a point at
// axial position t and radial offset (x, y).
// (sqrt rather than hypot: hypot's overflow care costs several times more, and tool
// coordinates are far from overflowing.)
inline double cylinder_sd(double t, double x, double y, double rho, double s0, double s1) {
    const double r = std::sqrt(x * x + y * y) - rho;
    const double z = std::max(s0 - t, t - s1);
    const double ro = std::max(r, 0.0), zo = std::max(z, 0.0);
    return std::min(std::max(r, z), 0.0) + std::sqrt(ro * ro + zo * zo);
}

// Distance from the point (t, x, y) of the tool frame to the parallelogram swept by the axial
// segment [s0, s1] along the move (along, eu, ev): the core of a ball end's sweep, any move.
inline double parallelogram_distance(double t, double x, double y, double s0, double s1,
                                     double along, double eu, double ev) {
    const Vec3d q(t, x, y), e1(1.0, 0.0, 0.0), e2(along, eu, ev);
    const double l1 = s1 - s0;
    // Inside the parallelogram's projection: the distance to its plane.
    const Vec3d n = e1.cross(e2);
    const double nn = n.lengthSqr();
    const Vec3d r = q - Vec3d(s0, 0.0, 0.0);
    if (nn > 1e-24) {
        // Coordinates (a along the axis, b along the move) of the projection of r.
        const double e22 = e2.lengthSqr(), e12 = e2[0];
        const double det = e22 - e12 * e12;  // |e1|² = 1
        const double r1 = r[0], r2 = r.dot(e2);
        const double a = (r1 * e22 - r2 * e12) / det, b = (r2 - r1 * e12) / det;
        if (a >= 0.0 && a <= l1 && b >= 0.0 && b <= 1.0) return std::abs(r.dot(n)) / std::sqrt(nn);
    }
    auto segment = [&](const Vec3d &p0, const Vec3d &d) {
        const double dd = d.lengthSqr();
        const double k = dd > 0 ? std::clamp((q - p0).dot(d) / dd, 0.0, 1.0) : 0.0;
        return (q - p0 - k * d).lengthSqr();
    };
    const Vec3d a0(s0, 0.0, 0.0), a1(s1, 0.0, 0.0);
    const double d2 = std::min({segment(a0, e1 * l1), segment(a0 + e2, e1 * l1), segment(a0, e2),
                                segment(a1, e2)});
    return std::sqrt(d2);
}

// Signed distance from world point x to the body swept by `s` (the union of its parts, each a
// core cylinder grown by its offset: the sweep of a Minkowski sum is the sum of the sweeps).
double swept_sd(const Sweep &s, const std::vector<BodyPart> &body, const Vec3d &x) {
    const Vec3d q = x - s.p0;
    const double t = q.dot(s.a), qu = q.dot(s.u), qv = q.dot(s.v);
    const double across2 = s.eu * s.eu + s.ev * s.ev;
    const bool axial = across2 <= 1e-24;
    const bool level = std::abs(s.along) <= 1e-12;
    // Axial or level moves: the closest translate along the move is found in closed form.
    double w = 0.0;
    if (!axial && level) w = std::clamp((qu * s.eu + qv * s.ev) / across2, 0.0, 1.0);
    double best = std::numeric_limits<double>::infinity();
    for (const BodyPart &p : body) {
        double sd;
        if (axial) {
            sd = cylinder_sd(t, qu, qv, p.core_radius, p.t0 + std::min(0.0, s.along),
                             p.t1 + std::max(0.0, s.along));
        } else if (level) {
            sd = cylinder_sd(t, qu - w * s.eu, qv - w * s.ev, p.core_radius, p.t0, p.t1);
        } else if (p.core_radius == 0.0) {
            sd = parallelogram_distance(t, qu, qv, p.t0, p.t1, s.along, s.eu, s.ev);
        } else {
            // The signed distance to a convex set is convex in the translation: golden
            // section over the move's parameter.
            auto f = [&](double k) {
                return cylinder_sd(t - k * s.along, qu - k * s.eu, qv - k * s.ev,
                                   p.core_radius, p.t0, p.t1);
            };
            const double g = 0.5 * (std::sqrt(5.0) - 1.0);
            double lo = 0.0, hi = 1.0;
            double m1 = hi - g * (hi - lo), m2 = lo + g * (hi - lo);
            double f1 = f(m1), f2 = f(m2);
            for (int i = 0; i < 40 && hi - lo > 1e-7; ++i) {
                if (f1 <= f2) {
                    hi = m2, m2 = m1, f2 = f1;
                    m1 = hi - g * (hi - lo), f1 = f(m1);
                } else {
                    lo = m1, m1 = m2, f1 = f2;
                    m2 = lo + g * (hi - lo), f2 = f(m2);
                }
            }
            sd = std::min({f1, f2, f(0.0), f(1.0)});
        }
        best = std::min(best, sd - p.offset);
    }
    return best;
}

Sweep make_sweep(const SweptMove &m, const std::vector<BodyPart> &body, double reach) {
    Sweep s;
    s.p0 = Vec3d(m.start.x, m.start.y, m.start.z);
    const Vec3d p1(m.end.x, m.end.y, m.end.z);
    s.a = Vec3d(m.axis.x, m.axis.y, m.axis.z);
    require(s.p0.isFinite() && p1.isFinite() && s.a.isFinite(), "move (not finite)");
    require(std::abs(s.a.length() - 1.0) < 1e-9, "move axis (not a unit vector)");
    const Vec3d helper = std::abs(s.a[0]) < 0.9 ? Vec3d(1, 0, 0) : Vec3d(0, 1, 0);
    s.u = s.a.cross(helper).unitSafe();
    s.v = s.a.cross(s.u);
    const Vec3d d = p1 - s.p0;
    s.along = d.dot(s.a);
    s.eu = d.dot(s.u);
    s.ev = d.dot(s.v);
    // The box of every part's core segment at both ends, grown by its radius and offset.
    s.lo = Vec3d(std::numeric_limits<double>::infinity());
    s.hi = -s.lo;
    for (const BodyPart &p : body) {
        const double grow = p.core_radius + p.offset + reach;
        for (const Vec3d &e : {s.p0, p1})
            for (double t : {p.t0, p.t1}) {
                const Vec3d c = e + t * s.a;
                for (int k = 0; k < 3; ++k) {
                    s.lo[k] = std::min(s.lo[k], c[k] - grow);
                    s.hi[k] = std::max(s.hi[k], c[k] + grow);
                }
            }
    }
    return s;
}

// The smeared volume fraction of a voxel of value phi (a linear ramp one voxel wide).
inline double filled(float phi, double inv_h) {
    return std::clamp(0.5 - double(phi) * inv_h, 0.0, 1.0);
}

}  // namespace

Removal sweep_tool(Grid &g, rust::Slice<const BodyPart> body_in,
                   rust::Slice<const SweptMove> moves, SweepOp op, Clip clip) {
    const FloatGrid &src = G(g);
    check_transform(src);
    require(src.getGridClass() == openvdb::GRID_LEVEL_SET, "grid (not a level set)");
    require(!body_in.empty(), "tool body (empty)");
    const std::vector<BodyPart> body(body_in.begin(), body_in.end());
    for (const BodyPart &p : body)
        require(std::isfinite(p.core_radius) && std::isfinite(p.offset) && p.core_radius >= 0 &&
                    p.offset >= 0 && p.core_radius + p.offset > 0 && std::isfinite(p.t0) &&
                    std::isfinite(p.t1) && p.t0 <= p.t1,
                "tool body part");
    const bool add = op == SweepOp::Add;
    require(op == SweepOp::Add || op == SweepOp::Remove, "sweep operation");
    const int ca = int(clip.axis);
    require(ca >= 0 && ca < 3 && !std::isnan(clip.below), "clip");
    const double h = src.voxelSize()[0], inv_h = 1.0 / h;
    const float bg = src.background();
    const double band = double(bg);
    // A leaf's centre lies within this of each of its voxel centres.
    const double leaf_reach = std::sqrt(3.0) * 3.5 * h;
    std::vector<Sweep> sweeps;
    sweeps.reserve(moves.size());
    for (const SweptMove &m : moves) sweeps.push_back(make_sweep(m, body, band + h));
    // The swept body of move i at x, cut off above the clip plane (both are 1-Lipschitz).
    auto body_sd = [&](size_t i, const Vec3d &x) {
        return std::max(swept_sd(sweeps[i], body, x), x[ca] - clip.below);
    };

    // Candidate leaves (origin, move) from every move's box; bounded before anything is made.
    double positions = 0;
    std::vector<std::pair<Coord, uint32_t>> hits;
    std::vector<CoordBBox> boxes;
    boxes.reserve(sweeps.size());
    for (const Sweep &s : sweeps) {
        const Coord lo = Coord::floor(s.lo * inv_h), hi = Coord::floor(s.hi * inv_h).offsetBy(1);
        const CoordBBox box(Coord(lo[0] & ~7, lo[1] & ~7, lo[2] & ~7),
                            Coord(hi[0] & ~7, hi[1] & ~7, hi[2] & ~7));
        positions += double(box.dim()[0] / 8 + 1) * double(box.dim()[1] / 8 + 1) *
                     double(box.dim()[2] / 8 + 1);
        boxes.push_back(box);
    }
    if (positions > double(1u << 26))
        throw std::bad_alloc();  // reported as Error::OutOfMemory
    {
        auto acc = src.getConstAccessor();
        for (uint32_t i = 0; i < sweeps.size(); ++i) {
            const CoordBBox &box = boxes[i];
            for (int x = box.min()[0]; x <= box.max()[0]; x += 8)
                for (int y = box.min()[1]; y <= box.max()[1]; y += 8)
                    for (int z = box.min()[2]; z <= box.max()[2]; z += 8) {
                        const Coord o(x, y, z);
                        // A tile outside (removing) or inside (adding): nothing changes.
                        if (!acc.probeConstLeaf(o) && (acc.getValue(o) > 0) != add) continue;
                        const Vec3d c = (o.asVec3d() + Vec3d(3.5)) * h;
                        if (body_sd(i, c) - leaf_reach >= band) continue;
                        hits.emplace_back(o, i);
                    }
        }
    }
    std::sort(hits.begin(), hits.end(), [](const auto &l, const auto &r) {
        return l.first < r.first || (l.first == r.first && l.second < r.second);
    });

    // One job per leaf with the moves that reach it. Leaves are made where tiles were first
    // (that changes no value); new values are computed aside and committed only when all are
    // done, so a failure leaves every value as it was.
    struct Job {
        LeafT *leaf;
        size_t first, last;  // its moves: hits[first..last)
    };
    FloatGrid &dst = modify(g);
    std::vector<Job> jobs;
    {
        auto acc = dst.getAccessor();
        for (size_t i = 0; i < hits.size();) {
            size_t j = i;
            while (j < hits.size() && hits[j].first == hits[i].first) ++j;
            jobs.push_back({acc.touchLeaf(hits[i].first), i, j});
            i = j;
        }
    }
    std::vector<std::array<float, 512>> values(jobs.size());
    std::vector<LeafT::NodeMaskType> masks(jobs.size());
    std::vector<double> removed(jobs.size(), 0.0);
    std::vector<char> changed(jobs.size(), 0);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, jobs.size(), 4), [&](const auto &r) {
        for (size_t j = r.begin(); j < r.end(); ++j) {
            const Job &job = jobs[j];
            const Coord origin = job.leaf->origin();
            const float *in = job.leaf->buffer().data();
            float *out = values[j].data();
            // A leaf wholly inside the swept body is left outside the part.
            const Vec3d c = (origin.asVec3d() + Vec3d(3.5)) * h;
            double centre = std::numeric_limits<double>::infinity();
            for (size_t k = job.first; k < job.last; ++k)
                centre = std::min(centre, body_sd(hits[k].second, c));
            const bool swallowed = centre + leaf_reach <= -band;
            double cut = 0.0;
            bool any = false;
            for (int n = 0; n < 512; ++n) {
                const float old = in[n];
                float nv = old;
                if (swallowed) {
                    nv = add ? -bg : bg;
                } else if (add ? old > -bg : old < bg) {
                    const Vec3d x = (origin + Coord(n >> 6, (n >> 3) & 7, n & 7)).asVec3d() * h;
                    double tool = std::numeric_limits<double>::infinity();
                    for (size_t k = job.first; k < job.last && tool > -band; ++k) {
                        // Outside a move's box (grown by the band) it changes nothing here.
                        const Sweep &sw = sweeps[hits[k].second];
                        if (x[0] < sw.lo[0] || x[0] > sw.hi[0] || x[1] < sw.lo[1] ||
                            x[1] > sw.hi[1] || x[2] < sw.lo[2] || x[2] > sw.hi[2])
                            continue;
                        tool = std::min(tool, body_sd(hits[k].second, x));
                    }
                    nv = add ? std::min(old, float(tool)) : std::max(old, float(-tool));
                }
                const bool on = std::abs(nv) < bg;
                nv = on ? nv : (nv < 0 ? -bg : bg);
                any |= nv != old;
                out[n] = nv;
                masks[j].set(n, on);
                cut += std::abs(filled(old, inv_h) - filled(nv, inv_h));
            }
            removed[j] = cut * h * h * h;
            changed[j] = any;
        }
    });

    // Commit (no allocation): values written; a leaf left wholly outside or inside becomes a
    // tile again.
    Removal result{0.0, 0};
    auto acc = dst.getAccessor();
    for (size_t j = 0; j < jobs.size(); ++j) {
        result.volume += removed[j];
        if (!changed[j]) continue;
        ++result.leaves;
        const float *v = values[j].data();
        LeafT *leaf = jobs[j].leaf;
        std::copy(v, v + 512, leaf->buffer().data());
        leaf->setValueMask(masks[j]);
    }
    for (size_t j = 0; j < jobs.size(); ++j) {
        const float *v = values[j].data();
        if (masks[j].isOff() &&
            std::all_of(v, v + 512, [&](float x) { return x == v[0]; }))
            acc.addTile(1, jobs[j].leaf->origin(), v[0], false);
    }
    return result;
}

namespace {
// Spheres of one radius, as OpenVDB's ParticlesToLevelSet reads them.
struct Spheres {
    using PosType = openvdb::Vec3R;
    std::vector<openvdb::Vec3R> centres;
    double radius;
    size_t size() const { return centres.size(); }
    void getPos(size_t n, openvdb::Vec3R &xyz) const { xyz = centres[n]; }
    void getPosRad(size_t n, openvdb::Vec3R &xyz, openvdb::Real &r) const {
        xyz = centres[n];
        r = radius;
    }
};
}  // namespace

void particle_difference(Grid &g, double radius, rust::Slice<const Point3> centres) {
    const FloatGrid &src = G(g);
    require(radius > 0 && std::isfinite(radius), "particle radius");
    Spheres spheres{{}, radius};
    for (const Point3 &p : centres) spheres.centres.emplace_back(p.x, p.y, p.z);
    FloatGrid::Ptr tool = FloatGrid::create(src.background());
    tool->setTransform(src.transform().copy());
    tool->setGridClass(openvdb::GRID_LEVEL_SET);
    openvdb::tools::particlesToSdf(spheres, *tool);
    openvdb::tools::csgDifference(modify(g), *tool);
}

}  // namespace levelset_grid
