"""Batched real 2-D FFT: lfcl's OpenCL kernels against the CPU peers, in one run.

Per EPI-like size and batch: microseconds per real (H, W) transform for

* lfcl OpenCL: the solver's transform (pairs of real EPIs as one planar complex transform,
  spectrum left in the transposed layout), timed two ways: ``streamed``, ``--stream`` calls
  queued before one ``finish`` (how the solver drives it: the queue never drains), and
  ``single``, one call and ``finish`` (adds PoCL's wake-up and synchronisation latency,
  ~0.1-2 ms per finish); and the public ``lfcl.fft.rfft2`` (NumPy layout, with its
  conversion passes, single call);
* numpy.fft.rfft2 (the NumPy reference's FFT), scipy.fft.rfft2 (workers = cores) and
  pyFFTW (FFTW_MEASURE, threads = cores), float32, where installed;

medians of ``--repeat`` rounds (each round times every candidate in turn, so noise from
the shared machine hits them alike), and the ratios to FFTW (FFTW runs in the calling thread, so
it has no queue latency: its single and streamed times are the same).  Program build and first-call
planning are timed separately.  Ends with one JSON line of all figures.

Also the solver's CPU layout (``lfcl_wh_streamed``): the same transform of planes stored
(W, H) with no transpose (``PairFFT2D(spatial="WH")``: a 2-D FFT of the stored array in its
natural layout), against FFTW on those (W, H) arrays (``fftw_wh``).

``--radices 0,64`` adds, side by side, the streamed transform with the fewest passes of
radix up to each limit (generated composite butterflies, :mod:`lfcl.butterflies`; 0: the
classic radix-8/4/2/12/15/5/3 plans; the CPU default is radix <= 16).

    python bench/fft.py [--sizes 256x640,512x512] [--batches 8,64] [--repeat 7] [--radices 16,64]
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


def median_times(fns: dict, repeat: int) -> dict:
    """Median seconds per call of each ``name: (fn, finish, calls)``, the candidates timed
    in turn within every repeat, so that the machine's noise hits them alike (the ratios
    are what this bench reports); each timing follows an untimed call of the same
    candidate, so none pays for the others having evicted its data from the caches."""
    times = {name: [] for name in fns}
    for fn, finish, _calls in fns.values():  # warm-up
        fn()
        finish()
    for _ in range(repeat):
        for name, (fn, finish, calls) in fns.items():
            fn()  # untimed: each candidate starts with its own data in cache, as in a loop of its own
            finish()
            t0 = time.perf_counter()
            for _ in range(calls):
                fn()
            finish()
            times[name].append((time.perf_counter() - t0) / calls)
    return {name: float(np.median(t)) for name, t in times.items()}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="256x640,512x512,96x600")
    ap.add_argument("--batches", default="8,64")
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--stream", type=int, default=8, help="calls queued per finish for the streamed time")
    ap.add_argument("--device")
    ap.add_argument("--radices", default="", help="radix limits to compare (fewest passes), e.g. 16,64")
    args = ap.parse_args(argv)
    import pyopencl.array as cla

    from lfcl import fft
    from lfcl.device import device_label, get_queue

    threads = os.cpu_count() or 1
    queue = get_queue(args.device)
    label = device_label(queue.device)
    print(f"device: {label}; CPU peers with {threads} threads; float32; "
          f"us per real 2-D transform (median of {args.repeat})")
    try:
        import scipy.fft as sfft
    except ImportError:
        sfft = None
    try:
        import pyfftw
    except ImportError:
        pyfftw = None
    rows = []
    header = (f"{'size':>9} {'batch':>5} | {'streamed':>8} {'single':>8} {'rfft2':>8} {'numpy':>8} {'scipy':>8} "
              f"{'FFTW':>8} | streamed/FFTW single/FFTW")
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
            # the candidates bind this iteration's arrays as defaults (timed within the iteration)
            def forward(plan=plan, xd=xd, work=work, out=out, pairs=batch // 2):
                plan.forward(queue, xd.data, work.data, pairs, out=out.data)

            def nothing():
                return None

            fns = {
                "lfcl_streamed": (forward, queue.finish, args.stream),
                "lfcl_single": (forward, queue.finish, 1),
                "lfcl_rfft2": (lambda xd=xd: fft.rfft2(xd), queue.finish, 1),
                "numpy": (lambda x=x: np.fft.rfft2(x), nothing, 1),
            }
            # the solver's layout on CPUs: planes stored (W, H), no transpose (a 2-D FFT of the
            # stored (W, H) array in its natural layout), against FFTW on the same arrays
            plan_wh = fft.pair_plan(queue.context, (h, w), np.float32, spatial="WH")
            xt = np.ascontiguousarray(x.transpose(0, 2, 1))
            xtd = cla.to_device(queue, xt)
            plan_wh.forward(queue, xtd.data, work.data, batch // 2, out=out.data)

            def forward_wh(plan=plan_wh, xd=xtd, work=work, out=out, pairs=batch // 2):
                plan.forward(queue, xd.data, work.data, pairs, out=out.data)

            fns["lfcl_wh_streamed"] = (forward_wh, queue.finish, args.stream)
            for limit in (int(v) for v in args.radices.split(",") if v):
                alt = fft.pair_plan(queue.context, (h, w), np.float32, max_radix=limit)
                alt.forward(queue, xd.data, work.data, batch // 2, out=out.data)
                row[f"radices_{limit}"] = [alt.along_t.radices, alt.along_x.radices]

                def forward_alt(alt=alt, xd=xd, work=work, out=out, pairs=batch // 2):
                    alt.forward(queue, xd.data, work.data, pairs, out=out.data)

                fns[f"lfcl_streamed_r{limit}"] = (forward_alt, queue.finish, args.stream)
            row["radices"] = [plan.along_t.radices, plan.along_x.radices]
            if sfft is not None:
                fns["scipy"] = (lambda x=x: sfft.rfft2(x, workers=threads), nothing, 1)
            if pyfftw is not None:
                a = pyfftw.empty_aligned((batch, h, w), "float32")
                a[:] = x
                o = pyfftw.empty_aligned((batch, h, w // 2 + 1), "complex64")
                t0 = time.perf_counter()
                plan_fftw = pyfftw.FFTW(a, o, axes=(1, 2), flags=("FFTW_MEASURE",), threads=threads)
                row["fftw_plan_s"] = round(time.perf_counter() - t0, 3)
                fns["fftw"] = (plan_fftw, nothing, 1)
                at = pyfftw.empty_aligned((batch, w, h), "float32")
                at[:] = xt
                ot = pyfftw.empty_aligned((batch, w, h // 2 + 1), "complex64")
                fns["fftw_wh"] = (pyfftw.FFTW(at, ot, axes=(1, 2), flags=("FFTW_MEASURE",), threads=threads),
                                  nothing, 1)
            for name, seconds in median_times(fns, args.repeat).items():
                row[f"{name}_us"] = 1e6 / batch * seconds
            if "fftw_us" in row:
                row["ratio_streamed_fftw"] = row["lfcl_streamed_us"] / row["fftw_us"]
                row["ratio_single_fftw"] = row["lfcl_single_us"] / row["fftw_us"]
                row["ratio_wh_fftw_wh"] = row["lfcl_wh_streamed_us"] / row["fftw_wh_us"]
            rows.append(row)
            nan = float("nan")
            print(f"{h:>4}x{w:<4} {batch:>5} | {row['lfcl_streamed_us']:8.0f} {row['lfcl_single_us']:8.0f} "
                  f"{row['lfcl_rfft2_us']:8.0f} {row['numpy_us']:8.0f} {row.get('scipy_us', nan):8.0f} "
                  f"{row.get('fftw_us', nan):8.0f} | {row.get('ratio_streamed_fftw', nan):13.2f} "
                  f"{row.get('ratio_single_fftw', nan):11.2f}  (first call {row['first_call_s']} s)")
            print(f"          (W, H) planes, no transpose (the solver's): "
                  f"streamed {row['lfcl_wh_streamed_us']:8.0f} us, "
                  f"FFTW on (W, H) {row.get('fftw_wh_us', nan):8.0f} us: {row.get('ratio_wh_fftw_wh', nan):.2f}x")
            for key in [k for k in row if k.startswith("lfcl_streamed_r")]:
                limit = key[len("lfcl_streamed_r"):-3]
                print(f"          radix <= {limit} {row['radices_' + limit]}: streamed {row[key]:8.0f} us, "
                      f"{row[key] / row['lfcl_streamed_us']:.2f}x the default {row['radices']}")
    print(json.dumps({"bench": "fft", "device": label, "threads": threads, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
