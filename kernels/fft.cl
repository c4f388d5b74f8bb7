/* lfcl FFT pass: one mixed-radix Stockham pass along the row axis of planar complex arrays.
 *
 * Layout: "planar" complex data of shape (batch, N, C) hold, for each batch element, the
 * real plane (N, C) followed by the imaginary plane (N, C).  A batch of real EPIs (2P, H, W)
 * is therefore, without any copy, P planar complex arrays (EPI 2p = real part, EPI 2p + 1
 * = imaginary part): one complex transform does two real ones, and since every filter of
 * the frame is real and even in frequency, filtering the pair is filtering each EPI.
 *
 * Design for CPUs (PoCL vectorises across the work-items of a work-group) and GPUs alike.
 * Layout COLS: work-item (c, j, b) does butterfly j of column c = col0 + get_global_id(0) of
 * transform b (a launch may cover only a range of the C columns: pruned transforms), so
 * neighbouring work-items load and store neighbouring, contiguous floats of both planes and
 * share the twiddle (a broadcast from a planar table computed in float64 on the host:
 * tw[w] + i tw[N + w]).  Layout LINES transforms the contiguous axis of (batch, C, N) planes
 * without a transpose: neighbouring work-items take neighbouring butterflies j of one line
 * (the transposed pass below, whose stores are contiguous) and load neighbouring twiddles.
 *
 * Only the variants a plan uses are compiled (lfcl/programs.py).  A variant is a radix
 * (2, 3, 4, 5, 8, 12, 15 and the generated composites; 1: the fusions alone), a direction
 * (fwd: sign -1, inv: +1), a first-load mode LM (PLAIN, THRESHOLD at tau, FILTER: times a
 * filter plane), a last-store mode SM (PLAIN, FILTER: times a filter plane, ACCUMULATE:
 * acc += v * filter) and a layout L (COLS, LINES, LINESK, LINES1: below; the host picks LINESK for
 * a LINES transform's passes with Ns >= 8 and LINES1 for its pass with Ns = 1,
 * lfcl.fft.pass_layout).  Either
 *   VARIANTS = V(R, DIR, LM, SM, L) V(...) ...  (put first by the host)
 *     -> kernels stockham_R_DIR_LM_SM_L, one program for a whole plan, or
 *   -D RADIX=R -D SIGN=-1|1 -D LM=... -D SM=... -D LAYOUT=L  -> one kernel "stockham".
 * Plus -D REAL=float|double; radices 12 and 15 need their TW<R>_<e>_RE/_IM twiddle literals.
 */

#include "fft_common.cl"

/* The load and store fusions are compile-time (LM, SM): uniform run-time branches around
 * the loads and stores keep LLVM from vectorising across work-items.  For the same reason
 * every pass applies its twiddles, the first (Ns = 1, whose twiddles are all exactly 1)
 * included: with a run-time "Ns > 1" around them, PoCL 3.1 / LLVM 15 (Debian 12's, on a
 * Zen 5 guest) left every pass with a load fusion and every inverse pass of a generated
 * composite radix unvectorised, 3-10x slower than the forward pass ("control flow cannot
 * be substituted for a select"); the solver's iteration took 2.4x as long (bench/solver.py,
 * 2026-12-24). */
#define STOCKHAM(NAME, R, SIGN, LM, SM, L)                                                       \
    __kernel void NAME(__global const real_t *restrict in, __global real_t *restrict out,        \
                       __global const real_t *restrict tw, const int N, const int C,             \
                       const int col0, const int Ns, const int twoff, const real_t tau,          \
                       __global const real_t *restrict lfilt, const long lfoff,                  \
                       __global const real_t *restrict sfilt, const long sfoff)                  \
    {                                                                                            \
        const size_t plane = (size_t)N * (size_t)C;                                              \
        const size_t base = (size_t)get_global_id(2) * 2 * plane;                                \
        const int stride = N / R;                                                                \
        CAT(IDS_, L)                                                                             \
        const int idx = group * CAT(NS_, L) * R + k;                                             \
        CAT(REP, R)(LOAD_ONE, LM, L)                                                             \
        if (CAT(TWIDDLE_FIRST_, L)) {                                                            \
            CAT(REP, R)(TWIDDLE_ONE, SIGN, L)                                                    \
        }                                                                                        \
        CAT(BF, R)((real_t)SIGN);                                                                \
        if (!CAT(TWIDDLE_FIRST_, L)) {                                                           \
            CAT(REP, R)(TWIDDLE_ONE, SIGN, L)                                                    \
        }                                                                                        \
        CAT(REP, R)(STORE_ONE, SM, L)                                                            \
    }

