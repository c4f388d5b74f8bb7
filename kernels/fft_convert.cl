/* lfcl FFT layout conversions for the public NumPy-like helpers (lfcl.fft.rfft2 and friends):
 * interleaved <-> planar complex, real pairs <-> half spectra, scaling.  -D REAL=float|double. */

#include "precision.cl"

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
