"""One process against Dask workers on this machine, and where the time goes.

A synthetic row (9 inputs of 256 x 512, x4, PNG) is reconstructed by the command line
in-process, with ``--workers 1`` and with ``--workers 2`` (each worker one thread, PoCL
with cores / workers threads), the same bands of rows each time; reported: wall seconds,
the manifest's time split (reading and preparing bands in the client, writing them, the
workers' solve time, waiting) and whether the outputs are bit-identical.  On 2 cores two
workers cannot be faster than one process using both cores: the figures say what the
overhead is, so that a user can judge how a run scales to machines with more cores or GPUs.

    python bench/workers.py [--band-rows 16] [--quality balanced]

Output: bench/out/workers.json.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from lfcl.io import write_image  # noqa: E402
from lfcl.synthetic import make_scene  # noqa: E402

OUT = ROOT / "bench" / "out"


def digest(folder: Path) -> str:
    h = hashlib.sha1()
    for f in sorted(folder.glob("*.png")):
        h.update(f.read_bytes())
    return h.hexdigest()


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--band-rows", default="16")
    ap.add_argument("--quality", default="balanced")
    args = ap.parse_args(argv)
    src = OUT / "workers_inputs"
    if not src.is_dir():
        scene = make_scene(height=256, width=512, disparities=(0.0, 1.5, 3.0), seed=31)
        src.mkdir(parents=True)
        for k in range(9):
            write_image(src / f"{k:04d}.png", np.rint(scene.render(float(k)) * 255).astype(np.uint8))
    lfcl = [sys.executable, "-c", "import sys; from lfcl.cli import main; sys.exit(main(sys.argv[1:]))"]
    results = {}
    for name, extra in (("one process", []), ("1 worker", ["--workers", "1"]), ("2 workers", ["--workers", "2"])):
        dst = OUT / "workers_out"
        shutil.rmtree(dst, ignore_errors=True)
        cmd = lfcl + ["reconstruct", str(src), "-o", str(dst), "--rate", "4", "--disparity", "0", "3",
                      "--quality", args.quality, "--band-rows", args.band_rows, "--quiet"] + extra
        t0 = time.perf_counter()
        proc = subprocess.run(cmd, capture_output=True, text=True)
        wall = time.perf_counter() - t0
        manifest = json.loads((dst / "manifest.json").read_text()) if proc.returncode == 0 else {}
        results[name] = {"rc": proc.returncode, "wall_seconds": round(wall, 1), "job_seconds": manifest.get("seconds"),
                         "details": manifest.get("details"), "digest": digest(dst) if proc.returncode == 0 else None,
                         "stderr_tail": proc.stderr[-600:]}
        print(f"{name:12s} rc {proc.returncode}  wall {wall:6.1f} s  job {manifest.get('seconds')} s  "
              f"{manifest.get('details')}", flush=True)
    digests = {r["digest"] for r in results.values()}
    results["identical"] = len(digests) == 1 and None not in digests
    print("outputs bit-identical:", results["identical"])
    (OUT / "workers.json").write_text(json.dumps(results, indent=1))
    shutil.rmtree(OUT / "workers_out", ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
