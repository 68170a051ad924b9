// What the shim's translation units share about a Grid beyond the bridge header: its OpenVDB
// grid, how a new one is wrapped, and the checks every entry point makes. Includes OpenVDB, so
// only the shim's .cc files include it (never the bridge headers).
#pragma once

#include "levelset-grid/cpp/levelset_grid.h"

#include <openvdb/openvdb.h>

#include <memory>
#include <vector>

namespace levelset_grid {

using openvdb::Coord;
using openvdb::FloatGrid;
using openvdb::FloatTree;
using openvdb::Vec3d;
using openvdb::Vec3s;
using LeafT = FloatTree::LeafNodeType;
// An accessor that does not register itself with the tree (registration takes a lock on
// creation and destruction): grids are never modified while they are read, so there is nothing
// to be notified of.
using ReadAccessor = openvdb::tree::ValueAccessor<const FloatTree, /*IsSafe=*/false>;

class LeafIndex;
struct DenseLeaves;

struct Grid::Impl {
    // The constructor, destructor and caches are defined with the point queries that build
    // them (query.cc).
    explicit Impl(FloatGrid::Ptr g);
    ~Impl();
    FloatGrid::Ptr grid;

    // What the queries build from the tree on first use, thread-safe (std::call_once). A grid
    // modified in place gets a fresh set (reset_caches): the Pin<&mut Grid> that modification
    // needs guarantees that no reader holds them.
    struct Caches;
    std::unique_ptr<Caches> caches;
    void reset_caches();

    // The leaves in the tree's order.
    const std::vector<const LeafT *> &leaf_array() const;
    // The leaves' values by origin.
    const LeafIndex &leaf_index() const;
    // The dense region table of the AVX-512 kernels; null where the grid is too sparse for it.
    const DenseLeaves *dense_leaves() const;
};

// openvdb::initialize(), once per process, before any grid I/O.
void ensure_init();
// Hands a new OpenVDB grid to Rust (grid class level set, a default name).
std::unique_ptr<Grid> wrap(openvdb::FloatGrid::Ptr g);
const openvdb::FloatGrid &G(const Grid &g);
// The grid, for modification in place: drops every cache built from its tree.
openvdb::FloatGrid &modify(Grid &g);
// The Rust wrappers size every slice; these checks keep a wrong size an error, never UB.
void require(bool ok, const char *what);
// Voxel (i,j,k) centred at (i,j,k)*h: an axis-aligned uniform scale without offset.
void check_transform(const openvdb::FloatGrid &g);
void check_same_transform(const openvdb::FloatGrid &a, const openvdb::FloatGrid &b);

// The two in-plane axes of a plane normal to axis a, in cyclic order.
inline int axis_u(int a) { return (a + 1) % 3; }
inline int axis_v(int a) { return (a + 2) % 3; }

}  // namespace levelset_grid
