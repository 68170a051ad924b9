// The gradient stencil of index_gradients and the trilinear sample of box_sample
// (levelset_grid.cc), eight points per step: one lane per point, the stencil's voxels read by
// gathers through the dense leaf table. The scalar kernels spend most of their instructions
// finding leaves and addressing voxels point by point; here that is a few vector operations
// per chunk. The arithmetic is the scalar kernels', in the same order, and this file is built
// without contraction into FMA, so the results are the same bit for bit.
#include "levelset-grid/cpp/stencil_avx512.h"

// GCC only: the kernels, lambdas included, are compiled for AVX-512 by `#pragma GCC target`.
// With another compiler, or off x86-64, has_avx512() is false and the scalar kernels run.
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__)

#include <immintrin.h>
#include <type_traits>

// GCC 12 warns inside its own headers about the deliberately undefined source operand
// (_mm512_undefined_*) of every unmasked gather and conversion.
#pragma GCC diagnostic ignored "-Wmaybe-uninitialized"

namespace levelset_grid {

bool has_avx512() {
    return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512vl");
}

namespace {

#pragma GCC push_options
#pragma GCC target("avx512f,avx512vl")

// Per lane, the entry address of the block's leaf at side (a, b, d), minus the byte offset of
// that side in the frame of lo's leaf (as BlockAddresses in the scalar kernel), plus lo's own
// offset in it: voxel lo + (i, j, k) is then at q[a][b][d] + 4 (64i + 8j + k) for the side it
// falls in, the constant being the gather's displacement.
struct Corners {
    __m512i q[2][2][2];
    __mmask8 x[4], y[4], z[4];  // lanes where lo + i reaches the next leaf along x, y, z
};

// The eight lanes' values of voxel lo + (i, j, k).
template <int I, int J, int K>
__attribute__((always_inline)) inline __m256 voxel(const Corners &c) {
    constexpr long long offset = 4 * (64 * I + 8 * J + K);
    const auto side_z = [&](int a, int b) __attribute__((always_inline)) {
        return K == 0 ? c.q[a][b][0] : _mm512_mask_blend_epi64(c.z[K], c.q[a][b][0], c.q[a][b][1]);
    };
    const auto side_y = [&](int a) __attribute__((always_inline)) {
        return J == 0 ? side_z(a, 0) : _mm512_mask_blend_epi64(c.y[J], side_z(a, 0), side_z(a, 1));
    };
    const __m512i q = I == 0 ? side_y(0) : _mm512_mask_blend_epi64(c.x[I], side_y(0), side_y(1));
    return _mm512_i64gather_ps(q, reinterpret_cast<const void *>(offset), 1);
}

// The eight points of a chunk located: the block of voxels from their cell minus Shift (the
// gradient's 4^3 block starts one voxel below the cell, the sample's 2^3 block at it) and
// their fractions within the cell, p - cell. False unless every lane is in the index range
// and its block in the table: then the chunk goes to the scalar kernel.
template <int Shift>
__attribute__((always_inline)) inline bool locate(const DenseLeaves &t, const double *in,
                                                  __m512d scale, Corners &c, __m512d (&w)[3]) {
    const __m256i stride3 = _mm256_setr_epi32(0, 3, 6, 9, 12, 15, 18, 21);
    const __m512d limit = _mm512_set1_pd(double(1 << 30));  // in_index_range
    __m512d p[3];
    __m256i lo[3];
    __mmask8 ok = 0xff;
    for (int a = 0; a < 3; ++a) {
        p[a] = _mm512_mul_pd(_mm512_i32gather_pd(stride3, in + a, 8), scale);
        ok &= _mm512_cmp_pd_mask(_mm512_abs_pd(p[a]), limit, _CMP_LT_OQ);
    }
    if (ok != 0xff) return false;
    __m256i leaf[3];
    for (int a = 0; a < 3; ++a) {
        const __m256i cell =
            _mm512_cvt_roundpd_epi32(p[a], _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC);
        w[a] = _mm512_sub_pd(p[a], _mm512_cvtepi32_pd(cell));
        lo[a] = _mm256_sub_epi32(cell, _mm256_set1_epi32(Shift));
        // Table coordinates of lo's leaf; the block reaches at most the next one.
        leaf[a] = _mm256_sub_epi32(_mm256_srai_epi32(lo[a], 3), _mm256_set1_epi32(t.min[a]));
        ok &= _mm256_cmple_epu32_mask(leaf[a], _mm256_set1_epi32(t.size[a] - 2));
    }
    if (ok != 0xff) return false;

    __m256i l[3];
    for (int a = 0; a < 3; ++a) {
        l[a] = _mm256_and_si256(lo[a], _mm256_set1_epi32(7));
        for (int i = 1; i < 4; ++i) {
            const __mmask8 m = _mm256_cmpge_epi32_mask(l[a], _mm256_set1_epi32(8 - i));
            (a == 0 ? c.x : a == 1 ? c.y : c.z)[i] = m;
        }
    }
    const __m512i base = _mm512_cvtepi32_epi64(_mm256_slli_epi32(
        _mm256_add_epi32(_mm256_add_epi32(_mm256_slli_epi32(l[0], 6), _mm256_slli_epi32(l[1], 3)),
                         l[2]),
        2));
    const int sy = t.size[2], sx = t.size[1] * t.size[2];
    const __m256i entry = _mm256_add_epi32(
        _mm256_mullo_epi32(
            _mm256_add_epi32(_mm256_mullo_epi32(leaf[0], _mm256_set1_epi32(t.size[1])), leaf[1]),
            _mm256_set1_epi32(t.size[2])),
        leaf[2]);
    for (int a = 0; a < 2; ++a)
        for (int b = 0; b < 2; ++b)
            for (int d = 0; d < 2; ++d) {
                const __m256i e = _mm256_add_epi32(entry, _mm256_set1_epi32(a * sx + b * sy + d));
                c.q[a][b][d] =
                    _mm512_add_epi64(_mm512_i32gather_epi64(e, t.entries, 8),
                                     _mm512_sub_epi64(base, _mm512_set1_epi64(
                                                                4 * (512 * a + 64 * b + 8 * d))));
            }
    return true;
}

// The gradient kernel's differences for one chunk, x, y, z of the eight lanes in grad.
__attribute__((always_inline)) inline bool gradient_chunk(const DenseLeaves &t, const double *in,
                                                          __m512d scale, float *grad) {
    Corners c;
    __m512d w[3];
    if (!locate<1>(t, in, scale, c, w)) return false;
    const __m256 f[3] = {_mm512_cvtpd_ps(w[0]), _mm512_cvtpd_ps(w[1]), _mm512_cvtpd_ps(w[2])};

    // The 32 voxels, each gathered once: V[i][j][k] = voxel lo + (i, j, k), lane k of the
    // scalar kernel's row R[i][j]. (Written as calls in the expressions, gathers were repeated:
    // the compiler does not merge memory reads.)
    __m256 V[4][4][4];
    const auto row = [&](auto i, auto j, auto k0, auto k1) __attribute__((always_inline)) {
        constexpr int I = decltype(i)::value, J = decltype(j)::value;
        constexpr int K0 = decltype(k0)::value, K1 = decltype(k1)::value;
        V[I][J][K0] = voxel<I, J, K0>(c);
        V[I][J][K1] = voxel<I, J, K1>(c);
    };
    using C0 = std::integral_constant<int, 0>;
    using C1 = std::integral_constant<int, 1>;
    using C2 = std::integral_constant<int, 2>;
    using C3 = std::integral_constant<int, 3>;
    row(C0(), C1(), C1(), C2()), row(C0(), C2(), C1(), C2());
    row(C3(), C1(), C1(), C2()), row(C3(), C2(), C1(), C2());
    row(C1(), C0(), C1(), C2()), row(C2(), C0(), C1(), C2());
    row(C1(), C3(), C1(), C2()), row(C2(), C3(), C1(), C2());
    row(C1(), C1(), C0(), C3()), row(C1(), C1(), C1(), C2());
    row(C1(), C2(), C0(), C3()), row(C1(), C2(), C1(), C2());
    row(C2(), C1(), C0(), C3()), row(C2(), C1(), C1(), C2());
    row(C2(), C2(), C0(), C3()), row(C2(), C2(), C1(), C2());

    const __m256 one = _mm256_set1_ps(1.0f);
    const __m256 fx = f[0], fy = f[1], fz = f[2];
    const __m256 gx = _mm256_sub_ps(one, fx), gy = _mm256_sub_ps(one, fy),
                 gz = _mm256_sub_ps(one, fz);
    const auto mul = _mm256_mul_ps;
    const auto add = _mm256_add_ps;
    const auto sub = _mm256_sub_ps;
    // The scalar kernel's expressions, in its order.
    __m256 X[3], Y[3], S[4];
    for (int k = 1; k < 3; ++k) {
        X[k] = add(mul(gy, add(mul(gx, sub(V[2][1][k], V[0][1][k])),
                               mul(fx, sub(V[3][1][k], V[1][1][k])))),
                   mul(fy, add(mul(gx, sub(V[2][2][k], V[0][2][k])),
                               mul(fx, sub(V[3][2][k], V[1][2][k])))));
        Y[k] = add(mul(gx, add(mul(gy, sub(V[1][2][k], V[1][0][k])),
                               mul(fy, sub(V[1][3][k], V[1][1][k])))),
                   mul(fx, add(mul(gy, sub(V[2][2][k], V[2][0][k])),
                               mul(fy, sub(V[2][3][k], V[2][1][k])))));
    }
    for (int k = 0; k < 4; ++k)
        S[k] = add(mul(gx, add(mul(gy, V[1][1][k]), mul(fy, V[1][2][k]))),
                   mul(fx, add(mul(gy, V[2][1][k]), mul(fy, V[2][2][k]))));
    _mm256_storeu_ps(grad, add(mul(gz, X[1]), mul(fz, X[2])));
    _mm256_storeu_ps(grad + 8, add(mul(gz, Y[1]), mul(fz, Y[2])));
    _mm256_storeu_ps(grad + 16, add(mul(gz, sub(S[2], S[0])), mul(fz, sub(S[3], S[1]))));
    return true;
}

// BoxSampler's lerp: a + float((b - a) * weight), the product in double.
__attribute__((always_inline)) inline __m256 lerp(__m256 a, __m256 b, __m512d weight) {
    const __m512d step = _mm512_mul_pd(_mm512_cvtps_pd(_mm256_sub_ps(b, a)), weight);
    return _mm256_add_ps(a, _mm512_cvtpd_ps(step));
}

// BoxSampler::trilinearInterpolation of one chunk, as box_sample computes it: z, then y, then x.
__attribute__((always_inline)) inline bool sample_chunk(const DenseLeaves &t, const double *in,
                                                        __m512d scale, double *out) {
    Corners c;
    __m512d w[3];
    if (!locate<0>(t, in, scale, c, w)) return false;
    const __m256 x0 = lerp(lerp(voxel<0, 0, 0>(c), voxel<0, 0, 1>(c), w[2]),
                           lerp(voxel<0, 1, 0>(c), voxel<0, 1, 1>(c), w[2]), w[1]);
    const __m256 x1 = lerp(lerp(voxel<1, 0, 0>(c), voxel<1, 0, 1>(c), w[2]),
                           lerp(voxel<1, 1, 0>(c), voxel<1, 1, 1>(c), w[2]), w[1]);
    _mm512_storeu_pd(out, _mm512_cvtps_pd(lerp(x0, x1, w[0])));
    return true;
}

#pragma GCC pop_options

}  // namespace

__attribute__((target("avx512f,avx512vl"))) void gradients_avx512(const DenseLeaves &table,
                                                                   const double *xyz, size_t count,
                                                                   double inv_h, float *grad,
                                                                   uint8_t *done) {
    const __m512d scale = _mm512_set1_pd(inv_h);
    for (size_t n = 0; n + 8 <= count; n += 8) {
        float g[24];  // x, y, z of the eight lanes
        const bool ok = gradient_chunk(table, xyz + 3 * n, scale, g);
        done[n / 8] = ok;
        if (!ok) continue;
        for (int lane = 0; lane < 8; ++lane)
            for (int a = 0; a < 3; ++a) grad[3 * (n + lane) + a] = g[8 * a + lane];
    }
}

__attribute__((target("avx512f,avx512vl"))) void samples_avx512(const DenseLeaves &table,
                                                                 const double *xyz, size_t count,
                                                                 double inv_h, double *out,
                                                                 uint8_t *done) {
    const __m512d scale = _mm512_set1_pd(inv_h);
    for (size_t n = 0; n + 8 <= count; n += 8)
        done[n / 8] = sample_chunk(table, xyz + 3 * n, scale, out + n);
}

}  // namespace levelset_grid

#else

namespace levelset_grid {
bool has_avx512() { return false; }
void gradients_avx512(const DenseLeaves &, const double *, size_t, double, float *, uint8_t *) {}
void samples_avx512(const DenseLeaves &, const double *, size_t, double, double *, uint8_t *) {}
}  // namespace levelset_grid

#endif
