"""Full parallax on HCI Tower 4-D: rows-then-columns against columns-then-rows and their mean,
against bilinear blending and DIBR in the grid (inputs sampled with Keys cubic, Lanczos-3 and
Lanczos-6, each also with the outer views where a pass's inputs choose them; each through
lfcl's maps, through the same matcher with the parabola and with the equiangular sub-pixel fit
alone and through the pair matcher's, lfcl's maps before 2026-12-22), from every 2nd
view (5 x 5 -> 9 x 9) and every 4th (3 x 3 -> 9 x 9).

A central window of the views (``--window``, default 96 x 96 px) keeps a run within the hour
on 2 cores; every method sees the same window.  ``--context N`` gives every method N px more
on each side (as a whole-image run has) and scores only the central window: without it, at
+-7 px and 4 input gaps content enters each EPI from outside the window over a quarter of
its width.  The disparity range is parameters.cfg's (times the step between input views),
both ways.  Reported per configuration and method:
mean and min PSNR of the synthesised views (RGB, peak 255), the mean over the views in an
input row, in an input column and in neither, and seconds.

    python bench/grid.py [--window 96] [--context 0] [--every 2,4] [--orders rows,columns,mean] [--quality balanced]
                        [--render-interpolation auto] [--frame-window 64]

``--orders ''`` runs the baselines alone (for a window too large for lfcl on the cores at hand).

Output: bench/out/grid.json and bench/out/grid.md.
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

from tradeoff import DIBR_VARIANTS, MAP_KINDS  # noqa: E402

from lfcl.baselines import INTERPOLATIONS, blend_grid, dibr_grid  # noqa: E402
from lfcl.grid import mean_of_orders, reconstruct_grid_with_info  # noqa: E402
from lfcl.guide import GuideOptions  # noqa: E402
from lfcl.io import hci_disparity_range, read_grid  # noqa: E402
from lfcl.metrics import psnr  # noqa: E402
from lfcl.options import FRAME_WINDOW  # noqa: E402

DATA = ROOT.parent / "shared" / "data" / "hci_tower_4d"


def score(out: np.ndarray, truth: np.ndarray, step: int) -> dict:
    """Mean and min PSNR over the synthesised views, and the mean per kind of view: in an
    input row (``psnr_in_rows``: a row pass made it when rows go first), in an input column,
    and in neither (made from synthesised views in either order)."""
    kinds: dict[str, list[float]] = {"in_rows": [], "in_columns": [], "in_neither": []}
    for i in range(truth.shape[0]):
        for j in range(truth.shape[1]):
            if i % step or j % step:
                kind = "in_rows" if i % step == 0 else "in_columns" if j % step == 0 else "in_neither"
                kinds[kind].append(psnr(out[i, j], truth[i, j]))
    p = [v for values in kinds.values() for v in values]
    return {"psnr_mean": float(np.mean(p)), "psnr_min": float(np.min(p)),
            **{f"psnr_{kind}": float(np.mean(values)) for kind, values in kinds.items()}}


SAMPLERS: list[tuple[str, str]] = []  # the render sampler and outer views of each lfcl grid run, in order


def lfcl_grid(inputs: np.ndarray, step: int, **kw) -> np.ndarray:
    result = reconstruct_grid_with_info(inputs, step, **kw)
    SAMPLERS.append((str(result.interpolation), str(result.outer)))
    return result.views


def report(results: list, s: dict, step: int, name: str, seconds: float) -> None:
    s.update(case=f"every {step}", method=name, seconds=round(seconds, 1))
    if name.startswith("lfcl") and SAMPLERS:
        s.update(render_interpolation=SAMPLERS[-1][0], render_outer=SAMPLERS[-1][1])
    results.append(s)
    print(f"  {name:34s} {s['psnr_mean']:6.2f} / {s['psnr_min']:6.2f} dB  {s['seconds']:7.1f} s  (views in input "
          f"rows {s['psnr_in_rows']:.2f}, in input columns {s['psnr_in_columns']:.2f}, "
          f"in neither {s['psnr_in_neither']:.2f})", flush=True)
    (ROOT / "bench" / "out").mkdir(parents=True, exist_ok=True)
    (ROOT / "bench" / "out" / "grid.json").write_text(json.dumps(results, indent=1))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--window", type=int, default=96)
    ap.add_argument("--context", type=int, default=0, help="px around the window every method also gets (not scored)")
    ap.add_argument("--every", default="2,4")
    ap.add_argument("--orders", default="rows,columns,mean",
                    help="lfcl's pass orders; '' runs the baselines alone")
    ap.add_argument("--quality", default="balanced")
    ap.add_argument("--render-interpolation", default="auto", choices=("auto",) + INTERPOLATIONS,
                    help="lfcl's render sampler (auto: chosen per row and column of views)")
    ap.add_argument("--frame-window", type=int, default=FRAME_WINDOW,
                    help="lfcl's window core width along x (px; --frame-window of the command line)")
    ap.add_argument("--window-max-work", type=float, help="lfcl's --window-max-work (default: the preset's)")
    ap.add_argument("--lambda-min", type=float, help="lfcl's --lambda-min (default: the preset's)")
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"{DATA} not found", file=sys.stderr)
        return 1
    full = read_grid(DATA).loaded()
    h, w = full.shape[2:4]
    c = args.context
    y0, x0 = h // 2 - args.window // 2 - c, w // 2 - args.window // 2 - c
    if y0 < 0 or x0 < 0:
        print(f"--window {args.window} --context {c} is larger than the {h} x {w} views", file=sys.stderr)
        return 1
    seen = full[:, :, y0 : y0 + args.window + 2 * c, x0 : x0 + args.window + 2 * c]  # what every method gets
    truth = seen[:, :, c : c + args.window, c : c + args.window]  # what is scored
    cfg = hci_disparity_range(DATA)
    results = []
    guide_options = GuideOptions(interpolation=args.render_interpolation)
    lfcl_name = f"lfcl {args.quality}" + ("" if args.render_interpolation == "auto" else
                                         f" ({args.render_interpolation} render)")
    if args.frame_window != FRAME_WINDOW:
        lfcl_name += f" (window {args.frame_window})"
    knobs = {k: v for k, v in (("window_max_work", args.window_max_work), ("lambda_min", args.lambda_min))
             if v is not None}
    lfcl_name += "".join(f" ({k} {v:g})" for k, v in knobs.items())
    for step in map(int, args.every.split(",")):
        inputs = seen[::step, ::step]
        rng = (cfg[0] * step, cfg[1] * step)
        search = int(np.ceil(max(map(abs, rng)))) + 2
        print(f"every {step}: {inputs.shape[0]}x{inputs.shape[1]} -> 9x9, disparity {rng[0]:+.1f}..{rng[1]:+.1f}",
              flush=True)
        rows = [("bilinear blending", lambda inputs=inputs, step=step: blend_grid(inputs, (step, step)))]
        # every DIBR of bench/tradeoff.py (DIBR_VARIANTS) through each of its maps (MAP_KINDS:
        # lfcl's, the parabola fit's, the equiangular fit's, the pair matcher's): lfcl meets the strongest
        for kind, matcher in MAP_KINDS.items():
            maps_label = "" if kind == "estimated" else f", {kind} maps"
            for label, sampler, outer in DIBR_VARIANTS:
                rows.append((f"{label} (rows, then columns{maps_label})",
                             lambda inputs=inputs, step=step, search=search, sampler=sampler, outer=outer,
                             matcher=matcher: dibr_grid(inputs, (step, step), search, sampler, outer, matcher)))
        orders = [order for order in args.orders.split(",") if order]
        for order in orders:
            if order == "mean" and {"rows", "columns"} <= set(orders):
                continue  # computed below from the two passes already run: the same array, half the time
            rows.append((f"{lfcl_name}, {order} first",
                         lambda order=order, inputs=inputs, step=step, rng=rng: lfcl_grid(
                             inputs, step, disparity=rng, disparity_v=rng, order=order, quality=args.quality,
                             guide_options=guide_options, frame_window=args.frame_window, **knobs)))
        done: dict[str, tuple[np.ndarray, float]] = {}
        for name, fn in rows:
            t0 = time.perf_counter()
            out = fn()[:, :, c : c + args.window, c : c + args.window]
            seconds = time.perf_counter() - t0
            done[name] = (out, seconds)
            report(results, score(out, truth, step), step, name, seconds)
        if "mean" in orders and {"rows", "columns"} <= set(orders):
            (a, ta), (b, tb) = done[f"{lfcl_name}, rows first"], done[f"{lfcl_name}, columns first"]
            out = mean_of_orders(a, b, inputs[:, :, c : c + args.window, c : c + args.window], (step, step))
            report(results, score(out, truth, step), step, f"{lfcl_name}, mean of both", ta + tb)
    lines = [f"HCI Tower 4-D, central {args.window} x {args.window} window ({c} px context each side), "
             "PSNR mean / min of the synthesised views:",
             "", "| case | method | PSNR mean / min (dB) | seconds |", "|---|---|---|---|"]
    lines += [f"| {r['case']} | {r['method']} | {r['psnr_mean']:.2f} / {r['psnr_min']:.2f} | {r['seconds']} |"
              for r in results]
    (ROOT / "bench" / "out" / "grid.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
