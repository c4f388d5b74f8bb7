"""Speed against accuracy: the presets and the knobs that cost time, on real bands and a
synthetic scene, against the baselines of the ICIP 2015 paper.

Each point is one reconstruction of a band of image rows (every R-th view in, the others
are the truth) with one knob changed from lfcl's defaults; reported: mean and min PSNR of
the left-out views (and per view), mean SSIM, seconds, device.  Baselines in the same
table: linear blending, and DIBR (z-ordered 3-D warping of the two nearest inputs, the
inputs sampled with Keys cubic, and again with Lanczos-3, each also with the next input on
each side mixed in where the inputs choose it: "outer") with the ground-truth disparity
where the scene has it (backgammon) and with lfcl's own per-pixel estimate everywhere; the
summary gives each preset's margin over the strongest of blending and the DIBRs, and
`balanced`'s over lfcl's render alone ("DIBR unshifted": DIBR with the unshifted hypothesis,
no solve).

    python bench/tradeoff.py                      # presets + baselines on every shared scene
    python bench/tradeoff.py --sweep              # every knob, on DEFAULT_SWEEP_CASES
    python bench/tradeoff.py --cases hci_backgammon_row4:4 --points "dore-60,best"

Output (bench/out/, name from --name): NAME.json and .csv (all points), NAME.md (a table
per case), NAME.png (PSNR against seconds per case, Pareto front marked), NAME_views.png
(PSNR along the row of views, like the paper's Fig. 3b) and NAME_epi.png (an EPI: input
rows, reconstruction, absolute error, like Fig. 2).  Timings are side by side in one run
on one device.
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from quality import score  # noqa: E402

import lfcl  # noqa: E402
from lfcl.api import guide_maps  # noqa: E402
from lfcl.baselines import blend, dibr  # noqa: E402
from lfcl.disparity import DEFAULT_MATCHER, disparity_maps, estimate_disparity, propagate_disparity  # noqa: E402
from lfcl.grid import grid_column  # noqa: E402
from lfcl.guide import UNSHIFTED_LIMIT, GuideOptions, light_field_guide, render_dense  # noqa: E402
from lfcl.io import hci_disparity_range, read_folder, read_grid, read_image  # noqa: E402
from lfcl.lenslet import add_shared_detail_to_views  # noqa: E402
from lfcl.pipeline import from_float, to_float  # noqa: E402
from lfcl.synthetic import make_scene  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
DEFAULT_SWEEP_CASES = "hci_backgammon_row4:2,hci_backgammon_row4:4,lytro_2067_row05:2,hci_tower_row4:2,synthetic:4"
# cheapest first, so that partial runs still cover many; Tower 4-D's central column last (the
# grid's column pass as a row case, the "Tower 4-D columns")
ALL_CASES = ("synthetic:2,synthetic:4,lytro_2067_row05:2,lytro_2067_row05:4,hci_backgammon_row4:2,"
             "stanford_amethyst_row00:2,hci_backgammon_row4:4,hci_tower_row4:2,stanford_amethyst_row00:4,"
             "hci_tower_row4:4,stanford_amethyst_row00:8,hci_tower_4d_column4:2,hci_tower_4d_column4:4")
# a grid's column as a row case: (grid folder, column); its central 32 "rows" are image columns
COLUMN_CASES = {"hci_tower_4d_column4": ("hci_tower_4d", 4)}
LENSLET_SCENES = {"lytro_2067_row05"}  # decoded from a lenslet camera: the "lenslet" points and baselines run here
LENSLET_BASELINES = ((False, "DIBR lenslet"), ("auto", "DIBR outer lenslet"))  # (dibr's outer, label)
# the bench's per-pixel maps: lfcl's default matcher (the hybrid sub-pixel fit, its bias
# cancelled by a half-shifted match), the same with the parabola fit alone (lfcl's maps before
# 2026-12-22's hybrid) and with the equiangular fit alone (README "The disparity maps"), the
# one-sided matcher before 2026-12-22 (lfcl.disparity.MATCHERS), and the hybrid fit without
# the half-shifted match (lfcl's maps from 2026-12-22 to 2026-12-24), all given to every DIBR
# so the strongest keeps any of them
MAP_KINDS = {"estimated": DEFAULT_MATCHER, "parabola": "two-sided-parabola", "equiangular": "two-sided-equiangular",
             "pair-matched": "pair", "hybrid": "two-sided"}
# the summary table's short names of the maps (and of Backgammon's true ones)
MAP_SHORT = {"estimated": "est.", "ground truth": "GT", "parabola": "par.", "equiangular": "equi.",
             "pair-matched": "pair", "hybrid": "hyb."}
# the DIBR baselines (label, sampler, outer views): Keys cubic sampling (the floor, as in
# 9919d92), Lanczos-3 (stronger on the clean scenes) and Lanczos-6 (since 2026-12-22: strongest
# where the maps are exact), each again with the outer views where the inputs choose them
# (lfcl.baselines.dibr's outer="auto"): the strongest DIBR lfcl has, since lfcl's render draws
# on them too; bench/grid.py and bench/maps.py run the same six
DIBR_VARIANTS = (("DIBR", "cubic", False), ("DIBR Lanczos-3", "lanczos3", False),
                 ("DIBR outer", "cubic", "auto"), ("DIBR Lanczos-3 outer", "lanczos3", "auto"),
                 ("DIBR Lanczos-6", "lanczos6", False), ("DIBR Lanczos-6 outer", "lanczos6", "auto"))
PRESET_POINTS = ["today balanced", "fast", "balanced", "best", "balanced GT maps"]


def dibr_points(kinds) -> tuple[str, ...]:
    """The names of the DIBR baselines (every DIBR_VARIANTS sampler) through each of ``kinds`` of maps."""
    return tuple(f"{label} ({kind} disparity)" for kind in kinds for label, _, _ in DIBR_VARIANTS)

# the guided solve (lfcl.guide): DIBR render as start and soft data, Lanczos-6 shears; the
# bench passes lfcl the same per-view maps as the DIBR baseline ("maps": which ones)
_GUIDE = dict(shear="lanczos6", lambda_max=0.5, guide="dibr",
              guide_options=GuideOptions(sigma=0.005, adaptive=4.0, keep=1.0), maps="estimated")

_CUBIC_RENDER = GuideOptions(interpolation="cubic")

POINTS = {
    # the defaults before the guided solve (commit 9919d92): unguided, Keys cubic shears
    "today balanced": dict(quality="balanced", shear="cubic", guide="none", frame="authors"),
    # the presets as they are now (guided); lfcl gets the same per-view maps as the DIBR baseline
    "fast": dict(quality="fast", maps="estimated"),
    "balanced": dict(quality="balanced", maps="estimated"),
    "best": dict(quality="best", maps="estimated"),
    "balanced GT maps": dict(quality="balanced", maps="ground truth"),
    "balanced GT maps Lanczos-3 render": dict(quality="balanced", maps="ground truth",
                                              guide_options=GuideOptions(interpolation="lanczos3")),
    # the render's sampler: Keys cubic everywhere, the default before 2026-12-18's "auto"
    "balanced cubic render": dict(quality="balanced", maps="estimated", guide_options=_CUBIC_RENDER),
    # the render without the unshifted hypothesis (the default before 2026-12-21's GuideOptions.unshifted)
    "balanced no unshifted": dict(quality="balanced", maps="estimated", guide_options=GuideOptions(unshifted=0.0)),
    "best cubic render": dict(quality="best", maps="estimated", guide_options=_CUBIC_RENDER),
    # the whole solved EPI sheared back, the render with it (the default before 2026-12-21's GuideOptions.residual)
    "balanced render resampled": dict(quality="balanced", maps="estimated", guide_options=GuideOptions(residual=False)),
    # the maps lfcl estimates itself from the band's inputs (what a run without maps uses), and DIBR with them
    "balanced in-band maps": dict(quality="balanced", maps="in-band estimated"),
    "balanced band frames": dict(quality="balanced", maps="estimated", frame_fit="band"),
    # balanced before its frames were fitted per band (2026-12): one frame for the scene's range
    "balanced scene frame": dict(quality="balanced", maps="estimated", frame_fit="scene"),
    "fast band frames": dict(quality="fast", maps="estimated", frame_fit="band"),
    # frames fitted per window along x within each band (lfcl.windowframes)
    "balanced window frames": dict(quality="balanced", maps="estimated", frame_fit="window"),
    "fast window frames": dict(quality="fast", maps="estimated", frame_fit="window"),
    "best window frames": dict(quality="best", maps="estimated", frame_fit="window"),
    # the windows' core width: 64 px, the smallest a 32 px margin allows (lfcl.windowframes.window_cores) and the
    # default since 2026-12-23 (bench/results/window64*.json ran these beside the default of then), and 128, the
    # default before
    **{f"{quality} window {width}": dict(quality=quality, maps="estimated", frame_window=width)
       for width in (64, 128) for quality in ("fast", "balanced", "best")},
    # windows wherever one saves a scale and no work (window_max_work=1): what the 0.4 threshold was chosen from
    "balanced windows forced": dict(quality="balanced", maps="estimated", frame_fit="window", window_max_work=1.0),
    "fast windows forced": dict(quality="fast", maps="estimated", frame_fit="window", window_max_work=1.0),
    "best windows forced": dict(quality="best", maps="estimated", frame_fit="window", window_max_work=1.0),
    # the threshold schedule's last level (lfcl.presets.LAMBDA_MIN): 0.02, the guided default before 2026-12-24, and 0.1
    **{f"{quality} lambda_min {level:g}": dict(quality=quality, maps="estimated", lambda_min=level)
       for level in (0.02, 0.1) for quality in ("fast", "balanced", "best")},
    "best band frames": dict(quality="best", maps="estimated", frame_fit="band"),
    "best scene frame": dict(quality="best", maps="estimated", frame_fit="scene"),
    # views from a lenslet camera (lfcl.lenslet, opt-in): only on LENSLET_SCENES
    "fast lenslet": dict(quality="fast", maps="estimated", lenslet=True),
    "balanced lenslet": dict(quality="balanced", maps="estimated", lenslet=True),
    "best lenslet": dict(quality="best", maps="estimated", lenslet=True),
    "balanced unguided": dict(quality="balanced", guide="none"),
    "guided 5": dict(_GUIDE, iterations=5),
    "guided 10": dict(_GUIDE, iterations=10),
    "guided 20": dict(_GUIDE, iterations=20),
    "guided 40": dict(_GUIDE, iterations=40),
    "guided 20 GT maps": dict(_GUIDE, iterations=20, maps="ground truth"),
    "guided 20 tight": dict(_GUIDE, iterations=20, frame="tight", frame_density=1.0),
    "guided 20 no keep": dict(_GUIDE, iterations=20, guide_options=GuideOptions(sigma=0.005, adaptive=4.0, keep=0.0)),
    "balanced luma-only": dict(quality="balanced", luma_only=True),
    "best stop 1e-2": dict(quality="best", tolerance=1e-2),
    "best stop 3e-3": dict(quality="best", tolerance=3e-3),
    "fast lowpass init": dict(quality="fast", init="lowpass"),
    "balanced lowpass init": dict(quality="balanced", init="lowpass"),
    "best lowpass init": dict(quality="best", init="lowpass"),
    "dore-5": dict(iterations=5),
    "dore-10": dict(iterations=10),
    "dore-20": dict(iterations=20),
    "dore-30": dict(iterations=30),
    "dore-60": dict(iterations=60),
    "dore-100": dict(iterations=100),
    "dore-200": dict(iterations=200),
    "iht-30": dict(method="iht", iterations=30),
    "iht-100": dict(method="iht", iterations=100),
    "exponential-30": dict(schedule="exponential", iterations=30),
    "float64": dict(precision="float64", iterations=30),
    "frame J+1": "scales+1",
    "fft pow2": dict(fft_size="pow2", iterations=30),
    "rounded shear": dict(shear="nearest", iterations=30),
    "linear shear": dict(shear="linear", iterations=30),
    "EPI height 256": dict(min_height=256, iterations=30),
    "lowpass init": dict(init="lowpass", iterations=30),
    "lambda_max 0.5": dict(lambda_max=0.5, iterations=30),
    "lambda_min 0.002 60 it": dict(lambda_min=0.002, iterations=60),
    "lambda_min 1e-4 60 it": dict(lambda_min=1e-4, iterations=60),
    "luma-only 30 it": dict(luma_only=True, iterations=30),
    "early stop 1e-3": dict(iterations=200, tolerance=1e-3),
}


def band_case(full: np.ndarray, rate: int, rows: int, y0: int, cfg_range=None, matcher: str = DEFAULT_MATCHER):
    """Rows y0 .. y0 + rows of a row of views ``full``, every ``rate``-th one an input: truth,
    disparity range (px between inputs: the scene's own ``cfg_range`` per view, scaled, or
    estimated from the inputs) and the inputs' per-pixel maps as lfcl estimates them (with
    ``matcher``, :func:`lfcl.disparity.disparity_maps`)."""
    n_in = (len(full) - 1) // rate + 1
    used = full[: (n_in - 1) * rate + 1]
    truth = used[:, y0 : y0 + rows]
    disparity = (cfg_range[0] * rate, cfg_range[1] * rate) if cfg_range else estimate_disparity(used[::rate])
    return truth, disparity, band_maps(used[::rate], rows, y0, disparity, matcher)


def band_maps(inputs: np.ndarray, rows: int, y0: int, disparity, matcher: str = DEFAULT_MATCHER) -> np.ndarray:
    """The inputs' maps of rows y0 .. y0 + rows, estimated on a taller band (the matcher's
    windows need context), then cropped."""
    pad = 24
    a, b = max(0, y0 - pad), min(inputs.shape[1], y0 + rows + pad)
    search = int(np.ceil(max(abs(disparity[0]), abs(disparity[1])))) + 2
    return disparity_maps(inputs[:, a:b], max_disparity=search, matcher=matcher)[:, y0 - a : y0 - a + rows]


def load_case(name: str, rate: int, rows: int):
    """A band of ``rows`` image rows: truth (all views), disparity range (px between inputs),
    and DIBR disparity maps of the inputs: one per MAP_KINDS entry and "ground truth" where
    known ("estimated": lfcl's default, the two-sided matcher with the hybrid sub-pixel fit and
    its bias cancelled; "hybrid": the same uncancelled, lfcl's maps before 2026-12-24;
    "parabola" and "equiangular": one fit alone; "pair-matched": its one-sided matcher before
    2026-12-22, so that no baseline loses what the old maps gave it)."""
    if name == "synthetic":
        scene = make_scene(height=rows, width=256, disparities=(0.0, 1.0, 2.0), seed=3)
        truth = (np.clip(scene.views(np.arange(4 * rate + 1) / rate), 0, 1) * 255).round().astype(np.uint8)
        return truth, (0.0, 2.0), {kind: disparity_maps(truth[::rate], max_disparity=6, matcher=matcher)
                                   for kind, matcher in MAP_KINDS.items()}
    if name in COLUMN_CASES:
        grid_name, column = COLUMN_CASES[name]
        full = grid_column(read_grid(DATA / grid_name).loaded(), column)
        cfg_range = hci_disparity_range(DATA / grid_name)
    else:
        folder = read_folder(DATA / name)
        full = folder.views
        cfg_range = hci_disparity_range(DATA / name)
    n_in = (len(full) - 1) // rate + 1
    y0 = full.shape[1] // 2 - rows // 2
    truth, disparity, estimated = band_case(full, rate, rows, y0, cfg_range)
    inputs = full[: (n_in - 1) * rate + 1 : rate]
    maps = {"estimated": estimated, **{kind: band_maps(inputs, rows, y0, disparity, matcher)
                                       for kind, matcher in MAP_KINDS.items() if kind != "estimated"}}
    gt_file = DATA / name / "gt_disp_lowres_Cam040.pfm"
    if name not in COLUMN_CASES and gt_file.exists():
        gt = read_image(gt_file)
        gt = gt[:, :, 0]  # read_image returns a PFM's top row first (the file stores the bottom row first)
        centre = [f.name for f in folder.files].index("input_Cam040.png")
        maps["ground truth"] = (propagate_disparity(gt, centre, len(full))[: (n_in - 1) * rate + 1 : rate]
                                * rate)[:, y0 : y0 + rows]
    return truth, disparity, maps


def guide_renders(inputs: np.ndarray, rate: int, maps: np.ndarray, limits: Sequence[float]) -> tuple[str, dict]:
    """lfcl's guide render alone, no solve, for each unshifted-hypothesis limit in ``limits``:
    (the sampler ``auto`` picked, {limit: views}): DIBR with that sampler and the unshifted
    hypothesis (``GuideOptions.unshifted``), the sampler and the consistency scale resolved
    once, as the library does."""
    floats = to_float(inputs if inputs.ndim == 4 else inputs[..., None])
    scale = np.ptp(floats, axis=(0, 1, 2))
    options, sigma = light_field_guide(GuideOptions(), floats, maps, scale)
    out = {}
    for limit in limits:
        rendered = render_dense(floats, maps, rate, replace(options, unshifted=limit), scale, sigma).values
        views = from_float(rendered, inputs.dtype)
        out[limit] = views if inputs.ndim == 4 else views[..., 0]
    return options.interpolation, out


def guide_render(inputs: np.ndarray, rate: int, maps: np.ndarray) -> np.ndarray:
    """lfcl's guide render alone at the default limit: a baseline, since it is a depth-based
    render anyone could build from DIBR and blending (README "The unshifted hypothesis")."""
    return guide_renders(inputs, rate, maps, (UNSHIFTED_LIMIT,))[1][UNSHIFTED_LIMIT]


def pareto(points):
    """Indices of the points not beaten in both time and PSNR by another point."""
    keep = []
    for i, (t, p) in enumerate(points):
        if not any((t2 <= t and p2 >= p) and (t2, p2) != (t, p) for t2, p2 in points):
            keep.append(i)
    return keep


def run_case(case: str, names: list[str], rows: int, backend, keep_epi: bool):
    scene, rate = case.split(":")
    rate = int(rate)
    truth, disparity, maps = load_case(scene, rate, rows)
    inputs = truth[::rate]
    out = []
    if any(isinstance(POINTS[n], dict) and POINTS[n].get("maps") == "in-band estimated" for n in names):
        maps = dict(maps, **{"in-band estimated": guide_maps(inputs, disparity)})
    base = score(blend(inputs, rate), truth, rate)
    out.append({"case": case, "point": "linear blending", "seconds": 0.0, **base, "device": "host"})
    print(f"{case}: disparity {disparity[0]:+.2f}..{disparity[1]:+.2f}; blend {base['psnr_mean']:.2f} dB", flush=True)
    for kind, m in maps.items():
        for label, sampler, outer in DIBR_VARIANTS:
            t0 = time.perf_counter()
            views = dibr(inputs, rate, m, sampler, outer=outer)
            s = score(views, truth, rate)
            out.append({"case": case, "point": f"{label} ({kind} disparity)",
                        "seconds": round(time.perf_counter() - t0, 3), **s, "device": "host"})
            print(f"  {label + ' (' + kind + ')':<26} {s['psnr_mean']:6.2f} / {s['psnr_min']:6.2f} dB", flush=True)
        t0 = time.perf_counter()
        s = score(guide_render(inputs, rate, m), truth, rate)
        out.append({"case": case, "point": f"DIBR unshifted ({kind} disparity)",
                    "seconds": round(time.perf_counter() - t0, 3), **s, "device": "host"})
        print(f"  {'DIBR unshifted (' + kind + ')':<26} {s['psnr_mean']:6.2f} / {s['psnr_min']:6.2f} dB", flush=True)
        # the same render (two-view, and with the outer views) with the detail neighbouring views share put back
        for outer, label in LENSLET_BASELINES if scene in LENSLET_SCENES else ():
            t0 = time.perf_counter()
            render = dibr(inputs.astype(np.float32), rate, m, outer=outer)  # unrounded: rounding twice costs 0.1-0.2 dB
            views = add_shared_detail_to_views(render, inputs, rate, truth.dtype)
            s = score(views, truth, rate)
            out.append({"case": case, "point": f"{label} ({kind} disparity)",
                        "seconds": round(time.perf_counter() - t0, 3), **s, "device": "host"})
            print(f"  {label + ' (' + kind + ')':<26} {s['psnr_mean']:6.2f} / {s['psnr_min']:6.2f} dB", flush=True)
    lfcl.reconstruct(inputs, rate, disparity=disparity, backend=backend, iterations=1)  # warm caches
    epi = None
    for name in names:
        opts = POINTS[name]
        if isinstance(opts, dict) and "maps" in opts:
            opts = dict(opts)
            which = opts.pop("maps")
            if which not in maps:
                continue  # no ground truth for this scene
            opts["disparity_maps"] = maps[which]
        if isinstance(opts, dict) and opts.get("lenslet") and scene not in LENSLET_SCENES:
            continue
        if opts == "scales+1":
            plan = lfcl.reconstruct_with_info(inputs[:, :1], rate, disparity=disparity, iterations=1).plan
            opts = dict(scales=min(6, plan.scales + 1), iterations=30)
        if isinstance(opts, dict):
            opts = dict(opts)
        t0 = time.perf_counter()
        info = lfcl.reconstruct_with_info(inputs, rate, disparity=disparity, backend=backend, **opts)
        seconds = time.perf_counter() - t0
        s = score(info.views, truth, rate)
        out.append({"case": case, "point": name, "seconds": round(seconds, 3), **s, "device": info.device,
                    "iterations": info.options.iterations, "scales": info.plan.scales,
                    "frames": {k: v for k, v in info.details.items() if "band" in k or "window" in k}})
        print(f"  {name:<26} {s['psnr_mean']:6.2f} / {s['psnr_min']:6.2f} dB  SSIM {s['ssim']:.4f}  {seconds:7.2f} s"
              f"  ({info.options.iterations} it, J={info.plan.scales})", flush=True)
        if keep_epi and name == "best":
            r = rows // 2
            epi = {"case": case, "rate": rate, "truth": truth[:, r], "views": info.views[:, r]}
    return out, epi


COLOURS = {"linear blending": "C3", "strongest DIBR, estimated maps": "C1", "strongest DIBR, ground truth maps": "C2",
           "lfcl's render alone": "k", "fast": "C9", "balanced": "C0", "best": "C4"}


def colour(label: str) -> str:
    """A figure line's colour: the same for a baseline or preset in every case."""
    return next((c for key, c in COLOURS.items() if label.startswith(key)), "0.5")


