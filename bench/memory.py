"""Bounded memory on light fields larger than we want to hold: peak RSS against the cap.

Two synthetic light fields (layered scenes, lfcl.synthetic), inputs written as PNG:

* a row like the ICME 2018 DSLF challenge's: 25 inputs of 1280 x 720 -> 193 views (x8);
* a grid: 5 x 5 inputs of 1024 x 1024 -> 17 x 17 views (x4).

Each is reconstructed by the command line (a subprocess, so its whole process is measured)
with ``--memory CAP``; reported: the peak resident memory (the kernel's, from
``getrusage`` of the child: the interpreter, NumPy, the OpenCL runtime and everything
lfcl allocates, PoCL's device buffers included), the band height the budget gave, and the
wall time.  ``--rows`` runs a band of image rows only, to keep the time down.

    python bench/memory.py [--cap 2GB] [--which row,grid] [--rows 0:720] [--quality fast]

Output: bench/out/memory.json.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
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


def write_row(folder: Path) -> None:
    scene = make_scene(height=720, width=1280, disparities=(0.0, 1.0, 2.0), seed=21)
    folder.mkdir(parents=True, exist_ok=True)
    for k in range(25):
        write_image(folder / f"{k:04d}.png", np.rint(scene.render(float(k)) * 255).astype(np.uint8))


def write_grid(folder: Path) -> None:
    scene = make_scene(height=1024, width=1024, disparities=(0.0, 0.5, 1.0), seed=22)
    folder.mkdir(parents=True, exist_ok=True)
    for i in range(5):
        for j in range(5):
            image = np.rint(scene.render(float(j), float(i)) * 255).astype(np.uint8)
            write_image(folder / f"{i * 5 + j:03d}.png", image)


def run(cmd: list[str]) -> dict:
    t0 = time.perf_counter()
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    proc = subprocess.run(cmd, capture_output=True, text=True)
    after = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    return {"rc": proc.returncode, "seconds": round(time.perf_counter() - t0, 1),
            "child_peak_rss_bytes": after * 1024 if after > before else None, "stderr_tail": proc.stderr[-1500:]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cap", default="2GB")
    ap.add_argument("--which", default="row,grid")
    ap.add_argument("--rows", help="a band Y0:Y1 of image rows (default: the whole images)")
    ap.add_argument("--quality", default="balanced")
    args = ap.parse_args(argv)
    OUT.mkdir(parents=True, exist_ok=True)
    results = {}
    lfcl = [sys.executable, "-c", "import sys; from lfcl.cli import main; sys.exit(main(sys.argv[1:]))"]
    band = ["--rows", args.rows] if args.rows else []
    for which in args.which.split(","):
        src = OUT / f"memory_{which}_inputs"
        if not src.is_dir():
            (write_row if which == "row" else write_grid)(src)
        dst = OUT / f"memory_{which}_out"
        shutil.rmtree(dst, ignore_errors=True)
        if which == "row":
            cmd = lfcl + ["reconstruct", str(src), "-o", str(dst), "--rate", "8", "--disparity", "0", "2"]
        else:
            cmd = lfcl + ["reconstruct", str(src), "-o", str(dst), "--grid", "5x5", "--rate", "4",
                          "--disparity", "0", "1", "--disparity-v", "0", "1"]
        cmd += ["--memory", args.cap, "--quality", args.quality, "--quiet"] + band
        print(" ".join(cmd[3:]), flush=True)
        r = run(cmd)
        manifest = json.loads((dst / "manifest.json").read_text()) if (dst / "manifest.json").is_file() else {}
        r.update(cap=args.cap, views=len(manifest.get("views", [])), memory=manifest.get("memory"),
                 device=manifest.get("device"))
        results[which] = r
        print(f"  {which}: rc {r['rc']}, {r['views']} views, {r['seconds']} s, peak RSS "
              f"{(r['child_peak_rss_bytes'] or 0) / 1e6:.0f} MB (cap {args.cap}); {r['memory']}", flush=True)
        if r["rc"]:
            print(r["stderr_tail"], file=sys.stderr)
        shutil.rmtree(dst, ignore_errors=True)  # hundreds of MB of images
        (OUT / "memory.json").write_text(json.dumps(results, indent=1))
    return 0


if __name__ == "__main__":
    os.environ.setdefault("PYTHONUNBUFFERED", "1")
    sys.exit(main())
