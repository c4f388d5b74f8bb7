/* lfcl transposes between the two FFT axes: real planes (planes, R, C) -> (planes, C, R).
 * -D TILE=... (the local tile's side, GPUs) and -D REAL=float|double, from lfcl/programs.py.
 * A launch may cover only some rows or columns (a global offset, multiples of TILE): the
 * pruned transforms of lfcl/fft.py transpose just the columns a filter keeps. */

#include "precision.cl"

#ifndef TILE
#error "TILE must be defined by the host (lfcl/programs.py)"
#endif

/* Real planes (planes, R, C) -> (planes, C, R) through a TILE x (TILE + 1) local tile. */
__kernel void transpose(__global const real_t *restrict in, __global real_t *restrict out, const int R,
                        const int C)
{
    __local real_t tile[TILE][TILE + 1];
    const size_t base = (size_t)get_global_id(2) * (size_t)R * (size_t)C;
    const int lx = get_local_id(0), ly = get_local_id(1);
    const int c0 = get_global_id(0) - lx, r0 = get_global_id(1) - ly; /* honours a global offset */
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


/* A block of real planes (planes, R, C) set to zero: work-item (c, r, plane); a launch covers
 * one range of rows or of columns (a global offset), for the pruned inverse's skipped columns. */
__kernel void zero_block(__global real_t *restrict out, const int R, const int C)
{
    const size_t base = (size_t)get_global_id(2) * (size_t)R * (size_t)C;
    out[base + (size_t)get_global_id(1) * C + get_global_id(0)] = (real_t)0;
}
