// Construction (meshes, primitives, CSG, clip), properties and files of a Grid. It uses
// OpenVDB's explicitly instantiated entry points (meshToVolume with a NullInterrupter&,
// createLevelSetSphere/Box, clip, the CSG copies) so that it compiles in seconds rather than
// re-instantiating those templates.
#include "levelset-grid/cpp/levelset_grid.h"
#include "levelset-grid/cpp/grid_impl.h"
#include "levelset-grid/src/ffi.rs.h"

#include <openvdb/tools/ChangeBackground.h>
#include <openvdb/tools/Clip.h>
#include <openvdb/tools/Composite.h>
#include <openvdb/tools/FastSweeping.h>
#include <openvdb/tools/LevelSetSphere.h>
#include <openvdb/tools/MeshToVolume.h>
#include <openvdb/tools/Prune.h>
#include <openvdb/util/NullInterrupter.h>
#include <openvdb/io/Stream.h>
#include <boost/iostreams/device/array.hpp>
#include <boost/iostreams/stream.hpp>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <dlfcn.h>
#include <fstream>
#include <iostream>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

namespace levelset_grid {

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
    g.impl().reset_caches();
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

}  // namespace

namespace {
// Every vertex index of the triangles is below n.
void require_indices(rust::Slice<const MeshTriangle> triangles, size_t n) {
    for (const MeshTriangle &t : triangles)
        for (uint32_t v : t.v) require(v < n, "triangle index out of range");
}
}  // namespace

std::unique_ptr<Grid> mesh_to_level_set(rust::Slice<const MeshPoint> points,
                                        rust::Slice<const MeshTriangle> triangles,
                                        double voxel_size, float exterior_width,
                                        float interior_width, const ProgressSink &progress) {
    ensure_init();
    const size_t n = points.size();
    require_indices(triangles, n);
    auto xform = transform_for(voxel_size);
    // rust::Slice::operator[] calls into Rust for the pointer: index raw pointers in loops.
    const MeshPoint *xyz = points.data();
    // To index space exactly as tools::meshToLevelSet does (in double, then to float), so the
    // result is identical to OpenVDB's own entry point.
    std::vector<Vec3s> index_points(n);
    tbb::parallel_for(tbb::blocked_range<size_t>(0, n), [&](const tbb::blocked_range<size_t> &r) {
        for (size_t i = r.begin(); i < r.end(); ++i) {
            const Vec3d p = xform->worldToIndex(
                Vec3d(double(xyz[i].x), double(xyz[i].y), double(xyz[i].z)));
            index_points[i] = Vec3s(float(p[0]), float(p[1]), float(p[2]));
        }
    });
    // Triangles are read in place from Rust memory: openvdb::Vec3I is three packed uint32.
    static_assert(sizeof(openvdb::Vec3I) == sizeof(MeshTriangle), "Vec3I layout");
    openvdb::tools::QuadAndTriangleDataAdapter<Vec3s, openvdb::Vec3I> mesh(
        index_points.data(), n, reinterpret_cast<const openvdb::Vec3I *>(triangles.data()),
        triangles.size());
    RustInterrupter interrupter(progress);
    // Passed as the NullInterrupter base so the precompiled instantiation is used.
    openvdb::util::NullInterrupter &base = interrupter;
    return wrap(openvdb::tools::meshToVolume<FloatGrid>(base, mesh, *xform, exterior_width,
                                                       interior_width, 0, nullptr));
}

std::unique_ptr<Grid> reference_mesh_to_level_set(rust::Slice<const MeshPoint> points,
                                                  rust::Slice<const MeshTriangle> triangles,
                                                  double voxel_size, float half_width) {
    ensure_init();
    require_indices(triangles, points.size());
    auto xform = transform_for(voxel_size);
    const MeshPoint *xyz = points.data();
    const MeshTriangle *idx = triangles.data();
    std::vector<Vec3s> pts(points.size());
    for (size_t i = 0; i < pts.size(); ++i) pts[i] = Vec3s(xyz[i].x, xyz[i].y, xyz[i].z);
    std::vector<openvdb::Vec3I> tris(triangles.size());
    for (size_t i = 0; i < tris.size(); ++i)
        tris[i] = openvdb::Vec3I(idx[i].v[0], idx[i].v[1], idx[i].v[2]);
    openvdb::util::NullInterrupter none;
    return wrap(openvdb::tools::meshToLevelSet<FloatGrid>(none, *xform, pts, tris, half_width));
}

