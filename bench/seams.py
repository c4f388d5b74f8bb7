"""Do the seams of frames fitted per window along x show?  Error next to the core boundaries
against everywhere else, band frames against windows, on one case of bench/tradeoff.py.

    python bench/seams.py                                   # Tower x2, 32 central rows
    python bench/seams.py --case hci_tower_row4:4 --near 16

Prints and writes (bench/out/seams.json) the mean absolute error of the left-out views (8-bit
levels) within ``--near`` px of every core boundary and elsewhere, for both fits, with the
bench's maps.  A seam that showed would raise the windows' error near the boundaries over the
band frames' there while leaving it equal elsewhere.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from tradeoff import load_case  # noqa: E402

import lfcl  # noqa: E402
from lfcl.windowframes import window_cores, window_margin  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--case", default="hci_tower_row4:2", help="scene:rate (as bench/tradeoff.py)")
    ap.add_argument("--rows", type=int, default=32)
    ap.add_argument("--near", type=int, default=16, help="px either side of a core boundary")
    args = ap.parse_args(argv)
    scene, rate = args.case.split(":")
    truth, disparity, maps = load_case(scene, int(rate), args.rows)
    inputs = truth[:: int(rate)]
    left_out = [k for k in range(len(truth)) if k % int(rate)]
    width = truth.shape[2]
    boundaries = [b for _, b in window_cores(width, margin=window_margin(disparity))[:-1]]
    near = np.zeros(width, bool)
    for b in boundaries:
        near[max(0, b - args.near) : b + args.near] = True
    result: dict = {"case": args.case, "rows": args.rows, "boundaries": boundaries, "near_px": args.near}
    for fit in ("band", "window"):
        info = lfcl.reconstruct_with_info(inputs, int(rate), disparity=disparity, frame_fit=fit,
                                          disparity_maps=maps["estimated"])
        err = np.abs(info.views[left_out].astype(np.float64) - truth[left_out].astype(np.float64))
        per_column = err.mean(axis=(0, 1, 3))
        result[fit] = {"mae_near": round(float(per_column[near].mean()), 4),
                       "mae_elsewhere": round(float(per_column[~near].mean()), 4),
                       "windows_per_scales": info.details.get("windows_per_scales")}
        print(f"{fit:>6}: MAE within {args.near} px of the core boundaries {result[fit]['mae_near']:.3f}, "
              f"elsewhere {result[fit]['mae_elsewhere']:.3f}  {info.details.get('windows_per_scales', '')}")
    out = ROOT / "bench" / "out"
    out.mkdir(parents=True, exist_ok=True)
    (out / "seams.json").write_text(json.dumps(result, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
