"""One solver iteration per EPI: the lfcl OpenCL engine against NumPy solvers, in one run.

Per EPI size, frame (K channels) and batch: milliseconds per EPI-iteration (median over
``--repeat`` rounds, each timing every solver in turn so the shared machine's noise hits
them alike; build and first call excluded and reported apart) for

* lfcl OpenCL (device-resident DORE, fused kernels) on the chosen device;
* the lfcl NumPy reference (numpy.fft);
* the same NumPy solver with scipy.fft (workers = cores) and with pyFFTW (threads = cores)
  as its FFT, where installed: the best CPU peer;

and the ratios lfcl / pyFFTW.  With lfcl's tight frame (``--frames tight``, the wedge of
``--slope`` px per dense row: 1.0 is the widest, the least to prune) the engine is also
timed with pruned transforms off (``opencl_unpruned``), side by side, and the fraction of
the along-x column transforms pruning keeps is reported; with ``--transposing`` also the
engine on (H, W) planes, a transpose inside every 2-D transform (``opencl_hw``: the layout
before the transpose-free LINES passes, kept for the fused GPU path).  Ends with one JSON
line of all figures.

    python bench/solver.py [--sizes 256x640,512x512] [--scales 3,4,5] [--batch 16] [--frames authors,tight]
                           [--transposing]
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


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--sizes", default="256x640,512x512")
    ap.add_argument("--scales", default="3,4,5")
    ap.add_argument("--batch", type=int, default=16)
    ap.add_argument("--iterations", type=int, default=4)
    ap.add_argument("--numpy-batch", type=int, default=4, help="EPIs for the (slower) NumPy solvers")
    ap.add_argument("--repeat", type=int, default=3, help="rounds; each times every solver in turn (medians)")
    ap.add_argument("--device")
    ap.add_argument("--frames", default="authors", help="authors, tight or both (comma-separated)")
    ap.add_argument("--slope", type=float, default=1.0, help="tight frame's wedge, px per dense row (0, 1]")
    ap.add_argument("--radix-limit", type=int, help="also time the engine with FFT plans of the fewest passes of "
                                                    "radix up to this, 0: the classic radix-8 plans (opencl_rN)")
    ap.add_argument("--transposing", action="store_true",
                    help="also time the engine on spatial (H, W) planes, with a transpose per 2-D "
                         "transform (the layout before the transpose-free passes; opencl_hw)")
    args = ap.parse_args(argv)
    from lfcl.device import device_label, get_queue
    from lfcl.engine import _Engine, device_filters
    from lfcl.reference import SolverOptions, solve
    from lfcl.shearlets import frame_spectra
    from lfcl.tightframe import directions_per_scale, tight_frame_spectra

    threads = os.cpu_count() or 1
    queue = get_queue(args.device)
    label = device_label(queue.device)
    peers = {"numpy": None}
    try:
        import scipy.fft as sfft

        class _Scipy:
            rfft2 = staticmethod(lambda x: sfft.rfft2(x, workers=threads))
            irfft2 = staticmethod(lambda x, s: sfft.irfft2(x, s=s, workers=threads))

        peers["scipy"] = _Scipy
    except ImportError:
        pass
    try:
        import pyfftw
        import pyfftw.interfaces.numpy_fft as pnf

        pyfftw.interfaces.cache.enable()
        pyfftw.config.NUM_THREADS = threads
        pyfftw.config.PLANNER_EFFORT = "FFTW_MEASURE"

        class _FFTW:
            rfft2 = staticmethod(lambda x: pnf.rfft2(x, threads=threads))
            irfft2 = staticmethod(lambda x, s: pnf.irfft2(x, s=s, threads=threads))

        peers["pyfftw"] = _FFTW
    except ImportError:
        pass
    print(f"device: {label}; NumPy peers with {threads} threads; float32; ms per EPI-iteration (DORE)")
    rows = []
    opts = SolverOptions(iterations=args.iterations)
    configs = [(size, j, frame) for frame in args.frames.split(",") for size in args.sizes.split(",")
               for j in (int(v) for v in args.scales.split(","))]
    for size, j, frame in configs:
        h, w = (int(v) for v in size.split("x"))
        if frame == "tight":  # the directions a plan with this wedge would use (lfcl.api.plan_spectra)
            dirs = tuple(directions_per_scale(j, max(1.0, args.slope * 2**j), 2.0))
            spectra = tight_frame_spectra(j, (h, w), args.slope, dirs)
        else:
            spectra = frame_spectra(j, (h, w))
        mask = np.zeros((h, w), np.float32)
        mask[(h - 4 * 2**j) // 2 :: 2**j][:5] = 1
        known = np.nonzero(mask[:, 0])[0]
        rng = np.random.default_rng(0)
        data = (rng.random((args.batch, h, w), dtype=np.float32) * mask)
        row = {"size": [h, w], "scales": j, "frame": frame, "K": spectra.channels, "batch": args.batch}
        t0 = time.perf_counter()
        engine = _Engine(queue, spectra, SolverOptions(iterations=1), "float32", mask[:, 0], known)
        engine.solve(data[:2], batch=2)
        row["opencl_setup_s"] = round(time.perf_counter() - t0, 3)
        engine = _Engine(queue, spectra, opts, "float32", mask[:, 0], known)
        engine.solve(data[:2], batch=2)
        engines = {"opencl": engine}
        if args.radix_limit is not None:
            name = f"opencl_r{args.radix_limit}"
            engines[name] = _Engine(queue, spectra, opts, "float32", mask[:, 0], known, max_radix=args.radix_limit)
            engines[name].solve(data[:2], batch=2)
        if args.transposing:
            engines["opencl_hw"] = _Engine(queue, spectra, opts, "float32", mask[:, 0], known, spatial="HW")
            engines["opencl_hw"].solve(data[:2], batch=2)
        if frame == "tight":
            engines["opencl_unpruned"] = _Engine(queue, spectra, opts, "float32", mask[:, 0], known, pruned=False)
            engines["opencl_unpruned"].solve(data[:2], batch=2)
            row["kept_columns"] = round(device_filters(queue.context, spectra, np.float32).kept_fraction, 3)
        nb = args.numpy_batch
        for peer in peers.values():
            solve(data[:nb], mask, spectra, SolverOptions(iterations=1), fft=peer)  # plans (same shapes), caches
        # every round times each solver in turn, so the shared machine's noise hits them alike
        times = {name: [] for name in [*engines, *peers]}
        for _ in range(args.repeat):
            for name, eng in engines.items():
                t0 = time.perf_counter()
                eng.solve(data, batch=args.batch)
                times[name].append((time.perf_counter() - t0) / (args.batch * args.iterations))
            for name, peer in peers.items():
                t0 = time.perf_counter()
                solve(data[:nb], mask, spectra, opts, fft=peer)
                times[name].append((time.perf_counter() - t0) / (nb * args.iterations))
        for name, t in times.items():
            row[f"{name}_ms"] = 1e3 * float(np.median(t))
        if "pyfftw_ms" in row:
            row["ratio_opencl_pyfftw"] = row["opencl_ms"] / row["pyfftw_ms"]
        rows.append(row)
        extra = (f"  unpruned {row['opencl_unpruned_ms']:7.1f} (kept {row['kept_columns']})"
                 if "opencl_unpruned_ms" in row else "")
        if args.radix_limit is not None:
            key = f"opencl_r{args.radix_limit}_ms"
            extra += f"  radix<={args.radix_limit} {row[key]:7.1f} ({row[key] / row['opencl_ms']:.2f}x)"
        if args.transposing:
            extra += f"  (H, W) planes {row['opencl_hw_ms']:7.1f} ({row['opencl_hw_ms'] / row['opencl_ms']:.2f}x)"
        print(f"{h}x{w} J={j} {frame} K={spectra.channels:3d}: opencl {row['opencl_ms']:7.1f}{extra}  "
              f"numpy {row['numpy_ms']:7.1f}  "
              f"scipy {row.get('scipy_ms', float('nan')):7.1f}  pyfftw {row.get('pyfftw_ms', float('nan')):7.1f}  "
              f"ratio opencl/pyfftw {row.get('ratio_opencl_pyfftw', float('nan')):.2f}  "
              f"(setup {row['opencl_setup_s']} s)",
              flush=True)
    print(json.dumps({"bench": "solver", "device": label, "threads": threads, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
