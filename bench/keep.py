"""The render's weight in the guided output, per band: the keep floor and the small-change gate.

The guided solve's output views mix the render and the solve (``GuideOptions.keep_floor``:
the render's least weight where both inputs see a pixel; ``GuideOptions.small_change``: its
weight rising toward 1 where the solve changes the render by little). Neither changes the
solve itself, only that mix, so each band is solved once (``balanced`` or ``--quality``, the bench's maps)
and every mix is scored from the same solve: the OpenCL solver's results are cached by
their inputs for the run (``cached_solve``; every mix of a band gets the same solved EPIs).
Bands: the 13 central 32-row cases of ``bench/tradeoff.py`` and, held out, the off-centre
bands of the row scenes (``bench/sampler.py``'s) and three more columns of HCI Tower 4-D.

    python bench/keep.py                                    # -> bench/out/keep.json
    python bench/keep.py --cases hci_tower_4d_column4:2,band/hci_backgammon_row4/368:2 --mixes 0.5/0,1/0
    python bench/keep.py --cases column/1:2,column/3:2 --mixes 0.5/0 --frame-window 128   # the windows of before
    python bench/keep.py --cases band/stanford_amethyst_row00/240:2 --mixes 0.5/0 --max-work 1   # windows forced
    python bench/keep.py --cases band/hci_tower_row4/112:4 --mixes 0.5/0 --quality fast
"""

from __future__ import annotations

import argparse
import functools
import hashlib
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from quality import score, write_cases  # noqa: E402
from sampler import ROWS  # noqa: E402
from tradeoff import ALL_CASES, DATA, band_case, load_case  # noqa: E402

import lfcl  # noqa: E402
import lfcl.engine  # noqa: E402
from lfcl.grid import grid_column  # noqa: E402
from lfcl.guide import GuideOptions  # noqa: E402
from lfcl.io import hci_disparity_range, read_folder, read_grid  # noqa: E402
from lfcl.options import FRAME_WINDOW  # noqa: E402
from lfcl.presets import QUALITIES  # noqa: E402

HELD_OUT = ",".join(
    [f"band/hci_backgammon_row4/{y}:{r}" for y in (112, 368) for r in (2, 4)]
    + [f"band/lytro_2067_row05/{y}:2" for y in (79, 271)]
    + [f"band/stanford_amethyst_row00/{y}:2" for y in (240, 752)]
    + [f"band/hci_tower_row4/{y}:2" for y in (112, 368)]
    + [f"column/{j}:2" for j in (1, 3, 6)])
# keep_floor / small_change: today's default first, the floors alone, then the gate
MIXES = "0.5/0,0.25/0,0.75/0,1/0,0.5/0.04,0.5/0.08,0.5/0.12,0.25/0.08"

_CACHE: dict[str, np.ndarray] = {}
_SOLVE = lfcl.engine.OpenCLSolver.solve


def input_digest(data: np.ndarray, guide=None) -> str:
    """A solve's input (EPIs and guidance) as a key for the benches' solve caches."""
    key = hashlib.sha1(np.ascontiguousarray(data).tobytes())
    for part in guide or ():
        key.update(np.ascontiguousarray(part).tobytes())
    return key.hexdigest()


def cached_solve(self, data, spectra, guide=None):
    """The OpenCL solve, once per distinct input (data and guidance) in this run."""
    digest = input_digest(data, guide)
    if digest not in _CACHE:
        _CACHE[digest] = _SOLVE(self, data, spectra, guide)
    return _CACHE[digest].copy()


@functools.cache
def tower4d() -> np.ndarray:
    """HCI Tower 4-D's grid, read once for all its column cases."""
    return read_grid(DATA / "hci_tower_4d").loaded()


def load(case: str):
    """(truth, disparity range, the bench's maps) of ``scene:rate`` (tradeoff's central band),
    ``band/scene/y0:rate`` (rows y0 .. y0 + ROWS, the scene's given range) or ``column/j:rate``
    (HCI Tower 4-D's column j, its central ROWS rows, the range estimated), as
    ``bench/sampler.py`` builds its held-out cases."""
    name, rate = case.rsplit(":", 1)
    if name.startswith("band/"):
        _, scene, y0 = name.split("/")
        return band_case(read_folder(DATA / scene).views, int(rate), ROWS, int(y0), hci_disparity_range(DATA / scene))
    if name.startswith("column/"):
        grid = tower4d()
        return band_case(grid_column(grid, int(name.split("/")[1])), int(rate), ROWS, grid.shape[2] // 2 - ROWS // 2)
    truth, disparity, maps = load_case(name, int(rate), ROWS)
    return truth, disparity, maps["estimated"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cases", default=f"{ALL_CASES},{HELD_OUT}")
    ap.add_argument("--mixes", default=MIXES, help="keep_floor/small_change,... (the first is the reference)")
    ap.add_argument("--frame-window", type=int, default=FRAME_WINDOW,
                    help="the windows' core width along x (px; lfcl's --frame-window)")
    ap.add_argument("--max-work", type=float,
                    help="cut a band into windows where their work is at most this share of the band's (lfcl's "
                         "--window-max-work, default the preset's; 1: wherever windows save a scale and no work)")
    ap.add_argument("--quality", choices=QUALITIES, default="balanced", help="the preset every band is solved with")
    ap.add_argument("--lambda-min", type=float, help="the schedule's last threshold level (default: the preset's)")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "keep.json")
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"{DATA} not found: this bench needs ../shared/data", file=sys.stderr)
        return 1
    mixes = [tuple(float(v) for v in m.split("/")) for m in args.mixes.split(",")]
    lfcl.engine.OpenCLSolver.solve = cached_solve
    started = time.perf_counter()
    cases = []
    for case in args.cases.split(","):
        truth, disparity, maps = load(case)
        rate = int(case.rsplit(":", 1)[1])
        inputs = truth[::rate]
        _CACHE.clear()
        row = {"case": case, "held_out": case.startswith(("band/", "column/")), "psnr": {}, "seconds": {}}
        for floor, small in mixes:
            t0 = time.perf_counter()
            info = lfcl.reconstruct_with_info(inputs, rate, disparity=disparity, quality=args.quality,
                                              disparity_maps=maps, frame_window=args.frame_window,
                                              window_max_work=args.max_work, lambda_min=args.lambda_min,
                                              guide_options=GuideOptions(keep_floor=floor, small_change=small))
            row["psnr"][f"{floor:g}/{small:g}"] = score(info.views, truth, rate)["psnr_mean"]
            row["seconds"][f"{floor:g}/{small:g}"] = round(time.perf_counter() - t0, 1)  # later mixes: cached solves
            row.setdefault("device", info.device)
            row.setdefault("frames", {k: v for k, v in info.details.items() if "band" in k or "window" in k})
        reference = next(iter(row["psnr"].values()))
        print(f"{case:<40} {reference:6.2f} dB | " + " ".join(f"{k} {v - reference:+.3f}" for k, v in
                                                         list(row["psnr"].items())[1:]), flush=True)
        cases.append(row)
        # partial results survive
        write_cases(args.out, cases, started, mixes=args.mixes, frame_window=args.frame_window,
                    max_work=args.max_work, quality=args.quality, lambda_min=args.lambda_min)
    return 0


if __name__ == "__main__":
    sys.exit(main())
