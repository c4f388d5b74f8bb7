"""Why blending beat DIBR on the Lytro scene, and what ``lenslet=True`` gains (lfcl.lenslet).

1. Shared detail: predicting a view's fine detail (x high-pass, sigma 0.7 px) from a neighbour
   g views away, the least-squares weights of the neighbour's detail taken unshifted and
   warped to the view (DIBR with lfcl's estimated maps), on the central 32 rows of every shared
   scene.  A camera array or a renderer gives ~0 unshifted; a lenslet camera's demosaiced
   views share detail with their immediate neighbours at the same pixel.
2. On the Lytro scene, bands of 32 rows at several heights (the central one is the one
   ``bench/tradeoff.py`` uses; the others check that the step's sigma and weights, chosen on
   these bands, are not fitted to one of them), rates 2 and 4: blending, DIBR, DIBR with the
   shared detail, lfcl ``balanced`` without and with ``lenslet=True``.

    python bench/lenslet.py                   # both parts -> bench/out/lenslet.json (about 2 min here)
    python bench/lenslet.py --part bands --rates 2
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from quality import score  # noqa: E402
from tradeoff import ALL_CASES, DATA, load_case  # noqa: E402

import lfcl  # noqa: E402
from lfcl.baselines import blend, dibr, warp_pair  # noqa: E402
from lfcl.disparity import disparity_maps, estimate_disparity  # noqa: E402
from lfcl.io import read_folder  # noqa: E402
from lfcl.lenslet import DETAIL_SIGMA, add_shared_detail_to_views, smooth_x  # noqa: E402

LYTRO = "lytro_2067_row05"
BANDS = (40, 120, 175, 250, 320)  # first rows of 32-row bands; 175 is the central band of bench/tradeoff.py


def _detail(x: np.ndarray) -> np.ndarray:
    """x high-pass of (H, W) or (H, W, C) images (x is axis 1)."""
    moved = np.moveaxis(x, 1, -1)
    return np.moveaxis(moved - smooth_x(moved, DETAIL_SIGMA), -1, 1)


def shared_weights(views: np.ndarray, maps: np.ndarray, i: int, j: int) -> tuple[float, float]:
    """(unshifted, warped): least-squares weights of view i's detail predicting view j's, over
    the pixels view i sees after warping (maps: px per step from i to j)."""
    pair = warp_pair(np.stack([views[i], views[j]]), np.stack([maps[i], maps[j]]), 0, 1.0)
    y, unshifted, warped = _detail(views[j]), _detail(views[i]), _detail(pair.a)
    sel = pair.va.copy()
    sel[:, :8] = sel[:, -8:] = False
    a = np.stack([unshifted[sel].ravel(), warped[sel].ravel()], axis=1)
    w, *_ = np.linalg.lstsq(a, y[sel].ravel(), rcond=None)
    return float(w[0]), float(w[1])


def part_shared(cases: list[str]) -> list[dict]:
    out = []
    for case in cases:
        scene, rate = case.split(":")
        rate = int(rate)
        if scene == "synthetic":
            continue
        truth, _, maps = load_case(scene, rate, 32)
        views = truth.astype(np.float32)
        per_view = np.repeat(maps["estimated"], rate, axis=0)[: len(views)] / rate  # px per view step
        for gap in range(1, rate + 1):
            ws = [shared_weights(views, per_view * gap, k, k + gap) for k in range(0, len(views) - gap, rate)]
            row = {"case": case, "gap_views": gap, "unshifted": round(float(np.mean([w[0] for w in ws])), 3),
                   "warped": round(float(np.mean([w[1] for w in ws])), 3)}
            out.append(row)
            print(f"{case:<28} {gap} view(s) apart: unshifted {row['unshifted']:+.2f}  warped {row['warped']:+.2f}",
                  flush=True)
    return out


def part_bands(rates: list[int], bands: tuple[int, ...] = BANDS, rows: int = 32) -> list[dict]:
    full = read_folder(DATA / LYTRO).views
    out = []
    for rate in rates:
        used = full[: (len(full) - 1) // rate * rate + 1]
        disparity = estimate_disparity(used[::rate])
        search = int(np.ceil(max(abs(disparity[0]), abs(disparity[1])))) + 2
        for y0 in bands:
            truth = used[:, y0 : y0 + rows]
            a, b = max(0, y0 - 24), min(full.shape[1], y0 + rows + 24)  # the matcher's context, as tradeoff.py
            maps = disparity_maps(used[::rate, a:b], max_disparity=search)[:, y0 - a : y0 - a + rows]
            inputs = truth[::rate]
            render = dibr(inputs.astype(np.float32), rate, maps)  # unrounded: rounding twice costs 0.1-0.2 dB
            detailed = add_shared_detail_to_views(render, inputs, rate, truth.dtype)
            row = {"rate": rate, "y0": y0, "rows": rows,
                   "blend": score(blend(inputs, rate), truth, rate)["psnr_mean"],
                   "dibr": score(dibr(inputs, rate, maps), truth, rate)["psnr_mean"],
                   "dibr_lenslet": score(detailed, truth, rate)["psnr_mean"]}
            for lenslet in (False, True):
                t0 = time.perf_counter()
                views = lfcl.reconstruct(inputs, rate, disparity=disparity, disparity_maps=maps, lenslet=lenslet)
                key = "balanced_lenslet" if lenslet else "balanced"
                row[key] = score(views, truth, rate)["psnr_mean"]
                row[key + "_s"] = round(time.perf_counter() - t0, 2)
            out.append(row)
            print(f"x{rate} rows {y0}:{y0 + rows}  blend {row['blend']:.2f}  DIBR {row['dibr']:.2f}  "
                  f"DIBR lenslet {row['dibr_lenslet']:.2f}  balanced {row['balanced']:.2f}  "
                  f"balanced lenslet {row['balanced_lenslet']:.2f}", flush=True)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--part", choices=("shared", "bands", "both"), default="both")
    ap.add_argument("--cases", default=ALL_CASES, help="scene:rate,... for the shared-detail weights")
    ap.add_argument("--rates", default="2,4", help="rates of the Lytro bands")
    ap.add_argument("--name", default="lenslet")
    args = ap.parse_args(argv)
    result: dict = {}
    if args.part in ("shared", "both"):
        result["shared_detail"] = part_shared(args.cases.split(","))
    if args.part in ("bands", "both"):
        result["lytro_bands"] = part_bands([int(r) for r in args.rates.split(",")])
    out = ROOT / "bench" / "out"
    out.mkdir(parents=True, exist_ok=True)
    (out / f"{args.name}.json").write_text(json.dumps(result, indent=1))
    print(f"wrote {out / (args.name + '.json')}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
