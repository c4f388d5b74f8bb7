/* lfcl FFT helpers: complex arithmetic, the radix-2/3/4/5/8/12/15 butterflies and the load /
 * store fusions.  Inlined by the host where a kernel file says #include "fft_common.cl".
 *
 * Complex numbers are handled as pairs of scalars (re, im) and stored interleaved in
 * memory: LLVM's loop vectoriser (PoCL's CPU device vectorises ACROSS work-items) cannot
 * vectorise instructions of vector type such as float2, so float2 arithmetic would leave
 * every kernel scalar on a CPU.  Private arrays with loops over them are slow too (PoCL
 * builds its work-item loops before they are unrolled), so the butterflies work on named
 * scalars v0r, v0i, v1r, ... in scope, and REPn(M, a, b) writes M(t, a, b) for t < n.
 * s = -1 forward, +1 inverse.
 */

#include "precision.cl"

#define CAT2(a, b) a##b
#define CAT(a, b) CAT2(a, b)

/* v where |v| > tau, else 0.  No fabs(): PoCL does not inline it, and the call stops
 * vectorisation across work-items; a product with the comparison, not a select: PoCL's
 * vectoriser gave up on the select in the transposed (LINES) passes, 2x slower then. */
inline real_t hard_threshold(real_t v, real_t tau) { return v * (real_t)((v > tau) | (v < -tau)); }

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
#define REP12(M, a, b) REP8(M, a, b) M(8, a, b) M(9, a, b) M(10, a, b) M(11, a, b)
#define REP15(M, a, b) REP12(M, a, b) M(12, a, b) M(13, a, b) M(14, a, b)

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

#define BF3(s) DFT3(v0r, v0i, v1r, v1i, v2r, v2i, s)

#define BF5(s) DFT5(v0r, v0i, v1r, v1i, v2r, v2i, v3r, v3i, v4r, v4i, s)

/* The twiddles inside the composite radix-12 and radix-15 butterflies, W_R^e = exp(-2 pi i e / R):
 * TW<R>_<e>_RE / _IM are generated in float64 by the host (lfcl/programs.py,
 * composite_twiddle_defines) and put before this file. */
#define TWIDDLE_COMPOSITE(R, reg, e, s) CMUL_INPLACE(v##reg##r, v##reg##i, (real_t)TW##R##_##e##_RE, (s) * (real_t)TW##R##_##e##_IM)

/* 3- and 5-point DFTs on named registers (BF3 and BF5 above apply them to v0 ...), and the
 * composite radix-12 (4 x 3) and radix-15 (5 x 3) butterflies built from them: x[3 n1 + n2],
 * DFT over n1, twiddles W_R^(n2 k1), DFT over n2; X[k1 + N1 k2] lands in v[3 k1 + k2],
 * renamed at the end.  One pass instead of two for lengths with factors 4 x 3 or 5 x 3
 * (96 = 8 x 12, 600 = 8 x 15 x 5). */
#define DFT3(r0, i0, r1, i1, r2, i2, s)                                                      \
    {                                                                                        \
        const real_t c3_ = (real_t)0.86602540378443864676 * (s);                             \
        const real_t br_ = r1 + r2, bi_ = i1 + i2;                                           \
        const real_t dr_ = -c3_ * (i1 - i2), di_ = c3_ * (r1 - r2);                          \
        const real_t ar_ = r0 - (real_t)0.5 * br_, ai_ = i0 - (real_t)0.5 * bi_;             \
        r0 += br_;                                                                           \
        i0 += bi_;                                                                           \
        r1 = ar_ + dr_;                                                                      \
        i1 = ai_ + di_;                                                                      \
        r2 = ar_ - dr_;                                                                      \
        i2 = ai_ - di_;                                                                      \
    }

