// Bridge declarations of cpp/removal.cc (see src/ffi.rs). Never includes OpenVDB.
#pragma once

#include "levelset-grid/cpp/levelset_grid.h"

namespace levelset_grid {

struct BodyPart;
struct SweptMove;
struct Removal;

Removal remove_swept(Grid &g, rust::Slice<const BodyPart> body,
                     rust::Slice<const SweptMove> moves);

}  // namespace levelset_grid