#define LOAD_ONE(t, LM, L)                                                                       \
    real_t v##t##r, v##t##i;                                                                     \
    {                                                                                            \
        const size_t e = CAT(ELEMENT_, L)(CAT(FROM_, L)(t));                                     \
        v##t##r = in[base + e];                                                                  \
        v##t##i = in[base + plane + e];                                                          \
        CAT(LOAD_, LM)(v##t##r, v##t##i, e);                                                     \
    }
#define TWIDDLE_ONE(t, SIGN, L)                                                                  \
    if (t > 0 && CAT(TWIDDLES_, L)) {                                                            \
        const int w = twoff + (t - 1) * CAT(NS_, L) + k;                                         \
        CMUL_INPLACE(v##t##r, v##t##i, tw[w], -(SIGN) * tw[N + w]);                              \
    }
#define STORE_ONE(t, SM, L)                                                                      \
    {                                                                                            \
        const size_t e = CAT(ELEMENT_, L)(CAT(TO_, L)(t));                                       \
        CAT(STORE_, SM)(v##t##r, v##t##i, e);                                                    \
    }

/* Work-item ids -> line (column) c, butterfly j = group Ns + k.
 * COLS: the transform runs down columns (element n of column c at n C + c), neighbouring
 * work-items take neighbouring columns; j is the same across a vector of work-items, so its
 * division is scalar.
 * LINES: along contiguous lines (element n of line c at c N + n), neighbouring work-items
 * take neighbouring butterflies j; PoCL would run a vector's integer divisions one by one,
 * so the quotient comes from a float multiply, exact for j < 2^22: (j + 1/2) / Ns is at
 * least 1 / (2 Ns) away from an integer, the rounding error below (j / Ns) 2^-23.
 * LINESK: the same layout for passes with Ns >= the vector width: neighbouring work-items
 * take neighbouring k (dimension 1 runs over line x group), so the loads idx + t Ns are
 * visibly contiguous too, not gathers (LINES: idx is not affine in the work-item id).  On
 * PoCL a LINESK pass ran 0.45-0.55x a LINES pass's time (512 x 512: 0.7 against 1.4-1.6 ms),
 * as fast as a COLS pass.  LINES1: the LINES pass with Ns = 1 (the last), compiled with Ns = 1
 * (group = j, k = 0), so that its loads j R + t are affine in the work-item id (strided
 * vector loads, not gathers), and without its twiddles (all exactly 1).  On PoCL 3.1 (Zen 5)
 * it ran 0.23-0.85x the LINES pass's time (radix 8-15, forward and inverse, with and without
 * the filter load; 2026-12-24); a run-time Ns = 1 with group = j alone did not change it. */
#define IDS_COLS                                                                                 \
    const int c = col0 + get_global_id(0);                                                       \
    const int j = get_global_id(1);                                                              \
    const int group = j / Ns;                                                                    \
    const int k = j - group * Ns;
#define IDS_LINES                                                                                \
    const int c = col0 + get_global_id(1);                                                       \
    const int j = get_global_id(0);                                                              \
    const int group = (int)(((float)j + 0.5f) * (1.0f / (float)Ns));                             \
    const int k = j - group * Ns;
#define IDS_LINESK                                                                               \
    const int groups_ = stride / Ns;                                                             \
    const int line_ = get_global_id(1) / groups_;                                                \
    const int c = col0 + line_;                                                                  \
    const int group = get_global_id(1) - line_ * groups_;                                        \
    const int k = get_global_id(0);                                                              \
    const int j = group * Ns + k;
#define ELEMENT_COLS(n) ((size_t)(n) * C + c)
#define ELEMENT_LINES(n) ((size_t)c * N + (n))
#define ELEMENT_LINESK ELEMENT_LINES
#define IDS_LINES1                                                                               \
    const int c = col0 + get_global_id(1);                                                       \
    const int j = get_global_id(0);                                                              \
    const int group = j;                                                                         \
    const int k = 0;
#define ELEMENT_LINES1 ELEMENT_LINES
#define NS_COLS Ns
#define NS_LINES Ns
#define NS_LINESK Ns
#define NS_LINES1 1
#define TWIDDLES_COLS 1
#define TWIDDLES_LINES 1
#define TWIDDLES_LINESK 1
#define TWIDDLES_LINES1 0

/* COLS passes are the decimation-in-time Stockham pass (host order Ns = 1, R1, R1 R2, ...):
 * load j + t N / R, twiddle, butterfly, store idx + t Ns.  LINES passes are its transpose
 * (the DFT matrix is symmetric, so F = S_L ... S_1 = S_1^T ... S_L^T; host order reversed,
 * Ns = N / R_L first): load idx + t Ns, butterfly, twiddle, store j + t N / R.  Their stores
 * are contiguous in every pass and the one strided access (Ns = 1, stride R) is a load:
 * the DIT order would scatter its first pass's stores, which PoCL runs 2-3x slower. */
#define FROM_COLS(t) (j + (t) * stride)
#define TO_COLS(t) (idx + (t) * Ns)
#define TWIDDLE_FIRST_COLS 1
#define FROM_LINES(t) (idx + (t) * Ns)
#define TO_LINES(t) (j + (t) * stride)
#define TWIDDLE_FIRST_LINES 0
#define FROM_LINESK FROM_LINES
#define TO_LINESK TO_LINES
#define TWIDDLE_FIRST_LINESK 0
#define FROM_LINES1(t) (idx + (t))
#define TO_LINES1 TO_LINES
#define TWIDDLE_FIRST_LINES1 0

#define SIGN_fwd -1
#define SIGN_inv 1

#ifdef VARIANTS
#define V(R, DIR, LM, SM, L) STOCKHAM(stockham_##R##_##DIR##_##LM##_##SM##_##L, R, CAT(SIGN_, DIR), LM, SM, L)
VARIANTS
#else
STOCKHAM(stockham, RADIX, SIGN, LM, SM, LAYOUT)
#endif
