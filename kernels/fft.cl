/* lfcl FFT kernels: batched mixed-radix (2, 3, 4, 5, 8) Stockham passes along the row axis
 * of (batch, N, C) complex arrays, a tiled transpose, and the pre/post-processing that turns
 * a complex FFT of half width into a real-to-complex / complex-to-real 2-D transform.
 *
 * Design for CPUs (PoCL vectorises across the work-items of a work-group) and GPUs alike:
 * work-item (c, j, b) does butterfly j of column c of transform b, so neighbouring
 * work-items load and store neighbouring, contiguous columns and share the twiddle (a
 * broadcast from a table computed in float64 on the host).  The transform along the
 * contiguous axis goes through the transpose kernel.
 *
 * Specialised with -D REAL=float|double.  Spectra of real transforms are kept in the
 * "transposed" layout (W/2 + 1, H): row k = frequency along x, column = frequency along t.
 */

#ifndef REAL
#define REAL float
#endif

#if defined(USE_FP64)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#endif

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)
typedef REAL real_t;
typedef CAT(REAL, 2) real2_t;

#ifndef TILE
#define TILE 16
#endif

inline real2_t cmul(real2_t a, real2_t b) { return (real2_t)(a.x * b.x - a.y * b.y, a.x * b.y + a.y * b.x); }
inline real2_t cmulc(real2_t a, real2_t b) { return (real2_t)(a.x * b.x + a.y * b.y, a.y * b.x - a.x * b.y); } /* a * conj(b) */
inline real2_t conj2(real2_t a) { return (real2_t)(a.x, -a.y); }
/* multiply by s * i, s = -1 (forward) or +1 (inverse) */
inline real2_t muli(real2_t a, real_t s) { return (real2_t)(-s * a.y, s * a.x); }
inline real_t hard_threshold(real_t v, real_t tau) { return fabs(v) > tau ? v : (real_t)0; }

/* ---- radix butterflies in registers; s = -1 forward, +1 inverse ---- */
#define BF2(v)                                                                                   \
    {                                                                                            \
        real2_t t0 = v[0];                                                                       \
        v[0] = t0 + v[1];                                                                        \
        v[1] = t0 - v[1];                                                                        \
    }

#define DFT4(a0, a1, a2, a3, s)                                                                  \
    {                                                                                            \
        real2_t t0 = a0 + a2, t1 = a0 - a2, t2 = a1 + a3, t3 = muli(a1 - a3, s);                 \
        a0 = t0 + t2;                                                                            \
        a2 = t0 - t2;                                                                            \
        a1 = t1 + t3;                                                                            \
        a3 = t1 - t3;                                                                            \
    }

#define BF4(v, s) DFT4(v[0], v[1], v[2], v[3], s)

#define BF8(v, s)                                                                                \
    {                                                                                            \
        const real_t h = (real_t)0.70710678118654752440;                                        \
        real2_t u0 = v[0] + v[4], u1 = v[1] + v[5], u2 = v[2] + v[6], u3 = v[3] + v[7];          \
        real2_t w0 = v[0] - v[4], w1 = v[1] - v[5], w2 = v[2] - v[6], w3 = v[3] - v[7];          \
        w1 = (real2_t)(h * (w1.x - s * w1.y), h * (w1.y + s * w1.x));                            \
        w2 = muli(w2, s);                                                                        \
        w3 = (real2_t)(h * (-w3.x - s * w3.y), h * (-w3.y + s * w3.x));                          \
        DFT4(u0, u1, u2, u3, s);                                                                 \
        DFT4(w0, w1, w2, w3, s);                                                                 \
        v[0] = u0; v[2] = u1; v[4] = u2; v[6] = u3;                                              \
        v[1] = w0; v[3] = w1; v[5] = w2; v[7] = w3;                                              \
    }

#define BF3(v, s)                                                                                \
    {                                                                                            \
        const real_t c3 = (real_t)0.86602540378443864676;                                       \
        real2_t b = v[1] + v[2], d = muli(v[1] - v[2], s * c3);                                  \
        real2_t a = v[0] - (real_t)0.5 * b;                                                      \
        v[0] = v[0] + b;                                                                         \
        v[1] = a + d;                                                                            \
        v[2] = a - d;                                                                            \
    }

