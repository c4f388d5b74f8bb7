"""One solver iteration per EPI: the lfcl OpenCL engine against NumPy solvers, in one run.

Per EPI size, frame (K channels) and batch: milliseconds per EPI-iteration (median over
``--repeat`` rounds, each timing every solver in turn so the shared machine's noise hits
them alike; build and first call excluded and reported apart) for

* lfcl OpenCL (device-resident DORE, fused kernels) on the chosen device;
* the lfcl NumPy reference (numpy.fft);
* the same NumPy solver with scipy.fft (workers = cores) and with pyFFTW (threads = cores)
  as its FFT, where installed: the best CPU peer;

and the ratios lfcl / pyFFTW.  Ends with one JSON line of all figures.

    python bench/solver.py [--sizes 256x640,512x512] [--scales 3,4,5] [--batch 16]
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
    args = ap.parse_args(argv)
    from lfcl.device import device_label, get_queue
    from lfcl.engine import _Engine
    from lfcl.reference import SolverOptions, solve
    from lfcl.shearlets import frame_spectra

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
    for size in args.sizes.split(","):
        h, w = (int(v) for v in size.split("x"))
        for j in (int(v) for v in args.scales.split(",")):
            spectra = frame_spectra(j, (h, w))
            mask = np.zeros((h, w), np.float32)
            mask[(h - 4 * 2**j) // 2 :: 2**j][:5] = 1
            known = np.nonzero(mask[:, 0])[0]
            rng = np.random.default_rng(0)
            data = (rng.random((args.batch, h, w), dtype=np.float32) * mask)
            row = {"size": [h, w], "scales": j, "K": spectra.channels, "batch": args.batch}
            t0 = time.perf_counter()
            engine = _Engine(queue, spectra, SolverOptions(iterations=1), "float32", mask[:, 0], known)
            engine.solve(data[:2], batch=2)
            row["opencl_setup_s"] = round(time.perf_counter() - t0, 3)
            engine = _Engine(queue, spectra, opts, "float32", mask[:, 0], known)
            engine.solve(data[:2], batch=2)
            nb = args.numpy_batch
            for peer in peers.values():
                solve(data[:nb], mask, spectra, SolverOptions(iterations=1), fft=peer)  # plans (same shapes), caches
            # every round times each solver in turn, so the shared machine's noise hits them alike
            times = {name: [] for name in ["opencl", *peers]}
            for _ in range(args.repeat):
                t0 = time.perf_counter()
                engine.solve(data, batch=args.batch)
                times["opencl"].append((time.perf_counter() - t0) / (args.batch * args.iterations))
                for name, peer in peers.items():
                    t0 = time.perf_counter()
                    solve(data[:nb], mask, spectra, opts, fft=peer)
                    times[name].append((time.perf_counter() - t0) / (nb * args.iterations))
            for name, t in times.items():
                row[f"{name}_ms"] = 1e3 * float(np.median(t))
            if "pyfftw_ms" in row:
                row["ratio_opencl_pyfftw"] = row["opencl_ms"] / row["pyfftw_ms"]
            rows.append(row)
            print(f"{h}x{w} J={j} K={spectra.channels:3d}: opencl {row['opencl_ms']:7.1f}  "
                  f"numpy {row['numpy_ms']:7.1f}  "
                  f"scipy {row.get('scipy_ms', float('nan')):7.1f}  pyfftw {row.get('pyfftw_ms', float('nan')):7.1f}  "
                  f"ratio opencl/pyfftw {row.get('ratio_opencl_pyfftw', float('nan')):.2f}  "
                  f"(setup {row['opencl_setup_s']} s)",
                  flush=True)
    print(json.dumps({"bench": "solver", "device": label, "threads": threads, "rows": rows}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
