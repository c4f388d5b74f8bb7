/* lfcl solver kernels: the pointwise and reduction steps of IHT / DORE on (batch, H, W)
 * real EPIs, resident on the device.  The filter products, thresholding and the
 * multiply-accumulate of the synthesis sum live in fft.cl (fused into the transforms).
 *
 * The known-pixel mask is a per-row mask (the captured views are whole rows): row_mask[y]
 * in {0, 1}.  The DORE inner products only involve known rows, so the reductions visit just
 * those rows: known row i is at y = top + i * step.
 *
 * Specialised with -D REAL=float|double (and -D USE_FP64 for double); -D WG=work-group size
 * of the reductions (a power of two), from lfcl/programs.py.
 */

#include "precision.cl"

#ifndef WG
#error "WG must be defined by the host (lfcl/programs.py)"
#endif

/* The data step's weight: per row (the captured views), or per pixel for a guided solve
 * (-D PIXEL_WEIGHTS: known pixels 1, guided pixels their confidence, see lfcl/guide.py). */
#ifdef PIXEL_WEIGHTS
#define DATA_WEIGHT(mask, y, i) (mask)[i]
#else
#define DATA_WEIGHT(mask, y, i) (mask)[y]
#endif

/* Where pixel (y, c) of EPI b lies: planes (H, W), or with -D T_CONTIGUOUS planes (W, H)
 * (t contiguous: the FFT plan without transposes, lfcl/fft.py PairFFT2D spatial "WH").  The
 * pointwise kernels run work-items along the contiguous axis first. */
#ifdef T_CONTIGUOUS
#define PIXEL(b, y, c) (((size_t)(b) * W + (c)) * H + (y))
#define PIXEL_IDS                                                                                \
    const int y = get_global_id(0), H = get_global_size(0);                                     \
    const int c = get_global_id(1), W = get_global_size(1);
#else
#define PIXEL(b, y, c) (((size_t)(b) * H + (y)) * W + (c))
#define PIXEL_IDS                                                                                \
    const int c = get_global_id(0), W = get_global_size(0);                                     \
    const int y = get_global_id(1), H = get_global_size(1);
#endif

/* x = f + alpha * m * (g - f). */
__kernel void data_step(__global const real_t *restrict f, __global const real_t *restrict g,
                        __global const real_t *restrict row_mask, __global real_t *restrict x, const real_t alpha)
{
    PIXEL_IDS
    const size_t i = PIXEL(get_global_id(2), y, c);
    const real_t fv = f[i];
    x[i] = fv + alpha * DATA_WEIGHT(row_mask, y, i) * (g[i] - fv);
}

/* One DORE relaxation coefficient per EPI (one work-group per EPI):
 * stage 1: beta1 = <g - fh, fh - f1> / (||fh - f1||^2 + eps) over the known rows, clipped to [0, 1];
 * stage 2: with ft = fh + beta1 (fh - f1): beta2 = <g - ft, ft - f2> / (||ft - f2||^2 + eps).
 * Sums accumulate in double where the device has it (else in REAL). */
#if defined(USE_FP64) || defined(ACC_DOUBLE)
typedef double acc_t;
#else
typedef real_t acc_t;
#endif

__kernel void dore_beta(__global const real_t *restrict fh, __global const real_t *restrict f1,
                        __global const real_t *restrict f2, __global const real_t *restrict g,
                        __global real_t *restrict beta, const int H, const int W, const int top, const int step,
                        const int known, const int stage, const real_t eps)
{
    __local acc_t num_l[WG], den_l[WG];
    const int b = get_group_id(0);
    const int lid = get_local_id(0);
    const real_t beta1 = stage == 2 ? beta[2 * b] : (real_t)0;
    acc_t num = 0, den = 0;
    const int total = known * W;
    for (int t = lid; t < total; t += WG) {
        const int row = t / W, col = t - row * W;
        const size_t i = PIXEL(b, top + row * step, col);
        const real_t h = fh[i];
        real_t a, d;
        if (stage == 1) {
            a = h;
            d = h - f1[i];
        } else {
            a = h + beta1 * (h - f1[i]);
            d = a - f2[i];
        }
        num += (acc_t)((g[i] - a) * d);
        den += (acc_t)(d * d);
    }
    num_l[lid] = num;
    den_l[lid] = den;
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int s = WG / 2; s > 0; s >>= 1) {
        if (lid < s) {
            num_l[lid] += num_l[lid + s];
            den_l[lid] += den_l[lid + s];
        }
        barrier(CLK_LOCAL_MEM_FENCE);
    }
    if (lid == 0) {
        acc_t r = num_l[0] / (den_l[0] + (acc_t)eps);
        r = r < 0 ? 0 : (r > 1 ? 1 : r);
        beta[2 * b + stage - 1] = (real_t)r;
    }
}

/* f_new = ft + beta2 (ft - f2), ft = fh + beta1 (fh - f1)  (betas 0: plain IHT, f_new = fh);
 * and the next data step x = f_new + alpha m (g - f_new). */
__kernel void dore_update(__global const real_t *restrict fh, __global const real_t *restrict f1,
                          __global const real_t *restrict f2, __global const real_t *restrict beta,
                          __global const real_t *restrict g, __global const real_t *restrict row_mask,
                          __global real_t *restrict f_new, __global real_t *restrict x, const real_t alpha)
{
    PIXEL_IDS
    const int b = get_global_id(2);
    const size_t i = PIXEL(b, y, c);
    const real_t b1 = beta[2 * b], b2 = beta[2 * b + 1];
    const real_t h = fh[i];
    const real_t ft = h + b1 * (h - f1[i]);
    const real_t fn = ft + b2 * (ft - f2[i]);
    f_new[i] = fn;
    x[i] = fn + alpha * DATA_WEIGHT(row_mask, y, i) * (g[i] - fn);
}

/* Per-EPI squared norms of (a - b) and of a, for the stopping rule. */
__kernel void change_norms(__global const real_t *restrict a, __global const real_t *restrict b,
                           __global real_t *restrict out, const int n)
{
    __local acc_t d_l[WG], a_l[WG];
    const int e = get_group_id(0), lid = get_local_id(0);
    const size_t base = (size_t)e * n;
    acc_t d = 0, s = 0;
    for (int t = lid; t < n; t += WG) {
        const real_t av = a[base + t], dv = av - b[base + t];
        d += (acc_t)(dv * dv);
        s += (acc_t)(av * av);
    }
    d_l[lid] = d;
    a_l[lid] = s;
    barrier(CLK_LOCAL_MEM_FENCE);
    for (int st = WG / 2; st > 0; st >>= 1) {
        if (lid < st) {
            d_l[lid] += d_l[lid + st];
            a_l[lid] += a_l[lid + st];
        }
        barrier(CLK_LOCAL_MEM_FENCE);
    }
    if (lid == 0) {
        out[2 * e] = (real_t)d_l[0];
        out[2 * e + 1] = (real_t)a_l[0];
    }
}