#define BF5(v, s)                                                                                \
    {                                                                                            \
        const real_t c1 = (real_t)0.30901699437494742410, c2 = (real_t)-0.80901699437494742410;  \
        const real_t s1 = (real_t)0.95105651629515357212, s2 = (real_t)0.58778525229247312917;   \
        real2_t b1 = v[1] + v[4], b2 = v[2] + v[3], d1 = v[1] - v[4], d2 = v[2] - v[3];          \
        real2_t p1 = v[0] + c1 * b1 + c2 * b2, p2 = v[0] + c2 * b1 + c1 * b2;                    \
        real2_t q1 = muli(s1 * d1 + s2 * d2, s), q2 = muli(s2 * d1 - s1 * d2, s);                \
        v[0] = v[0] + b1 + b2;                                                                   \
        v[1] = p1 + q1;                                                                          \
        v[4] = p1 - q1;                                                                          \
        v[2] = p2 + q2;                                                                          \
        v[3] = p2 - q2;                                                                          \
    }

/* One Stockham pass of radix R over the row axis of (batch, N, C) complex data.
 * Ns: product of the radices already applied.  tw[twoff + (t - 1) Ns + k] = exp(-2 pi i t k / (Ns R)).
 * tau >= 0: hard-threshold the real and imaginary parts of the input on load (the packed
 * real coefficient planes of the solver), tau < 0: plain load.  scale multiplies the output. */
#define STOCKHAM(NAME, R, BF, SIGN)                                                              \
    __kernel void NAME(__global const real2_t *restrict in, __global real2_t *restrict out,      \
                       __global const real2_t *restrict tw, const int N, const int Ns,          \
                       const int twoff, const real_t tau)                                        \
    {                                                                                            \
        const int c = get_global_id(0);                                                          \
        const int C = get_global_size(0);                                                        \
        const int j = get_global_id(1);                                                          \
        const size_t base = (size_t)get_global_id(2) * (size_t)N * (size_t)C;                    \
        const int stride = N / R;                                                                \
        const int k = j % Ns;                                                                    \
        real2_t v[R];                                                                            \
        for (int t = 0; t < R; ++t) v[t] = in[base + (size_t)(j + t * stride) * C + c];          \
        if (tau >= 0) {                                                                          \
            for (int t = 0; t < R; ++t)                                                          \
                v[t] = (real2_t)(hard_threshold(v[t].x, tau), hard_threshold(v[t].y, tau));      \
        }                                                                                        \
        if (Ns > 1) {                                                                            \
            for (int t = 1; t < R; ++t) {                                                        \
                real2_t w = tw[twoff + (t - 1) * Ns + k];                                        \
                v[t] = (SIGN < 0) ? cmul(v[t], w) : cmulc(v[t], w);                              \
            }                                                                                    \
        }                                                                                        \
        BF(v, (real_t)SIGN);                                                                     \
        const int idx = (j / Ns) * Ns * R + k;                                                   \
        for (int t = 0; t < R; ++t) out[base + (size_t)(idx + t * Ns) * C + c] = v[t];           \
    }

#define BF2S(v, s) BF2(v)
STOCKHAM(fft_r2_fwd, 2, BF2S, -1)
STOCKHAM(fft_r2_inv, 2, BF2S, 1)
STOCKHAM(fft_r3_fwd, 3, BF3, -1)
STOCKHAM(fft_r3_inv, 3, BF3, 1)
STOCKHAM(fft_r4_fwd, 4, BF4, -1)
STOCKHAM(fft_r4_inv, 4, BF4, 1)
STOCKHAM(fft_r5_fwd, 5, BF5, -1)
STOCKHAM(fft_r5_inv, 5, BF5, 1)
STOCKHAM(fft_r8_fwd, 8, BF8, -1)
STOCKHAM(fft_r8_inv, 8, BF8, 1)

