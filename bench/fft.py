"""Batched real 2-D FFT: lfcl's OpenCL kernels against the CPU peers, in one run.

Per EPI-like size and batch: microseconds per real (H, W) transform for

* lfcl OpenCL: the solver's transform (pairs of real EPIs as one planar complex transform,
  spectrum left in the transposed layout), and the public ``lfcl.fft.rfft2`` (NumPy layout,
  with its conversion pass);
* numpy.fft.rfft2 (the NumPy reference's FFT), scipy.fft.rfft2 (workers = cores) and
  pyFFTW (FFTW_MEASURE, threads = cores), float32, where installed;

medians of ``--repeat`` runs, and the ratios to FFTW.  Program build and first-call
planning are timed separately.  Ends with one JSON line of all figures.

    python bench/fft.py [--sizes 256x640,512x512] [--batches 8,64] [--repeat 7]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))


def median_time(fn, repeat: int, finish=lambda: None) -> float:
    fn()
    finish()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        finish()
        times.append(time.perf_counter() - t0)
    return float(np.median(times))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="256x640,512x512,96x600")
    ap.add_argument("--batches", default="8,64")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--device")
    args = ap.parse_args(argv)
    import pyopencl.array as cla

    from lfcl import fft
    from lfcl.device import device_label, get_queue

    threads = os.cpu_count() or 1
    queue = get_queue(args.device)
    label = device_label(queue.device)
    print(f"device: {label}; CPU peers with {threads} threads; float32; us per real 2-D transform (median of {args.repeat})")
    try:
        import scipy.fft as sfft
    except ImportError:
        sfft = None
    try:
        import pyfftw
    except ImportError:
        pyfftw = None
    rows = []
    header = f"{'size':>9} {'batch':>5} | {'lfcl solver':>11} {'lfcl rfft2':>10} {'numpy':>8} {'scipy':>8} {'FFTW':>8} | lfcl/FFTW"
    print(header)
    for size in args.sizes.split(","):
        h, w = (int(v) for v in size.split("x"))
        for batch in (int(b) for b in args.batches.split(",")):
            batch += batch % 2
            x = np.random.default_rng(0).random((batch, h, w), dtype=np.float32)
            t0 = time.perf_counter()
            plan = fft.pair_plan(queue.context, (h, w), np.float32)
            xd = cla.to_device(queue, x)
            work = cla.empty_like(xd)
            out = cla.empty_like(xd)
            plan.forward(queue, xd.data, work.data, batch // 2, out=out.data)
            queue.finish()
            first_call = time.perf_counter() - t0
            row = {"size": [h, w], "batch": batch, "first_call_s": round(first_call, 3)}
            row["lfcl_solver_us"] = 1e6 / batch * median_time(
                lambda: plan.forward(queue, xd.data, work.data, batch // 2, out=out.data), args.repeat, queue.finish)
            row["lfcl_rfft2_us"] = 1e6 / batch * median_time(lambda: fft.rfft2(xd), args.repeat, queue.finish)
            row["numpy_us"] = 1e6 / batch * median_time(lambda: np.fft.rfft2(x), max(3, args.repeat // 2))
            if sfft is not None:
                row["scipy_us"] = 1e6 / batch * median_time(lambda: sfft.rfft2(x, workers=threads), args.repeat)
            if pyfftw is not None:
                a = pyfftw.empty_aligned((batch, h, w), "float32")
                a[:] = x
                o = pyfftw.empty_aligned((batch, h, w // 2 + 1), "complex64")
                t0 = time.perf_counter()
                plan_fftw = pyfftw.FFTW(a, o, axes=(1, 2), flags=("FFTW_MEASURE",), threads=threads)
                row["fftw_plan_s"] = round(time.perf_counter() - t0, 3)
                row["fftw_us"] = 1e6 / batch * median_time(plan_fftw, args.repeat)
                row["ratio_lfcl_fftw"] = row["lfcl_solver_us"] / row["fftw_us"]
            rows.append(row)
            print(f"{h:>4}x{w:<4} {batch:>5} | {row['lfcl_solver_us']:11.0f} {row['lfcl_rfft2_us']:10.0f} "
                  f"{row['numpy_us']:8.0f} {row.get('scipy_us', float('nan')):8.0f} {row.get('fftw_us', float('nan')):8.0f} | "
                  f"{row.get('ratio_lfcl_fftw', float('nan')):.2f}  (first call {row['first_call_s']} s)")
    print(json.dumps({"bench": "fft", "device": label, "threads": threads, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
