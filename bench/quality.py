"""Quality and time of lfcl on the real light fields in ../shared/data, next to baselines.

For each scene and rate R, every R-th view is the input and the views left out are the
ground truth.  Reported per case: mean and min PSNR over the left-out views (RGB, peak
255), mean SSIM, seconds, for

* lfcl (defaults: sub-pixel cubic shears, tight FFT sizes, DORE-30) on the default device;
* the published pipeline as lfcl can emulate it: rounded pre/post shifts, a 256-row EPI,
  Gao's low-pass start, the authors' dual frame as is (lfcl caps its partition of unity),
  D = 2^J dense rows per gap (the authors' J = 3 frame for ranges up to 8 px), DORE-30;
* linear blending of the two nearest inputs.

The disparity range is what the CLI would use: HCI ``parameters.cfg`` where the folder has
one (times R), else lfcl's estimate from the input views.  To keep a run within minutes
on a 2-core machine the scenes are cut to bands of image rows (``--bands``, ``--rows``);
the figures say so.  Output: a markdown table on stdout and JSON in bench/out/.

    python bench/quality.py [--scenes a,b] [--bands 2] [--rows 16] [--backend opencl]
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import lfcl  # noqa: E402
from lfcl.baselines import blend  # noqa: E402
from lfcl.disparity import estimate_disparity  # noqa: E402
from lfcl.io import hci_disparity_range, read_folder  # noqa: E402
from lfcl.metrics import psnr, ssim  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
CASES = {
    "hci_backgammon_row4": (2, 4),
    "hci_tower_row4": (2, 4),
    "lytro_2067_row05": (2, 4),
    "stanford_amethyst_row00": (2, 4, 8),
}


def band_rows(height: int, bands: int, rows: int) -> list[slice]:
    """``bands`` bands of ``rows`` image rows spread evenly over the image height."""
    starts = np.linspace(0, height - rows, bands + 2)[1:-1].round().astype(int)
    return [slice(int(s), int(s) + rows) for s in starts]


def score(views: np.ndarray, truth: np.ndarray, rate: int) -> dict:
    left = [k for k in range(len(truth)) if k % rate]
    p = [psnr(views[k], truth[k]) for k in left]
    s = [ssim(views[k], truth[k]) for k in left]
    return {"psnr_mean": float(np.mean(p)), "psnr_min": float(np.min(p)), "ssim": float(np.mean(s)),
            "psnr_views": [round(v, 3) for v in p]}


def write_cases(path: Path, cases: list, started: float, **summary) -> None:
    """The per-case benches' output: ``{"cases": ..., **summary, "seconds": ...}`` as JSON at
    ``path`` (seconds since ``started``, a :func:`time.perf_counter` reading), and a line on
    stdout."""
    seconds = time.perf_counter() - started
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"cases": cases, **summary, "seconds": round(seconds, 1)}, indent=1))
    print(f"{len(cases)} cases in {seconds:.0f} s -> {path}")


def published_options(drange: float, rate: int) -> dict:
    scales = max(3, math.ceil(math.log2(max(drange, 1.0))))
    return dict(shear="nearest", min_height=256, scales=scales, dense_step=2**scales, init="lowpass", dual="authors")


def run_case(scene: str, rate: int, bands: list[slice], backend: str | None, published: bool = True) -> dict:
    folder = read_folder(DATA / scene)
    full = folder.views
    n_in = (len(full) - 1) // rate + 1
    truth_all = full[: (n_in - 1) * rate + 1]
    inputs_all = truth_all[::rate]
    cfg = hci_disparity_range(DATA / scene)
    if cfg is not None:
        disparity, source = (cfg[0] * rate, cfg[1] * rate), "parameters.cfg"
    else:
        disparity, source = estimate_disparity(inputs_all), "estimated"
    drange = disparity[1] - disparity[0]
    variants = {"lfcl": {}}
    if published:
        variants["published"] = published_options(drange, rate)
    results = {"scene": scene, "rate": rate, "views_in": n_in, "disparity": disparity, "disparity_source": source,
               "rows": [[b.start, b.stop] for b in bands]}
    for name, opts in variants.items():
        outs, seconds, info = [], 0.0, None
        for b in bands:
            t0 = time.perf_counter()
            info = lfcl.reconstruct_with_info(inputs_all[:, b], rate, disparity=disparity, backend=backend, **opts)
            seconds += time.perf_counter() - t0
            outs.append(info.views)
        views = np.concatenate(outs, axis=1)
        truth = np.concatenate([truth_all[:, b] for b in bands], axis=1)
        results[name] = {**score(views, truth, rate), "seconds": round(seconds, 2), "device": info.device,
                         "frame": {"scales": info.plan.scales, "dense_step": info.plan.dense_step,
                                   "epi": [info.plan.epi_height, info.plan.epi_width]}}
    truth = np.concatenate([truth_all[:, b] for b in bands], axis=1)
    t0 = time.perf_counter()
    blended = blend(truth[::rate], rate)
    results["blend"] = {**score(blended, truth, rate), "seconds": round(time.perf_counter() - t0, 3)}
    return results


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--scenes", help="comma-separated subset of " + ", ".join(CASES))
    ap.add_argument("--rates", help="comma-separated subset of the rates")
    ap.add_argument("--no-published", action="store_true", help="skip the published-pipeline emulation")
    ap.add_argument("--bands", type=int, default=2)
    ap.add_argument("--rows", type=int, default=16)
    ap.add_argument("--backend", choices=["opencl", "numpy"])
    ap.add_argument("--out", default=str(ROOT / "bench" / "out" / "quality.json"))
    args = ap.parse_args(argv)
    if not DATA.is_dir():
        print(f"no shared data at {DATA}", file=sys.stderr)
        return 1
    scenes = args.scenes.split(",") if args.scenes else list(CASES)
    rates_filter = {int(r) for r in args.rates.split(",")} if args.rates else None
    rows = []
    for scene in scenes:
        height = read_folder(DATA / scene).views.shape[1]
        bands = band_rows(height, args.bands, args.rows)
        for rate in CASES[scene]:
            if rates_filter and rate not in rates_filter:
                continue
            r = run_case(scene, rate, bands, args.backend, not args.no_published)
            rows.append(r)
            print(
                f"{scene} x{rate}: disparity {r['disparity'][0]:+.2f}..{r['disparity'][1]:+.2f} "
                f"({r['disparity_source']}) "
                f"lfcl {r['lfcl']['psnr_mean']:.2f}/{r['lfcl']['psnr_min']:.2f} dB {r['lfcl']['seconds']} s | "
                f"published {r.get('published', {}).get('psnr_mean', float('nan')):.2f} | "
                f"blend {r['blend']['psnr_mean']:.2f}",
                file=sys.stderr, flush=True,
            )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=1))
    print("| scene | rate | disparity between inputs (px) | lfcl PSNR mean / min | lfcl SSIM | lfcl s | "
          "published PSNR mean | blend PSNR mean / min | blend SSIM | lfcl - blend |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        lf, pb, bl = r["lfcl"], r.get("published", {"psnr_mean": float("nan")}), r["blend"]
        print(f"| {r['scene']} | x{r['rate']} | {r['disparity'][0]:+.1f} .. {r['disparity'][1]:+.1f} "
              f"({r['disparity_source']}) | {lf['psnr_mean']:.2f} / {lf['psnr_min']:.2f} | {lf['ssim']:.4f} | "
              f"{lf['seconds']:.1f} | {pb['psnr_mean']:.2f} | {bl['psnr_mean']:.2f} / {bl['psnr_min']:.2f} | "
              f"{bl['ssim']:.4f} | {lf['psnr_mean'] - bl['psnr_mean']:+.2f} |")
    device = rows[0]["lfcl"]["device"] if rows else "-"
    print(f"\nDevice: {device}. Bands: {args.bands} x {args.rows} image rows per scene.")
    print(json.dumps({"quality": [{k: r[k] for k in ("scene", "rate")} | {
        "lfcl": r["lfcl"]["psnr_mean"], "published": r.get("published", {}).get("psnr_mean"),
        "blend": r["blend"]["psnr_mean"]}
        for r in rows]}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
