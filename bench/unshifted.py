"""The render's unshifted hypothesis (``GuideOptions.unshifted``) against DIBR alone, per band.

lfcl's guide render is DIBR through the maps, with one more hypothesis per pixel: the two
inputs taken unshifted (their linear blend), wherever the two inputs agree better that way
than warped and the maps' disparity is at most ``unshifted`` px between inputs
(:func:`lfcl.guide.unshifted_weight`). This bench renders every case with the disparity
limits below (0: plain DIBR, the sampler ``auto`` picks) and scores the left-out views, no
solve: the 13 central bands of ``bench/tradeoff.py``, two off-centre bands of each shared row
scene, and every row and column of HCI Tower 4-D (``bench/sampler.py``'s cases), with the maps
lfcl estimates. The limit (UNSHIFTED_LIMIT) was chosen on these cases, so this is a record of
that choice, not a held-out check.

    python bench/unshifted.py                     # -> bench/out/unshifted.json (about 4 min here)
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
from sampler import ROWS, band_cases, tower4d_cases  # noqa: E402
from tradeoff import ALL_CASES, DATA, MAP_KINDS, guide_renders, load_case  # noqa: E402

from lfcl.disparity import DEFAULT_MATCHER  # noqa: E402
from lfcl.guide import UNSHIFTED_LIMIT  # noqa: E402

LIMITS = (0.0, 1.5, 2.0, 2.5, 3.0, 99.0)  # 0: plain DIBR; UNSHIFTED_LIMIT is one of them


def cases(matcher: str = DEFAULT_MATCHER):
    """Every band (part, label, truth, the inputs' maps by ``matcher``, rate)."""
    kind = next(k for k, m in MAP_KINDS.items() if m == matcher)
    for case in ALL_CASES.split(","):
        scene, rate = case.split(":")
        truth, _, maps = load_case(scene, int(rate), ROWS)
        yield "central", case, truth, maps[kind], int(rate)
    for label, truth, maps, rate in band_cases(matcher):
        yield "bands", f"{label} x{rate}", truth, maps, rate
    for label, truth, maps, rate in tower4d_cases(matcher):
        yield "tower4d", f"{label} x{rate}", truth, maps, rate


def evaluate_bands(evaluate, matcher: str = DEFAULT_MATCHER) -> list[dict] | None:
    """``evaluate(part, label, truth, maps, rate)`` on every case of :func:`cases`, or None
    (and a message) where ../shared/data is missing."""
    if not (DATA / "hci_tower_4d").is_dir():
        print(f"{DATA} not found: this bench needs ../shared/data", file=sys.stderr)
        return None
    return [evaluate(*c) for c in cases(matcher)]


def evaluate(part: str, label: str, truth: np.ndarray, maps: np.ndarray, rate: int) -> dict:
    inputs = truth[::rate]
    interpolation, renders = guide_renders(inputs, rate, maps, LIMITS)
    case = {"part": part, "case": label, "rate": rate, "interpolation": interpolation}
    for limit, views in renders.items():
        case[f"limit {limit:g}"] = score(views, truth, rate)["psnr_mean"]
    plain = case["limit 0"]
    print(f"{part:<8} {label:<42} DIBR {plain:6.2f} dB | "
          + " ".join(f"{k[6:]} {case[k] - plain:+.2f}" for k in case if k.startswith("limit ") and k != "limit 0"),
          flush=True)
    return case


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "unshifted.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    results = evaluate_bands(evaluate)
    if results is None:
        return 2
    summary = []
    for limit in LIMITS[1:]:
        gains = np.array([r[f"limit {limit:g}"] - r["limit 0"] for r in results])
        worst = results[int(gains.argmin())]["case"]
        summary.append({"limit": limit, "mean_gain_db": float(gains.mean()), "worst_db": float(gains.min()),
                        "worst_case": worst, "below_minus_0.01": int((gains < -0.01).sum()),
                        "above_0.05": int((gains > 0.05).sum())})
        mark = "  <- UNSHIFTED_LIMIT" if limit == UNSHIFTED_LIMIT else ""
        print(f"limit {limit:g} px: mean {gains.mean():+.3f} dB over {len(gains)} cases, worst {gains.min():+.2f}"
              f" ({worst}), {summary[-1]['below_minus_0.01']} below -0.01, {summary[-1]['above_0.05']} above"
              f" +0.05{mark}")
    write_cases(args.out, results, t0, limits=summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
