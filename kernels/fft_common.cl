/* lfcl FFT common definitions: precision, complex helpers and the radix-2/3/4/5/8
 * butterflies.  Inlined by the host where a kernel file says #include "fft_common.cl".
 *
 * Complex numbers are handled as pairs of scalars (re, im) and stored interleaved in
 * memory: LLVM's loop vectoriser (PoCL's CPU device vectorises ACROSS work-items) cannot
 * vectorise instructions of vector type such as float2, so float2 arithmetic would leave
 * every kernel scalar on a CPU.  Private arrays with loops over them are slow too (PoCL
 * builds its work-item loops before they are unrolled), so the butterflies work on named
 * scalars v0r, v0i, v1r, ... in scope, and REPn(M, a, b) writes M(t, a, b) for t < n.
 * s = -1 forward, +1 inverse.
 */

#ifndef REAL
#define REAL float
#endif

#if defined(USE_FP64)
#pragma OPENCL EXTENSION cl_khr_fp64 : enable
#endif

typedef REAL real_t;

/* no fabs(): PoCL does not inline it, and the call stops vectorisation across work-items */
inline real_t hard_threshold(real_t v, real_t tau) { return (v > tau || v < -tau) ? v : (real_t)0; }

/* (ar, ai) *= (wr, s_conj * wi): s_conj = +1 multiplies by w, -1 by conj(w) */
#define CMUL_INPLACE(ar, ai, wr, wi)                                                             \
    {                                                                                            \
        const real_t tr_ = (ar) * (wr) - (ai) * (wi);                                            \
        (ai) = (ar) * (wi) + (ai) * (wr);                                                        \
        (ar) = tr_;                                                                              \
    }

#define REP1(M, a, b) M(0, a, b)
#define REP2(M, a, b) M(0, a, b) M(1, a, b)
#define REP3(M, a, b) REP2(M, a, b) M(2, a, b)
#define REP4(M, a, b) REP3(M, a, b) M(3, a, b)
#define REP5(M, a, b) REP4(M, a, b) M(4, a, b)
#define REP8(M, a, b) REP5(M, a, b) M(5, a, b) M(6, a, b) M(7, a, b)

#define BF1(s) /* length-1 transform: the identity (used to apply fusions alone) */

#define BF2(s)                                                                                   \
    {                                                                                            \
        const real_t tr_ = v0r, ti_ = v0i;                                                       \
        v0r = tr_ + v1r;                                                                         \
        v0i = ti_ + v1i;                                                                         \
        v1r = tr_ - v1r;                                                                         \
        v1i = ti_ - v1i;                                                                         \
    }

#define DFT4(r0, i0, r1, i1, r2, i2, r3, i3, s)                                                  \
    {                                                                                            \
        const real_t t0r = r0 + r2, t0i = i0 + i2, t1r = r0 - r2, t1i = i0 - i2;                 \
        const real_t t2r = r1 + r3, t2i = i1 + i3, dr_ = r1 - r3, di_ = i1 - i3;                 \
        const real_t t3r = -(s) * di_, t3i = (s) * dr_;                                          \
        r0 = t0r + t2r;                                                                          \
        i0 = t0i + t2i;                                                                          \
        r2 = t0r - t2r;                                                                          \
        i2 = t0i - t2i;                                                                          \
        r1 = t1r + t3r;                                                                          \
        i1 = t1i + t3i;                                                                          \
        r3 = t1r - t3r;                                                                          \
        i3 = t1i - t3i;                                                                          \
    }

#define BF4(s) DFT4(v0r, v0i, v1r, v1i, v2r, v2i, v3r, v3i, s)

#define BF8(s)                                                                                   \
    {                                                                                            \
        const real_t h_ = (real_t)0.70710678118654752440;                                       \
        real_t u0r = v0r + v4r, u0i = v0i + v4i, u1r = v1r + v5r, u1i = v1i + v5i;              \
        real_t u2r = v2r + v6r, u2i = v2i + v6i, u3r = v3r + v7r, u3i = v3i + v7i;              \
        real_t w0r = v0r - v4r, w0i = v0i - v4i, w1r = v1r - v5r, w1i = v1i - v5i;              \
        real_t w2r = v2r - v6r, w2i = v2i - v6i, w3r = v3r - v7r, w3i = v3i - v7i;              \
        real_t x_ = h_ * (w1r - (s) * w1i);                                                      \
        w1i = h_ * (w1i + (s) * w1r);                                                            \
        w1r = x_;                                                                                \
        x_ = -(s) * w2i;                                                                         \
        w2i = (s) * w2r;                                                                         \
        w2r = x_;                                                                                \
        x_ = h_ * (-w3r - (s) * w3i);                                                            \
        w3i = h_ * (-w3i + (s) * w3r);                                                           \
        w3r = x_;                                                                                \
        DFT4(u0r, u0i, u1r, u1i, u2r, u2i, u3r, u3i, s);                                         \
        DFT4(w0r, w0i, w1r, w1i, w2r, w2i, w3r, w3i, s);                                         \
        v0r = u0r; v0i = u0i; v2r = u1r; v2i = u1i;                                              \
        v4r = u2r; v4i = u2i; v6r = u3r; v6i = u3i;                                              \
        v1r = w0r; v1i = w0i; v3r = w1r; v3i = w1i;                                              \
        v5r = w2r; v5i = w2i; v7r = w3r; v7i = w3i;                                              \
    }

