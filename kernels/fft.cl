/* lfcl FFT kernels: batched mixed-radix (2, 3, 4, 5, 8, 12, 15) Stockham passes along the row axis
 * of planar complex arrays, transposes (a local-memory tile, and plain 32 x 32 blocks for CPUs),
 * and the conversions used by the public API.
 *
 * Layout: "planar" complex data of shape (batch, N, C) hold, for each batch element, the
 * real plane (N, C) followed by the imaginary plane (N, C).  A batch of real EPIs (2P, H, W)
 * is therefore, without any copy, P planar complex arrays (EPI 2p = real part, EPI 2p + 1
 * = imaginary part): one complex transform does two real ones, and since every filter of
 * the frame is real and even in frequency, filtering the pair is filtering each EPI.
 *
 * Design for CPUs (PoCL vectorises across the work-items of a work-group) and GPUs alike:
 * work-item (c, j, b) does butterfly j of column c of transform b, so neighbouring
 * work-items load and store neighbouring, contiguous floats of both planes and share the
 * twiddle (a broadcast from a table computed in float64 on the host).  The axis that is
 * contiguous in memory goes through the transpose kernel.
 *
 * Fusion: a pass can hard-threshold (lmode 1) or multiply by a real filter plane (lmode 2)
 * what it loads, and store (smode 0), or accumulate acc += v * filt (smode 1), or store
 * v * filt (smode 2).  Filters are real planes (N, C) in the layout of the data.
 *
 * Specialised with -D REAL=float|double.
 */

#include "fft_common.cl"

#ifndef TILE
#define TILE 16
#endif

/* The load and store fusions are compile-time (LM, SM): uniform run-time branches around
 * the loads and stores keep LLVM from vectorising across work-items. */
#define STOCKHAM(NAME, R, SIGN, LM, SM)                                                          \
    __kernel void NAME(__global const real_t *restrict in, __global real_t *restrict out,        \
                       __global const real_t *restrict tw, const int N, const int Ns,           \
                       const int twoff, const real_t tau, __global const real_t *restrict lfilt, \
                       const long lfoff, __global const real_t *restrict sfilt, const long sfoff) \
    {                                                                                            \
        const int c = get_global_id(0);                                                          \
        const int C = get_global_size(0);                                                        \
        const int j = get_global_id(1);                                                          \
        const size_t plane = (size_t)N * (size_t)C;                                              \
        const size_t base = (size_t)get_global_id(2) * 2 * plane;                                \
        const int stride = N / R;                                                                \
        const int k = j % Ns;                                                                    \
        REP##R(LOAD_ONE, LM, 0)                                                                  \
        if (Ns > 1) {                                                                            \
            REP##R(TWIDDLE_ONE, SIGN, 0)                                                         \
        }                                                                                        \
        BF##R((real_t)SIGN);                                                                     \
        const int idx = (j / Ns) * Ns * R + k;                                                   \
        REP##R(STORE_ONE, SM, 0)                                                                 \
    }

#define LOAD_ONE(t, LM, unused)                                                                  \
    real_t v##t##r, v##t##i;                                                                     \
    {                                                                                            \
        const size_t e = (size_t)(j + t * stride) * C + c;                                       \
        v##t##r = in[base + e];                                                                  \
        v##t##i = in[base + plane + e];                                                          \
        LOAD_##LM(v##t##r, v##t##i, e);                                                          \
    }