#define DFT5(r0, i0, r1, i1, r2, i2, r3, i3, r4, i4, s)                                           \
    {                                                                                             \
        const real_t c1_ = (real_t)0.30901699437494742410, c2_ = (real_t)-0.80901699437494742410; \
        const real_t s1_ = (real_t)0.95105651629515357212, s2_ = (real_t)0.58778525229247312917;  \
        const real_t b1r = r1 + r4, b1i = i1 + i4, b2r = r2 + r3, b2i = i2 + i3;                  \
        const real_t d1r = r1 - r4, d1i = i1 - i4, d2r = r2 - r3, d2i = i2 - i3;                  \
        const real_t p1r = r0 + c1_ * b1r + c2_ * b2r, p1i = i0 + c1_ * b1i + c2_ * b2i;          \
        const real_t p2r = r0 + c2_ * b1r + c1_ * b2r, p2i = i0 + c2_ * b1i + c1_ * b2i;          \
        const real_t e1r = s1_ * d1r + s2_ * d2r, e1i = s1_ * d1i + s2_ * d2i;                    \
        const real_t e2r = s2_ * d1r - s1_ * d2r, e2i = s2_ * d1i - s1_ * d2i;                    \
        const real_t q1r = -(s) * e1i, q1i = (s) * e1r, q2r = -(s) * e2i, q2i = (s) * e2r;        \
        r0 += b1r + b2r;                                                                          \
        i0 += b1i + b2i;                                                                          \
        r1 = p1r + q1r;                                                                           \
        i1 = p1i + q1i;                                                                           \
        r4 = p1r - q1r;                                                                           \
        i4 = p1i - q1i;                                                                           \
        r2 = p2r + q2r;                                                                           \
        i2 = p2i + q2i;                                                                           \
        r3 = p2r - q2r;                                                                           \
        i3 = p2i - q2i;                                                                           \
    }

#define BF12(s)                                                                                              \
    {                                                                                                        \
        DFT4(v0r, v0i, v3r, v3i, v6r, v6i, v9r, v9i, s);                                                     \
        DFT4(v1r, v1i, v4r, v4i, v7r, v7i, v10r, v10i, s);                                                   \
        DFT4(v2r, v2i, v5r, v5i, v8r, v8i, v11r, v11i, s);                                                   \
        TWIDDLE_COMPOSITE(12, 4, 1, s);\
        TWIDDLE_COMPOSITE(12, 5, 2, s);\
        TWIDDLE_COMPOSITE(12, 7, 2, s);\
        TWIDDLE_COMPOSITE(12, 8, 4, s);\
        TWIDDLE_COMPOSITE(12, 10, 3, s);\
        TWIDDLE_COMPOSITE(12, 11, 6, s);\
        DFT3(v0r, v0i, v1r, v1i, v2r, v2i, s);                                                               \
        DFT3(v3r, v3i, v4r, v4i, v5r, v5i, s);                                                               \
        DFT3(v6r, v6i, v7r, v7i, v8r, v8i, s);                                                               \
        DFT3(v9r, v9i, v10r, v10i, v11r, v11i, s);                                                           \
        {                                                                                                    \
            const real_t u0r = v0r, u0i = v0i;                                                               \
            const real_t u1r = v1r, u1i = v1i;                                                               \
            const real_t u2r = v2r, u2i = v2i;                                                               \
            const real_t u3r = v3r, u3i = v3i;                                                               \
            const real_t u4r = v4r, u4i = v4i;                                                               \
            const real_t u5r = v5r, u5i = v5i;                                                               \
            const real_t u6r = v6r, u6i = v6i;                                                               \
            const real_t u7r = v7r, u7i = v7i;                                                               \
            const real_t u8r = v8r, u8i = v8i;                                                               \
            const real_t u9r = v9r, u9i = v9i;                                                               \
            const real_t u10r = v10r, u10i = v10i;                                                           \
            const real_t u11r = v11r, u11i = v11i;                                                           \
            v1r = u3r;                                                                                       \
            v1i = u3i;                                                                                       \
            v2r = u6r;                                                                                       \
            v2i = u6i;                                                                                       \
            v3r = u9r;                                                                                       \
            v3i = u9i;                                                                                       \
            v4r = u1r;                                                                                       \
            v4i = u1i;                                                                                       \
            v5r = u4r;                                                                                       \
            v5i = u4i;                                                                                       \
            v6r = u7r;                                                                                       \
            v6i = u7i;                                                                                       \
            v7r = u10r;                                                                                      \
            v7i = u10i;                                                                                      \
            v8r = u2r;                                                                                       \
            v8i = u2i;                                                                                       \
            v9r = u5r;                                                                                       \
            v9i = u5i;                                                                                       \
            v10r = u8r;                                                                                      \
            v10i = u8i;                                                                                      \
        }                                                                                                    \
    }

