// Bridge declarations of cpp/hybrid.cc (see src/ffi.rs). Never includes OpenVDB.
#pragma once

#include "levelset-grid/cpp/levelset_grid.h"

namespace levelset_grid {

struct Ijk;
struct Point3;
struct Tile;
struct Measure;
enum class GridAxis : uint8_t;

void export_leaves(const Grid &g, rust::Slice<Ijk> origins, rust::Slice<float> values);
size_t tile_count(const Grid &g);
void export_tiles(const Grid &g, rust::Slice<Tile> out);
Measure measure(const Grid &g);
std::unique_ptr<Grid> empty_like(const Grid &g);
void deposit_layers(Grid &partial, const Grid &part, const Grid &beads, const Grid &removed, const Grid &base,
                    GridAxis axis, double from, double to);
void deposit_bead(Grid &partial, const Grid &part, Grid &beads, const Grid &removed, const Grid &base,
                  GridAxis axis, double front, rust::Slice<const Point3> polyline, double width,
                  double height);

}  // namespace levelset_grid