#define TWIDDLE_ONE(t, SIGN, unused)                                                             \
    if (t > 0) {                                                                                 \
        const int w = twoff + (t - 1) * Ns + k;                                                  \
        CMUL_INPLACE(v##t##r, v##t##i, tw[2 * w], -(SIGN) * tw[2 * w + 1]);                      \
    }
#define STORE_ONE(t, SM, unused)                                                                 \
    {                                                                                            \
        const size_t e = (size_t)(idx + t * Ns) * C + c;                                         \
        STORE_##SM(v##t##r, v##t##i, e);                                                         \
    }

#define STOCKHAM_MODES(R, DIR, SIGN)                                                             \
    STOCKHAM(fft_r##R##_##DIR##_PLAIN_PLAIN, R, SIGN, PLAIN, PLAIN)                          \
    STOCKHAM(fft_r##R##_##DIR##_THRESHOLD_PLAIN, R, SIGN, THRESHOLD, PLAIN)                  \
    STOCKHAM(fft_r##R##_##DIR##_FILTER_PLAIN, R, SIGN, FILTER, PLAIN)                        \
    STOCKHAM(fft_r##R##_##DIR##_PLAIN_FILTER, R, SIGN, PLAIN, FILTER)                        \
    STOCKHAM(fft_r##R##_##DIR##_PLAIN_ACCUMULATE, R, SIGN, PLAIN, ACCUMULATE)                \
    STOCKHAM(fft_r##R##_##DIR##_THRESHOLD_FILTER, R, SIGN, THRESHOLD, FILTER)                \
    STOCKHAM(fft_r##R##_##DIR##_THRESHOLD_ACCUMULATE, R, SIGN, THRESHOLD, ACCUMULATE)        \
    STOCKHAM(fft_r##R##_##DIR##_FILTER_FILTER, R, SIGN, FILTER, FILTER)                      \
    STOCKHAM(fft_r##R##_##DIR##_FILTER_ACCUMULATE, R, SIGN, FILTER, ACCUMULATE)

STOCKHAM_MODES(1, fwd, -1)
STOCKHAM_MODES(1, inv, 1)
STOCKHAM_MODES(2, fwd, -1)
STOCKHAM_MODES(2, inv, 1)
STOCKHAM_MODES(3, fwd, -1)
STOCKHAM_MODES(3, inv, 1)
STOCKHAM_MODES(4, fwd, -1)
STOCKHAM_MODES(4, inv, 1)
STOCKHAM_MODES(5, fwd, -1)
STOCKHAM_MODES(5, inv, 1)
STOCKHAM_MODES(8, fwd, -1)
STOCKHAM_MODES(8, inv, 1)
STOCKHAM_MODES(12, fwd, -1)
STOCKHAM_MODES(12, inv, 1)
STOCKHAM_MODES(15, fwd, -1)
STOCKHAM_MODES(15, inv, 1)

/* Real planes (planes, R, C) -> (planes, C, R) through a TILE x (TILE + 1) local tile. */
__kernel void transpose(__global const real_t *restrict in, __global real_t *restrict out, const int R,
                        const int C)
{
    __local real_t tile[TILE][TILE + 1];
    const size_t base = (size_t)get_global_id(2) * (size_t)R * (size_t)C;
    const int lx = get_local_id(0), ly = get_local_id(1);
    const int c0 = get_group_id(0) * TILE, r0 = get_group_id(1) * TILE;
    int c = c0 + lx, r = r0 + ly;
    if (c < C && r < R) tile[ly][lx] = in[base + (size_t)r * C + c];
    barrier(CLK_LOCAL_MEM_FENCE);
    c = c0 + ly;
    r = r0 + lx;
    if (c < C && r < R) out[base + (size_t)c * R + r] = tile[lx][ly];
}

/* The same without local memory, for CPUs: work-item (r, c) copies one element, so a
 * work-group of 32 x 32 reads and writes a 32 x 32 block that stays in cache.  On PoCL this
 * runs 1.5-3x faster than the tiled kernel (whose barrier splits it into two work-item loops). */
__kernel void transpose_block(__global const real_t *restrict in, __global real_t *restrict out, const int R,
                              const int C)
{
    const size_t base = (size_t)get_global_id(2) * (size_t)R * (size_t)C;
    const int r = get_global_id(0), c = get_global_id(1);
    if (r < R && c < C) out[base + (size_t)c * R + r] = in[base + (size_t)r * C + c];
}

/* Interleaved complex (batch, H, W) <-> planar (batch, 2, H, W). */
__kernel void deinterleave(__global const real_t *restrict in, __global real_t *restrict out)
{
    const int c = get_global_id(0), W = get_global_size(0);
    const int r = get_global_id(1), H = get_global_size(1);
    const size_t b = get_global_id(2);
    const size_t i = (size_t)r * W + c, plane = (size_t)H * W;
    out[b * 2 * plane + i] = in[2 * (b * plane + i)];
    out[b * 2 * plane + plane + i] = in[2 * (b * plane + i) + 1];
}

__kernel void interleave(__global const real_t *restrict in, __global real_t *restrict out, const real_t scale)
{
    const int c = get_global_id(0), W = get_global_size(0);
    const int r = get_global_id(1), H = get_global_size(1);
    const size_t b = get_global_id(2);
    const size_t i = (size_t)r * W + c, plane = (size_t)H * W;
    out[2 * (b * plane + i)] = in[b * 2 * plane + i] * scale;
    out[2 * (b * plane + i) + 1] = in[b * 2 * plane + plane + i] * scale;
}

/* Spectrum of a real pair -> the two half spectra.  Z: planar (P, 2, W, H), transposed
 * (row = frequency along x).  X: interleaved (2P, H, W / 2 + 1) in numpy's layout:
 * X_2p = (Z + conj Z(-)) / 2, X_2p+1 = (Z - conj Z(-)) / (2 i). */
__kernel void pair_split(__global const real_t *restrict Z, __global real_t *restrict X, const int H,
                         const int W)
{
    const int kx = get_global_id(0); /* 0 .. W/2 */
    const int q = get_global_id(1);  /* 0 .. H-1 */
    const size_t p = get_global_id(2);
    const int wr = W / 2 + 1;
    const size_t plane = (size_t)W * H, zb = p * 2 * plane;
    const size_t e1 = (size_t)kx * H + q, e2 = (size_t)((W - kx) % W) * H + (H - q) % H;
    const real_t ar = Z[zb + e1], ai = Z[zb + plane + e1];
    const real_t br = Z[zb + e2], bi = -Z[zb + plane + e2];
    const size_t oa = 2 * ((2 * p) * (size_t)H * wr + (size_t)q * wr + kx);
    const size_t ob = 2 * ((2 * p + 1) * (size_t)H * wr + (size_t)q * wr + kx);
    X[oa] = (real_t)0.5 * (ar + br);
    X[oa + 1] = (real_t)0.5 * (ai + bi);
    X[ob] = (real_t)0.5 * (ai - bi);
    X[ob + 1] = (real_t)-0.5 * (ar - br);
}

/* The inverse: two half spectra (2P, H, W / 2 + 1) interleaved -> Z = X_a + i X_b, planar
 * (P, 2, W, H) transposed, completed by Hermitian symmetry. */
__kernel void pair_join(__global const real_t *restrict X, __global real_t *restrict Z, const int H,
                        const int W)
{
    const int kx = get_global_id(0); /* 0 .. W-1 */
    const int q = get_global_id(1);
    const size_t p = get_global_id(2);
    const int wr = W / 2 + 1;
    const size_t plane = (size_t)W * H, zb = p * 2 * plane;
    int sx = kx, sq = q;
    real_t sign = 1;
    if (kx >= wr) { /* X(q, kx) = conj X(-q, W - kx) */
        sx = W - kx;
        sq = (H - q) % H;
        sign = -1;
    }
    const size_t ia = 2 * ((2 * p) * (size_t)H * wr + (size_t)sq * wr + sx);
    const size_t ib = 2 * ((2 * p + 1) * (size_t)H * wr + (size_t)sq * wr + sx);
    const real_t ar = X[ia], ai = sign * X[ia + 1], br = X[ib], bi = sign * X[ib + 1];
    const size_t o = (size_t)kx * H + q;
    Z[zb + o] = ar - bi;
    Z[zb + plane + o] = ai + br;
}

__kernel void scale_real(__global real_t *restrict x, const real_t scale)
{
    x[get_global_id(0)] *= scale;
}
