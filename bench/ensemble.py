"""The two frames of ``best``'s ensemble scored apart and mixed, from one solve of each per band.

``best`` (guided) solves each band or window with the authors' frame and with lfcl's tight
frame and takes the mean of the two solves.  This bench caches each member's solve by its
input and scores the output with the authors' solve weighted ``w`` and the tight frame's
``1 - w`` (``--weights``: 0.5 is ``best``; 1 the authors' frame alone, 0 the tight frame
alone, each at ``best``'s iterations).  Every weight after the first reuses the cached solves,
so a band costs one ``best`` run.  Bands: ``bench/keep.py``'s (``scene:rate``,
``band/scene/y0:rate``, ``column/j:rate``).  What it found (README "What the guide changes",
"Two frames"): which member is better depends on the scene, not on the frame's scales J.

    python bench/ensemble.py                       # five central rate >= 4 bands
    python bench/ensemble.py --cases band/stanford_amethyst_row00/240:8,column/3:4 --out bench/out/ens.json
"""

from __future__ import annotations

import argparse
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from keep import load  # noqa: E402
from quality import score, write_cases  # noqa: E402
from tradeoff import DATA  # noqa: E402

import lfcl  # noqa: E402
import lfcl.pipeline  # noqa: E402

WEIGHTS = "0.5,1,0,0.75,0.25"
_SOLVE_WITH = lfcl.pipeline.RowPass._solve_with
_CACHE: dict[tuple, np.ndarray] = {}
_WEIGHT = [0.5]  # the authors' solve's weight in the mix now scored


def _key(block, member: int, channels: int) -> tuple:
    digest = hashlib.sha1(np.ascontiguousarray(block.data).tobytes())
    for part in block.guidance or ():
        digest.update(np.ascontiguousarray(part).tobytes())
    return digest.hexdigest(), member, channels


def mixed_solve(self, block) -> np.ndarray:
    """RowPass.solve with each member's solve cached and the two mixed by the weight now scored."""
    members = self.spectra if isinstance(self.spectra, list) else [self.spectra]
    solved = []
    for i, spectra in enumerate(members):
        key = _key(block, i, spectra.channels)
        if key not in _CACHE:
            _CACHE[key] = _SOLVE_WITH(self, spectra, block)
        solved.append(_CACHE[key])
    if len(solved) == 1:
        return solved[0].copy()
    w = _WEIGHT[0]
    return w * solved[0] + (1 - w) * solved[1]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="synthetic:4,hci_backgammon_row4:4,lytro_2067_row05:4,hci_tower_row4:4,"
                                       "stanford_amethyst_row00:8")
    ap.add_argument("--weights", default=WEIGHTS, help="the authors' solve's weights, comma-separated (0.5: best)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "ensemble.json")
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"{DATA} not found: this bench needs ../shared/data", file=sys.stderr)
        return 1
    weights = [float(w) for w in args.weights.split(",")]
    lfcl.pipeline.RowPass.solve = mixed_solve
    started = time.perf_counter()
    cases = []
    for case in args.cases.split(","):
        truth, disparity, maps = load(case)
        rate = int(case.rsplit(":", 1)[1])
        _CACHE.clear()
        row: dict = {"case": case, "psnr": {}, "seconds": {}}
        for w in weights:
            _WEIGHT[0] = w
            t0 = time.perf_counter()
            info = lfcl.reconstruct_with_info(truth[::rate], rate, disparity=disparity, disparity_maps=maps,
                                              quality="best")
            row["psnr"][f"{w:g}"] = score(info.views, truth, rate)["psnr_mean"]
            row["seconds"][f"{w:g}"] = round(time.perf_counter() - t0, 1)  # later weights: cached solves
            row.setdefault("device", info.device)
            row.setdefault("frames", {k: v for k, v in info.details.items() if "band" in k or "window" in k})
        print(f"{case:<40} " + " ".join(f"w={k} {v:6.3f}" for k, v in row["psnr"].items()), flush=True)
        cases.append(row)
        write_cases(args.out, cases, started, weights=args.weights)  # partial results survive
    return 0


if __name__ == "__main__":
    sys.exit(main())
