"""Speed against accuracy: sweep the knobs that cost time, on real bands and a synthetic scene.

Each point is one reconstruction of a band of image rows (every R-th view in, the others
are the truth) with one knob changed from lfcl's defaults; reported: mean and min PSNR of
the left-out views, mean SSIM, seconds, device.  Output: bench/out/tradeoff.json and .csv,
and bench/out/tradeoff.png (PSNR against seconds per case, Pareto front marked) when
matplotlib is installed.  Timings are side by side in one run on one device.

    python bench/tradeoff.py [--cases hci_backgammon_row4:2,...] [--rows 16]
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

import lfcl  # noqa: E402
from lfcl.baselines import blend  # noqa: E402
from lfcl.disparity import estimate_disparity  # noqa: E402
from lfcl.io import hci_disparity_range, read_folder  # noqa: E402
from lfcl.synthetic import make_scene  # noqa: E402
from quality import score  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
DEFAULT_CASES = "hci_backgammon_row4:2,hci_backgammon_row4:4,lytro_2067_row05:2,hci_tower_row4:2,synthetic:4"

POINTS = {
    "dore-5": dict(iterations=5),
    "dore-10": dict(iterations=10),
    "dore-20": dict(iterations=20),
    "dore-30 (default)": dict(),
    "dore-60": dict(iterations=60),
    "dore-100": dict(iterations=100),
    "dore-200": dict(iterations=200),
    "iht-30": dict(method="iht", iterations=30),
    "iht-100": dict(method="iht", iterations=100),
    "exponential-30": dict(schedule="exponential"),
    "float64": dict(precision="float64"),
    "frame J+1": "scales+1",
    "fft pow2": dict(fft_size="pow2"),
    "rounded shear": dict(shear="nearest"),
    "linear shear": dict(shear="linear"),
    "EPI height 256": dict(min_height=256),
    "lowpass init": dict(init="lowpass"),
    "lambda_min 0.002 60 it": dict(lambda_min=0.002, iterations=60),
    "lambda_min 1e-4 60 it": dict(lambda_min=1e-4, iterations=60),
    "early stop 1e-3": dict(iterations=200, tolerance=1e-3),
}


def load_case(name: str, rate: int, rows: int):
    if name == "synthetic":
        scene = make_scene(height=rows, width=256, disparities=(0.0, 1.0, 2.0), seed=3)
        truth = (np.clip(scene.views(np.arange(4 * rate + 1) / rate), 0, 1) * 255).round().astype(np.uint8)
        return truth, (0.0, 2.0)
    folder = read_folder(DATA / name)
    full = folder.views
    n_in = (len(full) - 1) // rate + 1
    y0 = full.shape[1] // 2 - rows // 2
    truth = full[: (n_in - 1) * rate + 1, y0 : y0 + rows]
    cfg = hci_disparity_range(DATA / name)
    disparity = (cfg[0] * rate, cfg[1] * rate) if cfg else estimate_disparity(full[: (n_in - 1) * rate + 1 : rate])
    return truth, disparity


def pareto(points):
    """Indices of the points not beaten in both time and PSNR by another point."""
    keep = []
    for i, (t, p) in enumerate(points):
        if not any((t2 <= t and p2 >= p) and (t2, p2) != (t, p) for t2, p2 in points):
            keep.append(i)
    return keep


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--cases", default=DEFAULT_CASES)
    ap.add_argument("--rows", type=int, default=16)
    ap.add_argument("--points", help="comma-separated subset of: " + ", ".join(POINTS))
    ap.add_argument("--backend", choices=["opencl", "numpy"])
    args = ap.parse_args(argv)
    names = args.points.split(",") if args.points else list(POINTS)
    out_dir = ROOT / "bench" / "out"
    out_dir.mkdir(parents=True, exist_ok=True)
    rows_out = []
    for case in args.cases.split(","):
        scene, rate = case.split(":")
        rate = int(rate)
        truth, disparity = load_case(scene, rate, args.rows)
        inputs = truth[::rate]
        base = score(blend(inputs, rate), truth, rate)
        rows_out.append({"case": case, "point": "linear blending", "seconds": 0.0, **base, "device": "host"})
        print(f"{case}: disparity {disparity[0]:+.2f}..{disparity[1]:+.2f}; blend {base['psnr_mean']:.2f} dB", flush=True)
        lfcl.reconstruct(inputs, rate, disparity=disparity, backend=args.backend, iterations=1)  # warm caches
        for name in names:
            opts = POINTS[name]
            if opts == "scales+1":
                plan = lfcl.reconstruct_with_info(inputs[:, :1], rate, disparity=disparity, iterations=1).plan
                opts = dict(scales=min(6, plan.scales + 1))
            t0 = time.perf_counter()
            info = lfcl.reconstruct_with_info(inputs, rate, disparity=disparity, backend=args.backend, **opts)
            seconds = time.perf_counter() - t0
            s = score(info.views, truth, rate)
            rows_out.append({"case": case, "point": name, "seconds": round(seconds, 3), **s, "device": info.device})
            print(f"  {name:<26} {s['psnr_mean']:6.2f} / {s['psnr_min']:6.2f} dB  SSIM {s['ssim']:.4f}  {seconds:7.2f} s",
                  flush=True)
    (out_dir / "tradeoff.json").write_text(json.dumps(rows_out, indent=1))
    with open(out_dir / "tradeoff.csv", "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["case", "point", "psnr_mean", "psnr_min", "ssim", "seconds", "device"])
        for r in rows_out:
            w.writerow([r["case"], r["point"], f"{r['psnr_mean']:.3f}", f"{r['psnr_min']:.3f}", f"{r['ssim']:.4f}",
                        r["seconds"], r["device"]])
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("matplotlib not installed: no figure", file=sys.stderr)
        return 0
    cases = list(dict.fromkeys(r["case"] for r in rows_out))
    fig, axes = plt.subplots(1, len(cases), figsize=(4.2 * len(cases), 4), squeeze=False)
    for ax, case in zip(axes[0], cases):
        pts = [r for r in rows_out if r["case"] == case and r["point"] != "linear blending"]
        xy = [(r["seconds"], r["psnr_mean"]) for r in pts]
        front = pareto(xy)
        ax.scatter([x for x, _ in xy], [y for _, y in xy], s=14, color="0.6")
        fx = sorted((xy[i] for i in front))
        ax.plot([x for x, _ in fx], [y for _, y in fx], "o-", color="C0", label="Pareto front")
        for i in front:
            ax.annotate(pts[i]["point"], xy[i], fontsize=6, xytext=(3, 3), textcoords="offset points")
        bl = [r for r in rows_out if r["case"] == case and r["point"] == "linear blending"][0]
        ax.axhline(bl["psnr_mean"], color="C3", ls="--", lw=1, label="linear blending")
        ax.set_xscale("log")
        ax.set_title(case, fontsize=9)
        ax.set_xlabel("seconds (band of rows)")
        ax.set_ylabel("PSNR mean of left-out views (dB)")
        ax.legend(fontsize=7)
    fig.suptitle(f"lfcl speed vs accuracy on {rows_out[-1]['device']}", fontsize=9)
    fig.tight_layout()
    fig.savefig(out_dir / "tradeoff.png", dpi=110)
    print(f"wrote {out_dir / 'tradeoff.png'}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
