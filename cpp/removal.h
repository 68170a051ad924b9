// Bridge declarations of cpp/removal.cc (see src/ffi.rs). Never includes OpenVDB.
#pragma once

#include "levelset-grid/cpp/levelset_grid.h"

namespace levelset_grid {

struct BodyPart;
struct SweptMove;
struct Removal;
struct Point3;
struct Clip;
enum class SweepOp : uint8_t;

Removal sweep_tool(Grid &g, rust::Slice<const BodyPart> body, rust::Slice<const SweptMove> moves,
                   SweepOp op, Clip clip);
void particle_difference(Grid &g, double radius, rust::Slice<const Point3> centres);

}  // namespace levelset_grid