std::unique_ptr<Grid> make_sphere(double radius, Point3 center, double voxel_size,
                                  double half_width) {
    ensure_init();
    return wrap(openvdb::tools::createLevelSetSphere<FloatGrid>(
        float(radius), openvdb::Vec3f(float(center.x), float(center.y), float(center.z)),
        float(voxel_size), float(half_width)));
}

std::unique_ptr<Grid> make_box(Point3 min, Point3 max, double voxel_size, double half_width) {
    ensure_init();
    const openvdb::math::BBox<Vec3d> box(Vec3d(min.x, min.y, min.z), Vec3d(max.x, max.y, max.z));
    return wrap(openvdb::tools::createLevelSetBox<FloatGrid>(box, *transform_for(voxel_size),
                                                            half_width));
}

std::unique_ptr<Grid> csg(const Grid &a, const Grid &b, CsgOp op) {
    check_same_transform(G(a), G(b));
    switch (op) {
        case CsgOp::Union: return wrap(openvdb::tools::csgUnionCopy(G(a), G(b)));
        case CsgOp::Intersection: return wrap(openvdb::tools::csgIntersectionCopy(G(a), G(b)));
        case CsgOp::Difference: return wrap(openvdb::tools::csgDifferenceCopy(G(a), G(b)));
    }
    throw openvdb::ValueError("unknown CSG operation");
}

std::unique_ptr<Grid> deep_copy(const Grid &g) { return wrap(G(g).deepCopy()); }

std::unique_ptr<Grid> clip(const Grid &g, Point3 min, Point3 max) {
    const openvdb::BBoxd box(Vec3d(min.x, min.y, min.z), Vec3d(max.x, max.y, max.z));
    return wrap(openvdb::tools::clip(G(g), box, true));
}

double voxel_size(const Grid &g) { return G(g).voxelSize()[0]; }
float background(const Grid &g) { return G(g).background(); }
uint64_t active_voxel_count(const Grid &g) { return G(g).activeVoxelCount(); }
uint64_t leaf_count(const Grid &g) { return G(g).tree().leafCount(); }
uint64_t memory_usage(const Grid &g) { return G(g).memUsage(); }

IndexBounds index_bounds(const Grid &g) {
    const openvdb::CoordBBox b = G(g).evalActiveVoxelBoundingBox();
    if (b.empty()) return IndexBounds{Ijk{0, 0, 0}, Ijk{0, 0, 0}, true};
    const auto ijk = [](const Coord &c) { return Ijk{c[0], c[1], c[2]}; };
    return IndexBounds{ijk(b.min()), ijk(b.max()), false};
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

std::unique_ptr<Grid> read_vdb(rust::Slice<const uint8_t> bytes, rust::Str name) {
    ensure_init();
    // The bytes the caller checked are the bytes read: reading the path again would read the
    // file twice and could read another file than the one checked. A File-format stream reads
    // as an io::Stream (descriptor, then grid, in order); delayLoad=false reads every leaf now
    // instead of mapping a temporary copy and trusting its "file_delayed_load" offsets later.
    namespace bio = boost::iostreams;
    bio::stream<bio::array_source> in(reinterpret_cast<const char *>(bytes.data()), bytes.size());
    openvdb::io::Stream stream(in, /*delayLoad=*/false);
    const openvdb::GridPtrVecPtr grids = stream.getGrids();
    const std::string wanted(name);
    if (grids) {
        for (const openvdb::GridBase::Ptr &g : *grids) {
            if (!wanted.empty() && g->getName() != wanted) continue;
            const bool ok = g->isType<FloatGrid>() && g->getGridClass() == openvdb::GRID_LEVEL_SET;
            if (!ok) {
                if (!wanted.empty())
                    throw openvdb::TypeError("grid '" + wanted + "' is not a float level set");
                continue;
            }
            FloatGrid::Ptr grid = openvdb::gridPtrCast<FloatGrid>(g);
            check_transform(*grid);
            return wrap(grid);
        }
    }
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
