"""The two frames of ``best``'s ensemble scored apart and mixed, from one solve of each per band.

``best`` (guided) solves each band or window with the authors' frame and with lfcl's tight
frame and takes the mean of the two solves, or weights the authors' ``ENSEMBLE_STRAY_WEIGHT``
where the tight frame's solve strays from the trusted render ``ENSEMBLE_STRAY`` times more
(:func:`lfcl.pipeline.ensemble_choice`).  This bench caches each member's solve by its input
and scores the output with the authors' solve weighted ``w`` and the tight frame's ``1 - w``
(``--weights``: 1 the authors' frame alone, 0 the tight frame alone, each at ``best``'s
iterations; "stray": ``best``'s choice; "stray:W": the same with the authors' weight W where
the rule fires), and records each block's strays
(:func:`lfcl.pipeline.render_stray`, authors / tight).  Every weight after the first reuses
the cached solves, so a band costs one ``best`` run.  Bands: ``bench/keep.py``'s
(``scene:rate``, ``band/scene/y0:rate``, ``column/j:rate``).  What it found (README "What the
guide changes", "Two frames"): which member is better depends on the scene, not on the
frame's scales J; where the tight frame strays much further from the render it is the worse,
though the mean can still beat the better member there.

    python bench/ensemble.py                       # five central rate >= 4 bands
    python bench/ensemble.py --cases band/stanford_amethyst_row00/752:8 --weights stray,0.5,1,0,stray:1
    python bench/ensemble.py --cases band/stanford_amethyst_row00/240:8,column/3:4 --out bench/out/ens.json
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from keep import input_digest, load  # noqa: E402
from quality import score, write_cases  # noqa: E402
from tradeoff import DATA  # noqa: E402

import lfcl  # noqa: E402
import lfcl.pipeline  # noqa: E402

WEIGHTS = "stray,0.5,1,0,0.75,0.25"
_SOLVE_WITH = lfcl.pipeline.RowPass._solve_with
_CACHE: dict[tuple, np.ndarray] = {}
_WEIGHT: list = ["stray"]  # the authors' solve's weight in the mix now scored, or "stray"
_STRAYS: list = []  # (J, authors' stray, tight frame's stray) per block of the first weight's run
_WEIGHTS_RUN: list = ["stray"]  # the first weight scored: the run that solves


def mixed_solve(self, block) -> np.ndarray:
    """RowPass.solve with each member's solve cached and the two mixed by the weight now scored."""
    members = self.spectra if isinstance(self.spectra, list) else [self.spectra]
    solved = []
    for i, spectra in enumerate(members):
        key = (input_digest(block.data, block.guidance), i, spectra.channels)
        if key not in _CACHE:
            _CACHE[key] = _SOLVE_WITH(self, spectra, block)
        solved.append(_CACHE[key])
    if len(solved) == 1:
        return solved[0].copy()
    w = _WEIGHT[0]
    first_run, by_rule = w == _WEIGHTS_RUN[0], isinstance(w, str)
    strays = None
    if block.guidance is not None and (first_run or by_rule):
        strays = [lfcl.pipeline.render_stray(s, block.guidance, self.plan) for s in solved]
        if first_run:
            _STRAYS.append([self.plan.scales] + strays)
    if by_rule:  # "stray" (best's choice) or "stray:W" (W the authors' weight where it fires)
        first = float(w.split(":")[1]) if ":" in w else lfcl.pipeline.ENSEMBLE_STRAY_WEIGHT
        return lfcl.pipeline.ensemble_choice(solved, strays is not None and lfcl.pipeline.stray_fires(strays), first)
    return w * solved[0] + (1 - w) * solved[1]


def _label(w) -> str:
    return w if isinstance(w, str) else f"{w:g}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default="synthetic:4,hci_backgammon_row4:4,lytro_2067_row05:4,hci_tower_row4:4,"
                                       "stanford_amethyst_row00:8")
    ap.add_argument("--weights", default=WEIGHTS,
                    help="the authors' solve's weights, comma-separated (0.5: the mean; stray: best's choice; "
                         "stray:W: W the authors' weight where the rule fires)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "ensemble.json")
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"{DATA} not found: this bench needs ../shared/data", file=sys.stderr)
        return 1
    weights = [w if w.startswith("stray") else float(w) for w in args.weights.split(",")]
    _WEIGHTS_RUN[:] = weights[:1]
    lfcl.pipeline.RowPass.solve = mixed_solve
    started = time.perf_counter()
    cases = []
    for case in args.cases.split(","):
        truth, disparity, maps = load(case)
        rate = int(case.rsplit(":", 1)[1])
        _CACHE.clear()
        _STRAYS.clear()
        row: dict = {"case": case, "psnr": {}, "seconds": {}}
        for w in weights:
            _WEIGHT[0] = w
            t0 = time.perf_counter()
            info = lfcl.reconstruct_with_info(truth[::rate], rate, disparity=disparity, disparity_maps=maps,
                                              quality="best")
            row["psnr"][_label(w)] = score(info.views, truth, rate)["psnr_mean"]
            row["seconds"][_label(w)] = round(time.perf_counter() - t0, 1)  # later weights: cached solves
            row.setdefault("device", info.device)
            row.setdefault("frames", {k: v for k, v in info.details.items() if "band" in k or "window" in k})
        row["strays"] = [[j, round(a, 8), round(b, 8)] for j, a, b in _STRAYS]
        print(f"{case:<40} " + " ".join(f"w={k} {v:6.3f}" for k, v in row["psnr"].items()), flush=True)
        cases.append(row)
        write_cases(args.out, cases, started, weights=args.weights)  # partial results survive
    return 0


if __name__ == "__main__":
    sys.exit(main())