/* (batch, R, C) -> (batch, C, R) through a TILE x (TILE + 1) local tile. */
__kernel void transpose(__global const real2_t *restrict in, __global real2_t *restrict out, const int R,
                        const int C)
{
    __local real2_t tile[TILE][TILE + 1];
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

/* filt + foff: a real filter plane in the same transposed layout (mode 1). */

/* Real 2-D forward, last step.  Z: FFT (H x M, transposed to (M, H)) of the real (H, 2M)
 * array read as complex.  Writes the half spectrum X (M + 1, H) in transposed layout:
 * X[k, q] = E + exp(-2 pi i k / 2M) O with E, O the spectra of the even and odd columns.
 * Fused: mode 0 stores X; mode 1 accumulates X += X * filt (a real filter); mode 2 stores X * filt. */
__kernel void real_post(__global const real2_t *restrict Z, __global real2_t *restrict X,
                        __global const real2_t *restrict half_tw, __global const real_t *restrict filt,
                        const long foff, const int M, const int H, const int mode)
{
    const int q = get_global_id(0); /* 0 .. H-1, frequency along t */
    const int k = get_global_id(1); /* 0 .. M */
    const size_t b = get_global_id(2);
    const size_t zbase = b * (size_t)M * H, xbase = b * (size_t)(M + 1) * H;
    const int kk = (k == M) ? 0 : k;
    const int km = (M - k) % M;
    const int qm = (H - q) % H;
    real2_t A = Z[zbase + (size_t)kk * H + q];
    real2_t Bc = conj2(Z[zbase + (size_t)km * H + qm]);
    real2_t E = (real_t)0.5 * (A + Bc);
    real2_t D = A - Bc;
    real2_t O = (real_t)0.5 * (real2_t)(D.y, -D.x); /* (A - Bc) / (2 i) */
    real2_t res = E + cmul(half_tw[k], O);
    const size_t o = xbase + (size_t)k * H + q;
    if (mode == 0)
        X[o] = res;
    else if (mode == 1)
        X[o] += res * filt[foff + (size_t)k * H + q];
    else
        X[o] = res * filt[foff + (size_t)k * H + q];
}

/* Real 2-D inverse, first step: from the half spectrum X (M + 1, H) (optionally times a
 * real filter, mode 1) to the H x M complex spectrum Z (transposed (M, H)) whose inverse
 * FFT, read as real (H, 2M), is the real result (times H M). */
__kernel void real_pre(__global const real2_t *restrict X, __global real2_t *restrict Z,
                       __global const real2_t *restrict half_tw, __global const real_t *restrict filt,
                       const long foff, const int M, const int H, const int mode)
{
    const int q = get_global_id(0);
    const int k = get_global_id(1); /* 0 .. M-1 */
    const size_t b = get_global_id(2);
    const size_t zbase = b * (size_t)M * H, xbase = b * (size_t)(M + 1) * H;
    const int qm = (H - q) % H;
    const size_t i1 = (size_t)k * H + q, i2 = (size_t)(M - k) * H + qm;
    real2_t P = X[xbase + i1];
    real2_t Q = conj2(X[xbase + i2]); /* = X[q, k + M] by Hermitian symmetry */
    if (mode == 1) {
        P *= filt[foff + i1];
        Q *= filt[foff + i2];
    }
    real2_t E = (real_t)0.5 * (P + Q);
    real2_t O = (real_t)0.5 * cmulc(P - Q, half_tw[k]); /* (P - Q) / (2 exp(-2 pi i k / 2M)) */
    Z[zbase + (size_t)k * H + q] = E + (real2_t)(-O.y, O.x);  /* E + i O */
}

/* Complex <-> real copies for odd widths and the public API. */
__kernel void real_to_complex(__global const real_t *restrict x, __global real2_t *restrict z)
{
    const size_t i = get_global_id(0);
    z[i] = (real2_t)(x[i], (real_t)0);
}

__kernel void complex_real_part(__global const real2_t *restrict z, __global real_t *restrict x, const real_t scale)
{
    const size_t i = get_global_id(0);
    x[i] = z[i].x * scale;
}

__kernel void complex_scale(__global real2_t *restrict z, const real_t scale)
{
    const size_t i = get_global_id(0);
    z[i] *= scale;
}

/* Keep the first Wr of W columns of (rows, W) complex data: (rows, Wr). */
__kernel void crop_columns(__global const real2_t *restrict in, __global real2_t *restrict out, const int W,
                           const int Wr)
{
    const int c = get_global_id(0);
    const size_t r = get_global_id(1);
    out[r * Wr + c] = in[r * W + c];
}

/* Hermitian completion: (rows H, Wr) half spectrum -> (H, W) full spectrum (for odd widths). */
__kernel void hermitian_full(__global const real2_t *restrict in, __global real2_t *restrict out, const int H,
                             const int W, const int Wr)
{
    const int c = get_global_id(0); /* 0 .. W-1 */
    const int r = get_global_id(1);
    const size_t b = get_global_id(2);
    const size_t ib = b * (size_t)H * Wr, ob = b * (size_t)H * W;
    real2_t v;
    if (c < Wr)
        v = in[ib + (size_t)r * Wr + c];
    else
        v = conj2(in[ib + (size_t)((H - r) % H) * Wr + (W - c)]);
    out[ob + (size_t)r * W + c] = v;
}