def summary_table(rows_out: list[dict]) -> list[str]:
    """One line per case: baselines (PSNR mean / min) and presets (PSNR mean / min, seconds)."""
    base = {"linear blending": "blend"}
    for kind in dict.fromkeys(("estimated", "ground truth", *MAP_KINDS)):  # every DIBR through each maps
        for label in [v[0] for v in DIBR_VARIANTS] + ["DIBR unshifted"]:
            short = label.replace("Lanczos-3", "L3").replace("Lanczos-6", "L6")
            base[f"{label} ({kind} disparity)"] = f"{short} {MAP_SHORT[kind]}"
    for label, _ in LENSLET_BASELINES:
        base[f"{label} (estimated disparity)"] = label
    present = {r["point"] for r in rows_out}
    base = {point: short for point, short in base.items() if point in present}  # the columns this run has
    base_cols = list(base)
    preset_cols = list(dict.fromkeys(r["point"] for r in rows_out if r["device"] != "host"))
    # the strongest baseline a user has with estimated maps: blending or any DIBR, through
    # lfcl's maps or the pair matcher's (the maps before 2026-12-22); and lfcl's own render
    # alone (DIBR with the unshifted hypothesis), which the solve starts from
    strongest = ("linear blending",) + dibr_points(MAP_KINDS)
    render_alone = "DIBR unshifted (estimated disparity)"
    head = (["case"] + list(base.values()) + [f"{p} (dB, s)" for p in preset_cols] + ["best/fast time"]
            + [f"{p} - strongest" for p in ("fast", "balanced", "best") if p in preset_cols]
            + [f"{p} - render alone" for p in ("balanced",) if p in preset_cols])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for case in dict.fromkeys(r["case"] for r in rows_out):
        pts = {r["point"]: r for r in rows_out if r["case"] == case}
        cells = [case]
        for c in base_cols:
            cells.append(f"{pts[c]['psnr_mean']:.2f} / {pts[c]['psnr_min']:.2f}" if c in pts else "-")
        for p in preset_cols:
            r = pts.get(p)
            cells.append(f"{r['psnr_mean']:.2f} / {r['psnr_min']:.2f}, {r['seconds']:.1f}" if r else "-")
        ratio = (pts["best"]["seconds"] / pts["fast"]["seconds"]) if "best" in pts and "fast" in pts else None
        cells.append(f"{ratio:.1f}x" if ratio else "-")
        top = max(pts[c]["psnr_mean"] for c in strongest if c in pts)
        cells += [f"{pts[p]['psnr_mean'] - top:+.2f}" if p in pts else "-"
                  for p in ("fast", "balanced", "best") if p in preset_cols]
        cells += [f"{pts[p]['psnr_mean'] - pts[render_alone]['psnr_mean']:+.2f}" if p in pts and render_alone in pts
                  else "-" for p in ("balanced",) if p in preset_cols]
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def write_tables(rows_out: list[dict], path: Path) -> None:
    """The summary table, then a markdown table per case: point, PSNR mean / min, SSIM, seconds, device."""
    device = next((r["device"] for r in rows_out if r["device"] != "host"), "host")
    lines = [f"PSNR mean / min of the left-out views (dB), seconds on {device}:", ""] + summary_table(rows_out) + [""]
    for case in dict.fromkeys(r["case"] for r in rows_out):
        pts = [r for r in rows_out if r["case"] == case]
        lines += [f"**{case}**", "", "| point | PSNR mean | PSNR min | SSIM | seconds | device |",
                  "|---|---:|---:|---:|---:|---|"]
        for r in pts:
            lines.append(f"| {r['point']} | {r['psnr_mean']:.2f} | {r['psnr_min']:.2f} | {r['ssim']:.4f} | "
                         f"{r['seconds']:.2f} | {r['device']} |")
        lines.append("")
    path.write_text("\n".join(lines))