#define BF15(s)                                                                                               \
    {                                                                                                         \
        DFT5(v0r, v0i, v3r, v3i, v6r, v6i, v9r, v9i, v12r, v12i, s);                                          \
        DFT5(v1r, v1i, v4r, v4i, v7r, v7i, v10r, v10i, v13r, v13i, s);                                        \
        DFT5(v2r, v2i, v5r, v5i, v8r, v8i, v11r, v11i, v14r, v14i, s);                                        \
        TWIDDLE_COMPOSITE(15, 4, 1, s);\
        TWIDDLE_COMPOSITE(15, 5, 2, s);\
        TWIDDLE_COMPOSITE(15, 7, 2, s);\
        TWIDDLE_COMPOSITE(15, 8, 4, s);\
        TWIDDLE_COMPOSITE(15, 10, 3, s);\
        TWIDDLE_COMPOSITE(15, 11, 6, s);\
        TWIDDLE_COMPOSITE(15, 13, 4, s);\
        TWIDDLE_COMPOSITE(15, 14, 8, s);\
        DFT3(v0r, v0i, v1r, v1i, v2r, v2i, s);                                                                \
        DFT3(v3r, v3i, v4r, v4i, v5r, v5i, s);                                                                \
        DFT3(v6r, v6i, v7r, v7i, v8r, v8i, s);                                                                \
        DFT3(v9r, v9i, v10r, v10i, v11r, v11i, s);                                                            \
        DFT3(v12r, v12i, v13r, v13i, v14r, v14i, s);                                                          \
        {                                                                                                     \
            const real_t u0r = v0r, u0i = v0i;                                                                \
            const real_t u1r = v1r, u1i = v1i;                                                                \
            const real_t u2r = v2r, u2i = v2i;                                                                \
            const real_t u3r = v3r, u3i = v3i;                                                                \
            const real_t u4r = v4r, u4i = v4i;                                                                \
            const real_t u5r = v5r, u5i = v5i;                                                                \
            const real_t u6r = v6r, u6i = v6i;                                                                \
            const real_t u7r = v7r, u7i = v7i;                                                                \
            const real_t u8r = v8r, u8i = v8i;                                                                \
            const real_t u9r = v9r, u9i = v9i;                                                                \
            const real_t u10r = v10r, u10i = v10i;                                                            \
            const real_t u11r = v11r, u11i = v11i;                                                            \
            const real_t u12r = v12r, u12i = v12i;                                                            \
            const real_t u13r = v13r, u13i = v13i;                                                            \
            const real_t u14r = v14r, u14i = v14i;                                                            \
            v1r = u3r;                                                                                        \
            v1i = u3i;                                                                                        \
            v2r = u6r;                                                                                        \
            v2i = u6i;                                                                                        \
            v3r = u9r;                                                                                        \
            v3i = u9i;                                                                                        \
            v4r = u12r;                                                                                       \
            v4i = u12i;                                                                                       \
            v5r = u1r;                                                                                        \
            v5i = u1i;                                                                                        \
            v6r = u4r;                                                                                        \
            v6i = u4i;                                                                                        \
            v8r = u10r;                                                                                       \
            v8i = u10i;                                                                                       \
            v9r = u13r;                                                                                       \
            v9i = u13i;                                                                                       \
            v10r = u2r;                                                                                       \
            v10i = u2i;                                                                                       \
            v11r = u5r;                                                                                       \
            v11i = u5i;                                                                                       \
            v12r = u8r;                                                                                       \
            v12i = u8i;                                                                                       \
            v13r = u11r;                                                                                      \
            v13i = u11i;                                                                                      \
        }                                                                                                     \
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