#define BF3(s)                                                                                   \
    {                                                                                            \
        const real_t c3_ = (real_t)0.86602540378443864676 * (s);                                \
        const real_t br_ = v1r + v2r, bi_ = v1i + v2i;                                           \
        const real_t dr_ = -c3_ * (v1i - v2i), di_ = c3_ * (v1r - v2r);                          \
        const real_t ar_ = v0r - (real_t)0.5 * br_, ai_ = v0i - (real_t)0.5 * bi_;               \
        v0r += br_;                                                                              \
        v0i += bi_;                                                                              \
        v1r = ar_ + dr_;                                                                         \
        v1i = ai_ + di_;                                                                         \
        v2r = ar_ - dr_;                                                                         \
        v2i = ai_ - di_;                                                                         \
    }

#define BF5(s)                                                                                   \
    {                                                                                            \
        const real_t c1_ = (real_t)0.30901699437494742410, c2_ = (real_t)-0.80901699437494742410; \
        const real_t s1_ = (real_t)0.95105651629515357212, s2_ = (real_t)0.58778525229247312917; \
        const real_t b1r = v1r + v4r, b1i = v1i + v4i, b2r = v2r + v3r, b2i = v2i + v3i;         \
        const real_t d1r = v1r - v4r, d1i = v1i - v4i, d2r = v2r - v3r, d2i = v2i - v3i;         \
        const real_t p1r = v0r + c1_ * b1r + c2_ * b2r, p1i = v0i + c1_ * b1i + c2_ * b2i;       \
        const real_t p2r = v0r + c2_ * b1r + c1_ * b2r, p2i = v0i + c2_ * b1i + c1_ * b2i;       \
        const real_t e1r = s1_ * d1r + s2_ * d2r, e1i = s1_ * d1i + s2_ * d2i;                   \
        const real_t e2r = s2_ * d1r - s1_ * d2r, e2i = s2_ * d1i - s1_ * d2i;                   \
        const real_t q1r = -(s) * e1i, q1i = (s) * e1r, q2r = -(s) * e2i, q2i = (s) * e2r;       \
        v0r += b1r + b2r;                                                                        \
        v0i += b1i + b2i;                                                                        \
        v1r = p1r + q1r;                                                                         \
        v1i = p1i + q1i;                                                                         \
        v4r = p1r - q1r;                                                                         \
        v4i = p1i - q1i;                                                                         \
        v2r = p2r + q2r;                                                                         \
        v2i = p2i + q2i;                                                                         \
        v3r = p2r - q2r;                                                                         \
        v3i = p2i - q2i;                                                                         \
    }

/* Load / store fusions shared by fft.cl and fft_fused.cl.  In scope: tau, lfilt, lfoff (loads)
 * and out, base, plane, sfilt, sfoff (stores); e is the element's index within a plane. */
#define LOAD_PLAIN(re, im, e)
#define LOAD_THRESHOLD(re, im, e)                                                                \
    {                                                                                            \
        re = hard_threshold(re, tau);                                                            \
        im = hard_threshold(im, tau);                                                            \
    }
#define LOAD_FILTER(re, im, e)                                                                   \
    {                                                                                            \
        const real_t f_ = lfilt[lfoff + (e)];                                                    \
        re *= f_;                                                                                \
        im *= f_;                                                                                \
    }
#define STORE_PLAIN(re, im, e)                                                                   \
    {                                                                                            \
        out[base + (e)] = re;                                                                    \
        out[base + plane + (e)] = im;                                                            \
    }
#define STORE_FILTER(re, im, e)                                                                  \
    {                                                                                            \
        const real_t f_ = sfilt[sfoff + (e)];                                                    \
        out[base + (e)] = re * f_;                                                               \
        out[base + plane + (e)] = im * f_;                                                       \
    }
#define STORE_ACCUMULATE(re, im, e)                                                              \
    {                                                                                            \
        const real_t f_ = sfilt[sfoff + (e)];                                                    \
        out[base + (e)] += re * f_;                                                              \
        out[base + plane + (e)] += im * f_;                                                      \
    }