def figure_baselines(rows_out: list[dict], case: str) -> list[tuple[str, dict]]:
    """The baselines a case's figures draw: blending, the strongest DIBR through estimated maps
    (every sampler and maps the summary's "strongest" takes), the same through the true maps where
    the scene has them, and lfcl's render alone; every DIBR of a run is too many lines to read
    (the tables have them all)."""
    host = {r["point"]: r for r in rows_out if r["case"] == case and r["device"] == "host"}
    out = [("linear blending", host["linear blending"])] if "linear blending" in host else []
    for kinds, what in ((MAP_KINDS, "estimated"), (("ground truth",), "ground truth")):
        dibrs = [host[p] for p in dibr_points(kinds) if p in host]
        if dibrs:
            top = max(dibrs, key=lambda r: r["psnr_mean"])
            out.append((f"strongest DIBR, {what} maps: {top['point']}", top))
    if "DIBR unshifted (estimated disparity)" in host:
        out.append(("lfcl's render alone", host["DIBR unshifted (estimated disparity)"]))
    return out


def figures(rows_out: list[dict], epi, out_dir: Path, name: str) -> None:
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no figures", file=sys.stderr)
        return
    cases = list(dict.fromkeys(r["case"] for r in rows_out))
    cols = min(4, len(cases))
    nrows = -(-len(cases) // cols)
    device = next((r["device"] for r in rows_out if r["device"] != "host"), "host")
    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.8 * nrows), squeeze=False)
    for ax, case in zip(axes.flat, cases):
        pts = [r for r in rows_out if r["case"] == case and r["device"] != "host"]
        xy = [(r["seconds"], r["psnr_mean"]) for r in pts]
        front = pareto(xy)
        ax.scatter([x for x, _ in xy], [y for _, y in xy], s=14, color="0.6")
        fx = sorted(xy[i] for i in front)
        ax.plot([x for x, _ in fx], [y for _, y in fx], "o-", color="C0", label="Pareto front")
        for i, r in enumerate(pts):
            if i in front or r["point"] in ("fast", "balanced", "best"):
                ax.annotate(r["point"], xy[i], fontsize=6, xytext=(3, 3), textcoords="offset points")
        for label, r in figure_baselines(rows_out, case):
            ax.axhline(r["psnr_mean"], color=colour(label), ls="--", lw=1, label=label)
        ax.set_xscale("log")
        ax.set_title(case, fontsize=9)
        ax.set_xlabel("seconds (band of rows)")
        ax.set_ylabel("PSNR mean, left-out views (dB)")
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[len(cases):]:
        ax.axis("off")
    fig.suptitle(f"lfcl speed vs accuracy on {device}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out_dir / f"{name}.png", dpi=100)
    plt.close(fig)

    fig, axes = plt.subplots(nrows, cols, figsize=(4.2 * cols, 3.2 * nrows), squeeze=False)
    for ax, case in zip(axes.flat, cases):
        rate = int(case.split(":")[1])
        presets = [(r["point"], r) for r in rows_out
                   if r["case"] == case and r["point"] in ("fast", "balanced", "best")]
        for label, r in figure_baselines(rows_out, case) + presets:
            n = len(r["psnr_views"])
            gaps = n // (rate - 1)
            pos = [g * rate + k for g in range(gaps) for k in range(1, rate)]
            ax.plot(pos, r["psnr_views"], ".-", label=label, lw=1, color=colour(label))
        ax.set_title(case, fontsize=9)
        ax.set_xlabel("view index (inputs at multiples of the rate)")
        ax.set_ylabel("PSNR (dB)")
        ax.legend(fontsize=6)
    for ax in list(axes.flat)[len(cases):]:
        ax.axis("off")
    fig.suptitle("PSNR of each synthesised view along the row", fontsize=9)
    fig.tight_layout()
    fig.savefig(out_dir / f"{name}_views.png", dpi=100)
    plt.close(fig)

    if epi is not None:
        truth = epi["truth"].astype(np.float64)
        rec = epi["views"].astype(np.float64)
        sparse = np.zeros_like(truth)
        sparse[:: epi["rate"]] = truth[:: epi["rate"]]
        err = np.abs(rec - truth).mean(axis=-1) if truth.ndim == 3 else np.abs(rec - truth)
        peak = 255.0 if epi["views"].dtype == np.uint8 else 1.0
        fig, axes = plt.subplots(4, 1, figsize=(10, 6.5))
        for ax, img, title in zip(axes, [sparse, rec, truth], [f"input rows (every {epi['rate']}-th view)",
                                                              "lfcl best", "ground truth"]):
            ax.imshow(np.clip(img / peak, 0, 1), aspect="auto", interpolation="nearest")
            ax.set_title(title, fontsize=8)
            ax.set_yticks([])
        im = axes[3].imshow(err / peak, aspect="auto", cmap="magma", vmin=0, vmax=0.1, interpolation="nearest")
        axes[3].set_title("absolute error (0 .. 0.1 of full scale)", fontsize=8)
        axes[3].set_yticks([])
        fig.colorbar(im, ax=axes[3], orientation="horizontal", fraction=0.08, pad=0.3)
        fig.suptitle(f"EPI of the middle row of the band, {epi['case']}", fontsize=9)
        fig.tight_layout()
        fig.savefig(out_dir / f"{name}_epi.png", dpi=100)
        plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", help=f"scene:rate,... (default: every shared scene: {ALL_CASES})")
    ap.add_argument("--sweep", action="store_true", help=f"every knob (default cases: {DEFAULT_SWEEP_CASES})")
    ap.add_argument("--rows", type=int, default=16, help="rows in the band of each case")
    ap.add_argument("--points", help="comma-separated subset of: " + ", ".join(POINTS))
    ap.add_argument("--epi-case", default="hci_backgammon_row4:4", help="case whose EPI is drawn")
    ap.add_argument("--backend", choices=["opencl", "numpy"])
    ap.add_argument("--name", help="output name (default tradeoff, or sweep with --sweep)")
    ap.add_argument("--replot", action="store_true",
                    help="only redo tables and figures from NAME.json (and NAME_epi.npz)")
    args = ap.parse_args(argv)
    names = args.points.split(",") if args.points else (list(POINTS) if args.sweep else PRESET_POINTS)
    unknown = [n for n in names if n not in POINTS]
    if unknown:
        ap.error(f"unknown points {unknown}; choose from {list(POINTS)}")
    cases = args.cases or (DEFAULT_SWEEP_CASES if args.sweep else ALL_CASES)
    name = args.name or ("sweep" if args.sweep else "tradeoff")
    out_dir = ROOT / "bench" / "out"
    out_dir.mkdir(parents=True, exist_ok=True)
    rows_out, epi = [], None
    if args.replot:
        rows_out = json.loads((out_dir / f"{name}.json").read_text())
        npz = out_dir / f"{name}_epi.npz"
        if npz.exists():
            with np.load(npz) as z:
                epi = {"case": str(z["case"]), "rate": int(z["rate"]), "truth": z["truth"], "views": z["views"]}
        cases = ""
    for case in filter(None, cases.split(",")):
        scene = case.split(":")[0]
        folder = COLUMN_CASES[scene][0] if scene in COLUMN_CASES else scene
        if folder != "synthetic" and not (DATA / folder).is_dir():
            print(f"{case}: {DATA / folder} not found, skipped", file=sys.stderr)
            continue
        out, e = run_case(case, names, args.rows, args.backend, case == args.epi_case)
        rows_out += out
        if e is not None:
            epi = e
            np.savez(out_dir / f"{name}_epi.npz", **e)
        (out_dir / f"{name}.json").write_text(json.dumps(rows_out, indent=1))  # partial results survive
    with open(out_dir / f"{name}.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "point", "psnr_mean", "psnr_min", "ssim", "seconds", "iterations", "device"])
        for r in rows_out:
            w.writerow([r["case"], r["point"], f"{r['psnr_mean']:.3f}", f"{r['psnr_min']:.3f}", f"{r['ssim']:.4f}",
                        r["seconds"], r.get("iterations", ""), r["device"]])
    write_tables(rows_out, out_dir / f"{name}.md")
    figures(rows_out, epi, out_dir, name)
    print(f"wrote {out_dir / name}.json/.csv/.md/.png", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
