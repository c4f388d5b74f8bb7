"""The per-view disparity maps' matcher (``matcher`` of :func:`lfcl.disparity.disparity_maps`) per band.

lfcl estimates the maps its render and the DIBR baselines use. The two-sided matcher (the
default since 2026-12-22) matches each view against both neighbours at once and checks the
maps against each other; the pair matcher (before) matched each view against its right
neighbour and checked by matching back. This bench renders every band through the maps of
each: DIBR (the strongest of ``tradeoff.DIBR_VARIANTS``: Keys cubic, Lanczos-3 and Lanczos-6,
two-view and with the outer views as ``auto`` chooses) and lfcl's render alone (the guide's,
no solve), and scores the left-out views: the 13 central bands of ``bench/tradeoff.py`` and,
held out (the matcher was chosen on the central bands and Tower's rows), two off-centre
bands of each shared row scene and every row and column of HCI Tower 4-D
(``bench/sampler.py``'s cases).

    python bench/maps.py                          # -> bench/out/maps.json (about 10 min here)
    python bench/maps.py --matcher two-sided-equiangular --against two-sided-parabola --out bench/out/maps_equi.json
    python bench/maps.py --matcher two-sided --against two-sided-parabola --out bench/out/maps_hybrid.json

``--matcher`` (default: lfcl's, ``two-sided``) is scored against ``--against`` (default:
``pair``; ``bench/results/maps.json`` is the parabola fit's maps, lfcl's then, against it);
``bench/results/maps_equi.json`` is the equiangular sub-pixel fit against the parabola and
``maps_hybrid.json`` the hybrid fit, lfcl's default since, against it (the last two commands).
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
from tradeoff import DIBR_VARIANTS, guide_render  # noqa: E402
from unshifted import evaluate_bands  # noqa: E402

from lfcl.baselines import dibr  # noqa: E402
from lfcl.disparity import MATCHERS  # noqa: E402


def renders(part: str, label: str, truth: np.ndarray, maps: np.ndarray, rate: int) -> dict:
    inputs = truth[::rate]
    best = max(score(dibr(inputs, rate, maps, sampler, outer=outer), truth, rate)["psnr_mean"]
               for _, sampler, outer in DIBR_VARIANTS)
    return {"part": part, "case": label, "rate": rate, "dibr": best,
            "render": score(guide_render(inputs, rate, maps), truth, rate)["psnr_mean"]}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "maps.json")
    ap.add_argument("--matcher", choices=MATCHERS, default=MATCHERS[0],
                    help="the matcher scored (default: %(default)s)")
    ap.add_argument("--against", choices=MATCHERS, default="pair",
                    help="the matcher it is scored against (default: %(default)s)")
    args = ap.parse_args(argv)
    if args.matcher == args.against:
        ap.error(f"--matcher and --against are both {args.matcher}: give two different matchers")
    t0 = time.perf_counter()
    new, old = args.matcher, args.against
    by_matcher = {}
    for matcher in (new, old):
        results = evaluate_bands(renders, matcher)
        if results is None:
            return 2
        by_matcher[matcher] = results
    cases = []
    for now, before in zip(by_matcher[new], by_matcher[old]):
        case = {"part": now["part"], "case": now["case"], "rate": now["rate"]}
        for what in ("dibr", "render"):
            case[f"{what} {new}"], case[f"{what} {old}"] = now[what], before[what]
        cases.append(case)
        print(f"{case['part']:<8} {case['case']:<42} DIBR {case[f'dibr {old}']:6.2f} -> {case[f'dibr {new}']:6.2f}"
              f" dB ({case[f'dibr {new}'] - case[f'dibr {old}']:+.2f}) | render {case[f'render {old}']:6.2f} ->"
              f" {case[f'render {new}']:6.2f} ({case[f'render {new}'] - case[f'render {old}']:+.2f})", flush=True)
    summary = {}
    for part in ("central", "bands", "tower4d", "all"):
        rs = [c for c in cases if part in ("all", c["part"])]
        summary[part] = {"cases": len(rs)}
        for what in ("dibr", "render"):
            gain = np.array([c[f"{what} {new}"] - c[f"{what} {old}"] for c in rs])
            worst = rs[int(gain.argmin())]["case"]
            summary[part][what] = {"mean_gain_db": float(gain.mean()), "worst_db": float(gain.min()),
                                   "worst_case": worst, "best_db": float(gain.max()),
                                   "below_minus_0.05": int((gain < -0.05).sum()),
                                   "above_0.05": int((gain > 0.05).sum())}
            s = summary[part][what]
            print(f"{part:<8} {len(rs)} cases, {what:<6}: mean {s['mean_gain_db']:+.3f} dB, worst {s['worst_db']:+.2f}"
                  f" ({worst}), best {s['best_db']:+.2f}; {s['below_minus_0.05']} below -0.05, "
                  f"{s['above_0.05']} above +0.05")
    write_cases(args.out, cases, t0, summary=summary)
    return 0


if __name__ == "__main__":
    sys.exit(main())
