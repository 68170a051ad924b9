// Bridge declarations of cpp/section.cc (see src/ffi.rs): the voxel planes of cross-sections.
// Never includes OpenVDB.
#pragma once

#include "levelset-grid/cpp/levelset_grid.h"

namespace levelset_grid {

struct DenseTile;
struct ConstantTile;
struct PlaneWindow;
enum class GridAxis : uint8_t;

// The 8x8 blocks of a voxel plane (sparse). Rust reads them through slices; the vectors of
// shared structs live in the private implementation, where those structs are complete.
class SectionTiles {
public:
    struct Impl;
    explicit SectionTiles(std::unique_ptr<Impl> impl);
    ~SectionTiles();
    const Impl &impl() const { return *impl_; }

private:
    std::unique_ptr<Impl> impl_;
};

// A voxel plane copied densely over a window.
class DensePlane {
public:
    struct Impl;
    explicit DensePlane(std::unique_ptr<Impl> impl);
    ~DensePlane();
    const Impl &impl() const { return *impl_; }

private:
    std::unique_ptr<Impl> impl_;
};

// The blocks of voxel plane k normal to axis, or (t > 0) of (1-t)*plane k + t*plane k+1: the
// leaves the plane cuts (dense tiles, or constant where a leaf's slice has no active voxel),
// then constants for the regions next to them.
std::unique_ptr<SectionTiles> section_tiles(const Grid &g, GridAxis axis, int32_t k, double t);
rust::Slice<const DenseTile> dense_tiles(const SectionTiles &s);
rust::Slice<const ConstantTile> constant_tiles(const SectionTiles &s);

// The paper's route: plane k from a clipped one-voxel slab, copied densely over the slab's
// active bounding box (an empty window when the slab is empty); values u fastest.
std::unique_ptr<DensePlane> dense_plane_via_clip(const Grid &g, GridAxis axis, int32_t k);
PlaneWindow plane_window(const DensePlane &p);
rust::Slice<const float> plane_values(const DensePlane &p);

}  // namespace levelset_grid
