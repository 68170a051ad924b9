// A grid's iso surface as a triangle mesh (tools::volumeToMesh), wound counter-clockwise seen
// from outside (the library's mesh convention).
#include "levelset-grid/cpp/surface_mesh.h"

#include "levelset-grid/cpp/grid_impl.h"
#include "levelset-grid/src/ffi.rs.h"

#include <openvdb/tools/VolumeToMesh.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/parallel_reduce.h>

#include <cmath>
#include <string>
#include <vector>

namespace levelset_grid {

struct SurfaceMesh::Impl {
    std::vector<MeshPoint> points;
    std::vector<MeshTriangle> triangles;
};

SurfaceMesh::SurfaceMesh(std::unique_ptr<Impl> impl) : impl_(std::move(impl)) {}
SurfaceMesh::~SurfaceMesh() = default;

namespace {
// Non-finite values (a .vdb can hold them) would place points anywhere: counted over the
// leaves' buffers and every tile, in parallel.
size_t non_finite_values(const openvdb::FloatGrid &g) {
    std::vector<const openvdb::FloatTree::LeafNodeType *> leaves;
    leaves.reserve(g.tree().leafCount());
    for (auto it = g.tree().cbeginLeaf(); it; ++it) leaves.push_back(it.getLeaf());
    size_t n = tbb::parallel_reduce(
        tbb::blocked_range<size_t>(0, leaves.size()), size_t(0),
        [&](const tbb::blocked_range<size_t> &r, size_t acc) {
            for (size_t i = r.begin(); i < r.end(); ++i) {
                const float *v = leaves[i]->buffer().data();
                for (int k = 0; k < 512; ++k) acc += !std::isfinite(v[k]);
            }
            return acc;
        },
        [](size_t a, size_t b) { return a + b; });
    auto tiles = g.tree().cbeginValueAll();
    tiles.setMaxDepth(openvdb::FloatTree::ValueAllCIter::LEAF_DEPTH - 1);
    for (; tiles; ++tiles) n += !std::isfinite(*tiles);
    return n;
}
}  // namespace

std::unique_ptr<SurfaceMesh> surface_mesh(const Grid &g, double isovalue, double adaptivity) {
    const openvdb::FloatGrid &grid = G(g);
    require(std::isfinite(isovalue) && adaptivity >= 0 && adaptivity <= 1, "mesh settings");
    if (const size_t bad = non_finite_values(grid))
        throw openvdb::ValueError("the grid holds " + std::to_string(bad) +
                                  " non-finite values (NaN or infinity); it cannot be meshed");
    std::vector<openvdb::Vec3s> points;
    std::vector<openvdb::Vec3I> tris;
    std::vector<openvdb::Vec4I> quads;
    // Every grid of the shim has the level-set class, which sets volumeToMesh's orientation.
    openvdb::tools::volumeToMesh(grid, points, tris, quads, isovalue, adaptivity);

    auto impl = std::make_unique<SurfaceMesh::Impl>();
    impl->points.resize(points.size());
    tbb::parallel_for(size_t(0), points.size(), [&](size_t i) {
        impl->points[i] = MeshPoint{points[i][0], points[i][1], points[i][2]};
    });
    // volumeToMesh winds a level set's polygons clockwise seen from outside (a sphere's mesh
    // has a negative signed volume): reversed here.
    // A quad is cut along its shorter diagonal (the better-shaped pair of triangles); both
    // halves keep the quad's winding. Triangles with a repeated corner (adaptive meshing
    // merges points) are dropped in Rust, with those that welding collapses.
    auto &out = impl->triangles;
    out.reserve(tris.size() + 2 * quads.size());
    auto add = [&](uint32_t a, uint32_t b, uint32_t c) { out.push_back(MeshTriangle{{a, c, b}}); };
    for (const auto &t : tris) add(t[0], t[1], t[2]);
    for (const auto &q : quads) {
        const float d02 = (points[q[0]] - points[q[2]]).lengthSqr();
        const float d13 = (points[q[1]] - points[q[3]]).lengthSqr();
        if (d02 <= d13) {
            add(q[0], q[1], q[2]);
            add(q[0], q[2], q[3]);
        } else {
            add(q[0], q[1], q[3]);
            add(q[1], q[2], q[3]);
        }
    }
    return std::make_unique<SurfaceMesh>(std::move(impl));
}

rust::Slice<const MeshPoint> mesh_points(const SurfaceMesh &m) {
    return {m.impl().points.data(), m.impl().points.size()};
}

rust::Slice<const MeshTriangle> mesh_triangles(const SurfaceMesh &m) {
    return {m.impl().triangles.data(), m.impl().triangles.size()};
}

}  // namespace levelset_grid
