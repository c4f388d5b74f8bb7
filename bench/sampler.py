"""A held-out check of the render sampler's choice (``lfcl.baselines.choose_interpolation``).

The choice's 1 % margins for Keys cubic and Lanczos-6 against Lanczos-3 (``CUBIC_MARGIN``,
``LANCZOS6_MARGIN``) were set on the 11 central 32-row bands of ``bench/tradeoff.py``. This
bench scores the same rule where it was not set: every
row and every column of HCI Tower 4-D (its central 32 rows, columns transposed as the grid
pass sees them) and two off-centre bands (at 1/4 and 3/4 of the height) of each shared row
scene, at the tradeoff bench's rates, with the maps lfcl estimates. For each case: the
leave-one-out errors the choice sees, its pick, and DIBR with each kernel against the truth
(the pick is right where its DIBR is the highest of the three); then what other margins for
Keys cubic would have picked on the same cases, for the README. The tuned central bands are listed for reference.

    python bench/sampler.py                       # -> bench/out/sampler.json (about 3 min here)
    python bench/sampler.py --part tower4d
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

from quality import score, write_cases  # noqa: E402
from tradeoff import ALL_CASES, COLUMN_CASES, DATA, band_case, load_case  # noqa: E402

from lfcl.baselines import CUBIC_MARGIN, INTERPOLATIONS, SamplerEvidence, dibr, interpolation_errors  # noqa: E402
from lfcl.disparity import DEFAULT_MATCHER  # noqa: E402
from lfcl.grid import grid_column  # noqa: E402
from lfcl.io import hci_disparity_range, read_folder, read_grid  # noqa: E402

ROWS = 32
ROW_SCENES = {"hci_tower_row4": (2, 4), "hci_backgammon_row4": (2, 4), "lytro_2067_row05": (2, 4),
              "stanford_amethyst_row00": (2, 4, 8)}
MARGINS = (0.0, 0.002, 0.004, 0.006, 0.008, 0.01, 0.015, 0.02)


def pick(case: dict, margin: float) -> str:
    """What :meth:`SamplerEvidence.choice` picks from a case's stored evidence with another
    margin for Keys cubic (Lanczos-6's margin as in the library)."""
    errors = {k: case[f"loo_{k}"] for k in INTERPOLATIONS}
    return SamplerEvidence(errors, case["pixels"], case["sampled"], case.get("whole_error", 0.0),
                           case.get("signal", 0.0)).choice(margin)


def best_dibr(case: dict) -> float:
    return max(case[f"dibr_{k}"] for k in INTERPOLATIONS)


def evaluate(part: str, label: str, truth: np.ndarray, maps: np.ndarray, rate: int) -> dict:
    inputs = truth[::rate]
    evidence = interpolation_errors(inputs, maps)
    case = {"part": part, "case": label, "rate": rate, "choice": evidence.choice(),
            "pixels": evidence.pixels, "sampled": evidence.sampled,
            "whole_error": evidence.whole_error, "signal": evidence.signal,
            **{f"loo_{k}": evidence.errors[k] for k in INTERPOLATIONS}}
    for kernel in INTERPOLATIONS:
        case[f"dibr_{kernel}"] = score(dibr(inputs, rate, maps, kernel), truth, rate)["psnr_mean"]
    case["loss"] = best_dibr(case) - case[f"dibr_{case['choice']}"]
    verdict = "right" if case["loss"] == 0 else f"wrong by {case['loss']:.2f} dB"
    ratios = {k: case[f"loo_{k}"] / case["loo_lanczos3"] - 1 if case["loo_lanczos3"] else float("nan")
              for k in ("cubic", "lanczos6")}
    print(f"{part:<8} {label:<30} x{rate}  leave-one-out against Lanczos-3: cubic {100 * ratios['cubic']:+6.2f} %, "
          f"Lanczos-6 {100 * ratios['lanczos6']:+6.2f} %  picks {case['choice']:<8}"
          f"  DIBR cubic {case['dibr_cubic']:.2f}  Lanczos-3 {case['dibr_lanczos3']:.2f}"
          f"  Lanczos-6 {case['dibr_lanczos6']:.2f} dB  {verdict}", flush=True)
    return case


def tower4d_cases(matcher: str = DEFAULT_MATCHER):
    grid = read_grid(DATA / "hci_tower_4d").loaded()
    y0 = grid.shape[2] // 2 - ROWS // 2
    for kind, count in (("row", grid.shape[0]), ("column", grid.shape[1])):
        for i in range(count):
            line = grid[i] if kind == "row" else grid_column(grid, i)
            for rate in (2, 4):
                truth, _, maps = band_case(line, rate, ROWS, y0, matcher=matcher)
                yield f"tower 4-D {kind} {i}", truth, maps, rate


def band_cases(matcher: str = DEFAULT_MATCHER):
    for name, rates in ROW_SCENES.items():
        full = read_folder(DATA / name).views
        for frac in (0.25, 0.75):
            y0 = int(full.shape[1] * frac) - ROWS // 2
            for rate in rates:
                truth, _, maps = band_case(full, rate, ROWS, y0, hci_disparity_range(DATA / name), matcher)
                yield f"{name} rows {y0}:{y0 + ROWS}", truth, maps, rate


def tuned_cases():
    for case in ALL_CASES.split(","):
        scene, rate = case.split(":")
        if scene in COLUMN_CASES:  # added after the margin was set; in the tower4d part
            continue
        truth, _, maps = load_case(scene, int(rate), ROWS)
        for kind, m in maps.items():
            yield f"{scene} ({kind} maps)", truth, m, int(rate)


PARTS = {"tower4d": tower4d_cases, "bands": band_cases, "tuned": tuned_cases}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--part", choices=[*PARTS, "all"], default="all")
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "sampler.json")
    args = ap.parse_args(argv)
    if not (DATA / "hci_tower_4d").is_dir():
        print(f"{DATA} not found: this bench needs ../shared/data", file=sys.stderr)
        return 2
    t0 = time.perf_counter()
    parts = list(PARTS) if args.part == "all" else [args.part]
    cases = [evaluate(part, *c) for part in parts for c in PARTS[part]()]
    held_out = [c for c in cases if c["part"] != "tuned"]
    summary = []
    for margin in MARGINS:
        losses = [best_dibr(c) - c[f"dibr_{pick(c, margin)}"] for c in held_out]
        summary.append({"margin": margin, "right": sum(x == 0 for x in losses), "cases": len(losses),
                        "mean_loss_db": float(np.mean(losses)) if losses else 0.0,
                        "worst_loss_db": float(np.max(losses)) if losses else 0.0})
        mark = "  <- CUBIC_MARGIN" if margin == CUBIC_MARGIN else ""
        print(f"held out, margin {100 * margin:.1f} %: {summary[-1]['right']} of {len(losses)} right, mean loss "
              f"{summary[-1]['mean_loss_db']:.3f} dB, worst {summary[-1]['worst_loss_db']:.2f} dB{mark}")
    write_cases(args.out, cases, t0, margins=summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
