// The point kernels (gradient stencil, trilinear sample) eight points at a time with AVX-512,
// chosen at run time where the CPU has it. A translation unit of its own, compiled for AVX-512
// and without OpenVDB: it sees a grid only as the dense table of its leaves below.
#pragma once

#include <cstddef>
#include <cstdint>

namespace levelset_grid {

// The 8^3 voxel regions of a grid's bounding box (one leaf of margin each side) as one dense
// array: entry (x, y, z), z fastest, is the region whose origin is 8 (min + (x, y, z)), and
// holds the address of its 512 values, voxel (i, j, k) at 64i + 8j + k: a leaf's buffer, or a
// buffer of 512 copies of the constant value of a region without a leaf.
struct DenseLeaves {
    int32_t min[3];
    int32_t size[3];
    const uintptr_t *entries;
};

// Whether this CPU runs the kernels below (AVX-512 F and VL).
bool has_avx512();

// For the `count` points at xyz (x, y, z world coordinates each), scaled by inv_h into index
// space, in chunks of eight (count a multiple of 8): the index-space central differences
// (twice the gradient per voxel) as the scalar kernel computes them, bit for bit, in grad
// (three per point). done[c] says whether chunk c was computed; it is not where any of its
// points is off the index range, non-finite, or reaches outside the table.
void gradients_avx512(const DenseLeaves &table, const double *xyz, size_t count, double inv_h,
                      float *grad, uint8_t *done);

// For the `count` points at xyz (count a multiple of 8), in chunks of eight: trilinear samples
// as box_sample computes them (OpenVDB's BoxSampler), bit for bit, in out (one per point);
// done[c] as above.
void samples_avx512(const DenseLeaves &table, const double *xyz, size_t count, double inv_h,
                    double *out, uint8_t *done);

}  // namespace levelset_grid
