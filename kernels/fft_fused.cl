/* lfcl fused column FFT: every radix stage of a length-N transform in one kernel.
 *
 * A work-group loads a tile of TC neighbouring columns x N rows (both planes of the planar
 * complex data) into local memory, runs all Stockham stages between two local tiles with a
 * barrier after each, and writes the tile back, optionally transposed ((batch, N, C) ->
 * (batch, C, N)) so that the next axis is again a column transform.  One read and one
 * write of global memory per axis, instead of one per stage plus a transpose.
 *
 * The host prepends the specialisation (lfcl/fft.py, FusedAxisFFT):
 *   N, TC, G, NG      length, columns per work-group, work-items per column (the largest
 *                     butterfly count N / R over the stages), NG = N / G loads per item
 *   STAGES(S)         STAGE(R, NS, TWOFF, SRC, DST, S) for each stage; FINAL: result tile
 *   LM, SM            load / store fusion (PLAIN, THRESHOLD, FILTER / PLAIN, FILTER, ACCUMULATE)
 *   TRANSPOSE_OUT     0 or 1
 * plus -D REAL=float|double.  As in fft.cl: scalars only, no private arrays, no loops in a
 * work-item, so PoCL vectorises across work-items.
 */

#include "fft_common.cl"

#define SLOAD(t, SRC, unused)                                                                    \
    real_t v##t##r = SRC##r[(j + t * (N / R_)) * TC + lc];                                       \
    real_t v##t##i = SRC##i[(j + t * (N / R_)) * TC + lc];
#define STWID(t, S, unused)                                                                      \
    if (t > 0) {                                                                                 \
        const int w = TWOFF_ + (t - 1) * NS_ + k;                                                \
        CMUL_INPLACE(v##t##r, v##t##i, tw[w], -(S) * tw[N + w]);                                 \
    }
#define SSTORE(t, DST, unused)                                                                   \
    DST##r[(idx + t * NS_) * TC + lc] = v##t##r;                                                 \
    DST##i[(idx + t * NS_) * TC + lc] = v##t##i;

#define STAGE(R, NS, TWOFF, SRC, DST, S)                                                         \
    if (ly < N / R) {                                                                            \
        enum { R_ = R, NS_ = NS, TWOFF_ = TWOFF };                                               \
        const int j = ly;                                                                        \
        const int k = j % NS;                                                                    \
        REP##R(SLOAD, SRC, 0)                                                                    \
        if (NS > 1) {                                                                            \
            REP##R(STWID, S, 0)                                                                  \
        }                                                                                        \
        BF##R((real_t)S);                                                                        \
        const int idx = (j / NS) * NS * R + k;                                                   \
        REP##R(SSTORE, DST, 0)                                                                   \
    }                                                                                            \
    barrier(CLK_LOCAL_MEM_FENCE);

/* global load u of this work-item: row n = ly + u G of column c */
#define GLOAD(u, unused1, unused2)                                                               \
    {                                                                                            \
        const int n = ly + u * G;                                                                \
        real_t re = 0, im = 0;                                                                   \
        const size_t e = (size_t)n * C + c;                                                      \
        if (c < C) {                                                                             \
            re = in[base + e];                                                                   \
            im = in[base + plane + e];                                                           \
        }                                                                                        \
        CAT(FLOAD_, LM)(re, im, e);                                                                   \
        bufAr[n * TC + lc] = re;                                                                 \
        bufAi[n * TC + lc] = im;                                                                 \
    }
#define FLOAD_PLAIN LOAD_PLAIN
#define FLOAD_THRESHOLD LOAD_THRESHOLD
#define FLOAD_FILTER(re, im, e)                                                                  \
    if (c < C) LOAD_FILTER(re, im, e) /* padding columns of the last tile have no filter */

/* global store u: the output element (row, col) = (n, c) or, transposed, (c, n) */
#if TRANSPOSE_OUT
#define GSTORE(u, unused1, unused2)                                                              \
    {                                                                                            \
        const int t = ly * TC + lc + u * TC * G;                                                 \
        const int l2 = t / N, n = t - l2 * N;                                                    \
        if (c0 + l2 < C) {                                                                       \
            const size_t e = (size_t)(c0 + l2) * N + n;                                          \
            CAT(STORE_, SM)(CAT(FINAL, r)[n * TC + l2], CAT(FINAL, i)[n * TC + l2], e);              \
        }                                                                                        \
    }
#else
#define GSTORE(u, unused1, unused2)                                                              \
    {                                                                                            \
        const int n = ly + u * G;                                                                \
        if (c < C) {                                                                             \
            const size_t e = (size_t)n * C + c;                                                  \
            CAT(STORE_, SM)(CAT(FINAL, r)[n * TC + lc], CAT(FINAL, i)[n * TC + lc], e);              \
        }                                                                                        \
    }
#endif
#define FUSED_KERNEL(NAME, S)                                                                    \
    __kernel __attribute__((reqd_work_group_size(TC, G, 1))) void NAME(                          \
        __global const real_t *restrict in, __global real_t *restrict out,                       \
        __global const real_t *restrict tw, const int C, const real_t tau,                       \
        __global const real_t *restrict lfilt, const long lfoff,                                 \
        __global const real_t *restrict sfilt, const long sfoff)                                 \
    {                                                                                            \
        __local real_t bufAr[N * TC], bufAi[N * TC];                                             \
        __local real_t bufBr[N * TC], bufBi[N * TC];                                             \
        const int lc = get_local_id(0), ly = get_local_id(1);                                   \
        const int c0 = get_group_id(0) * TC;                                                     \
        const int c = c0 + lc;                                                                   \
        const size_t plane = (size_t)N * (size_t)C;                                              \
        const size_t base = (size_t)get_global_id(2) * 2 * plane;                                \
        CAT(REP, NG)(GLOAD, 0, 0)                                                                \
        barrier(CLK_LOCAL_MEM_FENCE);                                                            \
        STAGES(S)                                                                                \
        CAT(REP, NG)(GSTORE, 0, 0)                                                               \
    }

FUSED_KERNEL(fused_fwd, -1)
FUSED_KERNEL(fused_inv, 1)
