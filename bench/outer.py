"""The render's outer views (``outer`` of :func:`lfcl.baselines.dibr`, ``GuideOptions.outer``) per band.

DIBR renders a view between inputs i and i + 1 from those two; with the outer views it also
mixes in inputs i - 1 and i + 2 where they see the same surface and agree with the two-view
render (:func:`lfcl.baselines.mix_outer_views`; their photometric spread OUTER_SPREAD x the
median difference of two aligned inputs). ``auto`` takes them where a leave-one-out on the
inputs (each inner input rendered from its neighbours, with and without the next ones; with
3 inputs each end one from its neighbour, with and without the far end:
:func:`lfcl.baselines.outer_view_errors`) says they predict the inputs better. This bench
renders every case with DIBR (the sampler ``auto`` picks) two-view, with the outer views
at three spreads, and as ``auto`` chooses, and scores the left-out views, no solve: the 13 central bands of
``bench/tradeoff.py`` (on which OUTER_SPREAD was chosen), and as a held-out check two
off-centre bands of each shared row scene and every row and column of HCI Tower 4-D
(``bench/sampler.py``'s cases), with the maps lfcl estimates.

    python bench/outer.py                         # -> bench/out/outer.json (about 4 min here)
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
from unshifted import evaluate_bands  # noqa: E402

from lfcl.baselines import OUTER_SPREAD, choose_interpolation, dibr, outer_view_errors  # noqa: E402

SPREADS = (4.0, 8.0, 16.0)  # x the median difference of two aligned inputs; OUTER_SPREAD is one of them


def evaluate(part: str, label: str, truth: np.ndarray, maps: np.ndarray, rate: int) -> dict:
    inputs = truth[::rate]
    floats = inputs.astype(np.float64)
    sampler = choose_interpolation(floats, maps)
    evidence = outer_view_errors(floats, maps)
    case = {"part": part, "case": label, "rate": rate, "inputs": len(inputs), "interpolation": sampler,
            "loo_two": evidence.two[sampler], "loo_four": evidence.four[sampler], "pixels": evidence.pixels,
            "auto": bool(evidence.choice(sampler))}
    case["two"] = score(dibr(inputs, rate, maps, sampler), truth, rate)["psnr_mean"]
    for spread in SPREADS:
        views = dibr(inputs, rate, maps, sampler, outer=True, outer_spread=spread)
        case[f"outer {spread:g}"] = score(views, truth, rate)["psnr_mean"]
    case["chosen"] = case[f"outer {OUTER_SPREAD:g}"] if case["auto"] else case["two"]
    ratio = f"{case['loo_four'] / case['loo_two']:.3f}" if case["pixels"] else "  -  "
    print(f"{part:<8} {label:<42} DIBR {case['two']:6.2f} dB | outer "
          + " ".join(f"{s:g}: {case[f'outer {s:g}'] - case['two']:+.2f}" for s in SPREADS)
          + f" | leave-one-out {ratio} -> {'on ' if case['auto'] else 'off'} {case['chosen'] - case['two']:+.2f}",
          flush=True)
    return case


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "outer.json")
    args = ap.parse_args(argv)
    t0 = time.perf_counter()
    results = evaluate_bands(evaluate)
    if results is None:
        return 2
    summary = {}
    for part in ("central", "bands", "tower4d", "all"):
        rs = [r for r in results if part in ("all", r["part"])]
        outer = np.array([r[f"outer {OUTER_SPREAD:g}"] - r["two"] for r in rs])
        chosen = np.array([r["chosen"] - r["two"] for r in rs])
        right = sum((r["auto"] == (o > 0)) or abs(o) < 0.005 for r, o in zip(rs, outer))
        summary[part] = {"cases": len(rs), "outer_mean_db": float(outer.mean()), "outer_worst_db": float(outer.min()),
                         "auto_mean_db": float(chosen.mean()), "auto_worst_db": float(chosen.min()),
                         "auto_on": sum(r["auto"] for r in rs), "auto_right": int(right),
                         "oracle_mean_db": float(np.maximum(outer, 0).mean())}
        s = summary[part]
        print(f"{part:<8} {len(rs)} cases: outer always {s['outer_mean_db']:+.3f} dB "
              f"(worst {s['outer_worst_db']:+.2f}), "
              f"auto {s['auto_mean_db']:+.3f} (worst {s['auto_worst_db']:+.2f}; on for {s['auto_on']}, "
              f"the better choice (or within 0.005 dB) on {right}), the better of the two {s['oracle_mean_db']:+.3f}")
    write_cases(args.out, results, t0, summary=summary, outer_spread=OUTER_SPREAD)
    return 0


if __name__ == "__main__":
    sys.exit(main())
