"""PSNR against the disparity of the scene: does quality depend on where a disparity falls?

One unoccluded fronto-parallel layer with an exactly shiftable texture (a sum of sinusoids:
"broadband", flat to 0.45 cycles/px; "natural", amplitude ~ 1/f) is seen by n views at rate R;
its disparity d sweeps the given range 0 .. D px between inputs (D = R dense rows per gap, so
the frame needs J = log2 D scales) in small steps; each point is the mean PSNR of the left-out
views (a border of D px cropped: content that enters the field of view between inputs).
Variants, all through lfcl.reconstruct with the range 0 .. D given:

* "published frame, unguided": the authors' frame, today's unguided solve (balanced preset);
* "tight frame, unguided": lfcl's tight frame (lfcl/tightframe.py), density 2;
* "guided (default)": the default, disparity-guided solve;
* "guided, Lanczos-3 render": the same with the render's sampler fixed to Lanczos-3 (what
  ``auto`` picked at every point before Lanczos-6 joined the choice, 2026-12-22);
* "guided, refined maps": the same with the sub-pixel refinement of its disparity maps;
* "guided, parabola maps": the same with the maps' parabola sub-pixel fit (the default's maps
  before the hybrid fit, 2026-12-22);
* "guided, last level 0.02": the same with the threshold schedule ending at 0.02 (the
  default's before 2026-12-24);
* "guided, hybrid maps": the same with the maps' hybrid fit alone, its bias not cancelled by
  the half-shifted match (``matcher="two-sided"``, the default's maps before 2026-12-24).

    python bench/slopes.py                     # D = 4, 8, 16, 32; both textures
    python bench/slopes.py --steps 8 --dense 4,8 --textures broadband

Output: bench/out/slopes.json and docs/slopes.png (one panel per D and texture).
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

import lfcl  # noqa: E402
from lfcl.guide import GuideOptions  # noqa: E402
from lfcl.metrics import psnr  # noqa: E402
from lfcl.synthetic import layer_views  # noqa: E402

VARIANTS = {
    "published frame, unguided": dict(guide="none", frame="authors"),
    "tight frame, unguided": dict(guide="none", frame="tight", frame_density=2.0),
    "guided (default)": dict(),
    "guided, Lanczos-3 render": dict(guide_options=GuideOptions(interpolation="lanczos3")),
    "guided, refined maps": dict(guide_options=GuideOptions(refine_maps=True)),
    # the maps' parabola sub-pixel fit: the default before 2026-12-22's hybrid fit
    "guided, parabola maps": dict(guide_options=GuideOptions(matcher="two-sided-parabola")),
    # the guided threshold schedule ending at 0.02: the default before 2026-12-24 (lfcl.presets.LAMBDA_MIN)
    "guided, last level 0.02": dict(lambda_min=0.02),
    # the maps' hybrid fit without the half-shifted match that cancels its bias: the default before 2026-12-24
    "guided, hybrid maps": dict(guide_options=GuideOptions(matcher="two-sided")),
}


def sweep(dense: int, kind: str, steps: float, n: int, variants: dict = VARIANTS) -> dict:
    rate = dense
    ds = np.round(np.arange(0, dense + 1e-9, 1.0 / steps), 4)
    border = dense
    result = {"dense_step": dense, "texture": kind, "disparities": ds.tolist(), "inputs": n, "psnr": {}, "seconds": {}}
    for name, opts in variants.items():
        values, t0 = [], time.perf_counter()
        for d in ds:
            truth = layer_views(float(d), n, rate, kind)
            out = lfcl.reconstruct(truth[::rate], rate, disparity=(0, dense), **opts)
            values.append(float(np.mean([psnr(out[k][:, border:-border], truth[k][:, border:-border], 1.0)
                                         for k in range(len(truth)) if k % rate])))
        result["psnr"][name] = values
        result["seconds"][name] = round(time.perf_counter() - t0, 2)
        v = np.array(values)
        whole = v[np.isclose(ds, np.round(ds))]
        print(f"D={dense:2d} {kind:9s} {name:28s} mean {v.mean():6.2f}  min {v.min():6.2f}  max {v.max():6.2f}  "
              f"spread {v.max() - v.min():5.2f}  whole-px mean {whole.mean():6.2f}  ({time.perf_counter() - t0:.0f} s)",
              flush=True)
    return result


def figure(results: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    dense = sorted({r["dense_step"] for r in results})
    textures = list(dict.fromkeys(r["texture"] for r in results))
    fig, axes = plt.subplots(len(textures), len(dense), figsize=(3.8 * len(dense), 3.0 * len(textures)),
                             squeeze=False)
    for r in results:
        ax = axes[textures.index(r["texture"])][dense.index(r["dense_step"])]
        for name, values in r["psnr"].items():  # one colour per variant in every panel
            ax.plot(r["disparities"], values, ".-", lw=1, ms=3, label=name, color=f"C{list(VARIANTS).index(name)}")
        ax.set_title(f"D = {r['dense_step']}, {r['texture']} texture", fontsize=8)
        ax.set_xlabel("disparity between inputs (px)", fontsize=7)
        ax.set_ylabel("PSNR left-out views (dB)", fontsize=7)
        ax.tick_params(labelsize=7)
    axes[0][0].legend(fontsize=6)
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--dense", default="4,8,16,32", help="dense rows per gap D (= the rate), comma-separated")
    ap.add_argument("--textures", default="broadband,natural")
    ap.add_argument("--steps", type=int, default=3, help="disparities per px for D <= 8 (above: 25 points in all)")
    ap.add_argument("--inputs", type=int, default=3)
    ap.add_argument("--variants", help="';'-separated subset of: " + "; ".join(VARIANTS))
    ap.add_argument("--merge", type=Path, help="an earlier slopes.json: the variants run now replace theirs in it")
    args = ap.parse_args(argv)
    variants = {k: VARIANTS[k] for k in args.variants.split(";")} if args.variants else VARIANTS
    out_dir = ROOT / "bench" / "out"
    out_dir.mkdir(parents=True, exist_ok=True)
    results = json.loads(args.merge.read_text()) if args.merge else []
    for dense in map(int, args.dense.split(",")):
        steps = args.steps if dense <= 8 else 24 / dense  # points per px: 25 points over the range above D = 8
        for kind in args.textures.split(","):
            new = sweep(dense, kind, steps, args.inputs, variants)
            old = next((r for r in results if (r["dense_step"], r["texture"]) == (dense, kind)), None)
            if old is not None and old["disparities"] == new["disparities"]:
                old["psnr"].update(new["psnr"])
                old["seconds"].update(new["seconds"])
            else:
                results.append(new)
            (out_dir / "slopes.json").write_text(json.dumps(results, indent=1))
    figure(results, ROOT / "docs" / "slopes.png")
    print(f"wrote {out_dir / 'slopes.json'} and docs/slopes.png", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
