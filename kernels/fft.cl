/* lfcl FFT pass: one mixed-radix Stockham pass along the row axis of planar complex arrays.
 *
 * Layout: "planar" complex data of shape (batch, N, C) hold, for each batch element, the
 * real plane (N, C) followed by the imaginary plane (N, C).  A batch of real EPIs (2P, H, W)
 * is therefore, without any copy, P planar complex arrays (EPI 2p = real part, EPI 2p + 1
 * = imaginary part): one complex transform does two real ones, and since every filter of
 * the frame is real and even in frequency, filtering the pair is filtering each EPI.
 *
 * Design for CPUs (PoCL vectorises across the work-items of a work-group) and GPUs alike:
 * work-item (c, j, b) does butterfly j of column c = col0 + get_global_id(0) of transform b
 * (a launch may cover only a range of the C columns: pruned transforms), so neighbouring
 * work-items load and store neighbouring, contiguous floats of both planes and share the
 * twiddle (a broadcast from a table computed in float64 on the host).  The axis that is
 * contiguous in memory goes through transpose.cl.
 *
 * Only the variants a plan uses are compiled (lfcl/programs.py).  A variant is a radix
 * (2, 3, 4, 5, 8, 12, 15; 1: the fusions alone), a direction (fwd: sign -1, inv: +1), a
 * first-load mode LM (PLAIN, THRESHOLD at tau, FILTER: times a filter plane) and a last-store
 * mode SM (PLAIN, FILTER: times a filter plane, ACCUMULATE: acc += v * filter).  Either
 *   VARIANTS = V(R, DIR, LM, SM) V(...) ...  (put first by the host) -> kernels stockham_R_DIR_LM_SM,
 * one program for a whole plan, or
 *   -D RADIX=R -D SIGN=-1|1 -D LM=... -D SM=...  -> one kernel "stockham".
 * Plus -D REAL=float|double; radices 12 and 15 need their TW<R>_<e>_RE/_IM twiddle literals.
 */

#include "fft_common.cl"

/* The load and store fusions are compile-time (LM, SM): uniform run-time branches around
 * the loads and stores keep LLVM from vectorising across work-items. */
#define STOCKHAM(NAME, R, SIGN, LM, SM)                                                          \
    __kernel void NAME(__global const real_t *restrict in, __global real_t *restrict out,        \
                       __global const real_t *restrict tw, const int N, const int C,             \
                       const int col0, const int Ns, const int twoff, const real_t tau,          \
                       __global const real_t *restrict lfilt, const long lfoff,                  \
                       __global const real_t *restrict sfilt, const long sfoff)                  \
    {                                                                                            \
        const int c = col0 + get_global_id(0);                                                   \
        const int j = get_global_id(1);                                                          \
        const size_t plane = (size_t)N * (size_t)C;                                              \
        const size_t base = (size_t)get_global_id(2) * 2 * plane;                                \
        const int stride = N / R;                                                                \
        const int k = j % Ns;                                                                    \
        CAT(REP, R)(LOAD_ONE, LM, 0)                                                             \
        if (Ns > 1) {                                                                            \
            CAT(REP, R)(TWIDDLE_ONE, SIGN, 0)                                                    \
        }                                                                                        \
        CAT(BF, R)((real_t)SIGN);                                                                \
        const int idx = (j / Ns) * Ns * R + k;                                                   \
        CAT(REP, R)(STORE_ONE, SM, 0)                                                            \
    }

#define LOAD_ONE(t, LM, unused)                                                                  \
    real_t v##t##r, v##t##i;                                                                     \
    {                                                                                            \
        const size_t e = (size_t)(j + t * stride) * C + c;                                       \
        v##t##r = in[base + e];                                                                  \
        v##t##i = in[base + plane + e];                                                          \
        CAT(LOAD_, LM)(v##t##r, v##t##i, e);                                                     \
    }
#define TWIDDLE_ONE(t, SIGN, unused)                                                             \
    if (t > 0) {                                                                                 \
        const int w = twoff + (t - 1) * Ns + k;                                                  \
        CMUL_INPLACE(v##t##r, v##t##i, tw[2 * w], -(SIGN) * tw[2 * w + 1]);                      \
    }
#define STORE_ONE(t, SM, unused)                                                                 \
    {                                                                                            \
        const size_t e = (size_t)(idx + t * Ns) * C + c;                                         \
        CAT(STORE_, SM)(v##t##r, v##t##i, e);                                                    \
    }

#define SIGN_fwd -1
#define SIGN_inv 1

#ifdef VARIANTS
#define V(R, DIR, LM, SM) STOCKHAM(stockham_##R##_##DIR##_##LM##_##SM, R, CAT(SIGN_, DIR), LM, SM)
VARIANTS
#else
STOCKHAM(stockham, RADIX, SIGN, LM, SM)
#endif
