"""The rectification check (``lfcl.rectification``) on the shared scenes, its response to known
offsets, and what an offset between neighbouring inputs costs lfcl.

Three parts, each a list of cases in one JSON:

* ``scenes``: the check on every shared row at every 1st, 2nd, 4th and 8th view, and on Tower
  4-D's central row and column at every 2nd and 4th (what the product would report on them; all
  are published as rectified);
* ``response``: one Backgammon view shifted down by 0.1 ... 2 px (Keys cubic) or rotated by
  0.05 ... 0.5 degrees about its centre, against its left neighbour (what the check reads back);
* ``cost`` (``--cost``, about 4 min here): `balanced` on a central 32-row band with every other
  input shifted by +d/2 and the rest by -d/2 (neighbours d apart; the truth views not moved),
  d = 0 ... 1 px, on Backgammon x4, Tower x2 and Amethyst x4; the maps are estimated from the
  moved inputs, the range from the unmoved ones.

    python bench/rectification.py [--cost]       # -> bench/out/rectification.json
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
from tradeoff import DATA  # noqa: E402

import lfcl  # noqa: E402
from lfcl.disparity import estimate_disparity  # noqa: E402
from lfcl.epi import _cubic_weights  # noqa: E402
from lfcl.io import read_folder, read_grid, read_image  # noqa: E402
from lfcl.rectification import _gray, _sampled, check_files, check_rectification  # noqa: E402

ROWS = ("hci_backgammon_row4", "hci_tower_row4", "lytro_2067_row05", "stanford_amethyst_row00")
SHIFTS = (0.1, 0.25, 0.5, 1.0, 2.0)
ROTATIONS = (0.05, 0.1, 0.25, 0.5)
COST_CASES = (("hci_backgammon_row4", 4), ("hci_tower_row4", 2), ("stanford_amethyst_row00", 4))
COST_OFFSETS = (0.0, 0.1, 0.25, 0.5, 1.0)


def _summary(found) -> dict:
    return dict(found.describe(), worst_median_px=None if found.worst is None else round(found.worst.median, 3))


def scenes() -> list[dict]:
    out = []
    for scene in ROWS:
        for every in (1, 2, 4, 8):
            files = read_folder(DATA / scene, every=every, load=False).files
            if len(files) > 1:
                out.append(dict(scene=scene, every=every, **_summary(check_files(files))))
    for every in (2, 4):
        grid = read_grid(DATA / "hci_tower_4d", every=(every, every), load=False).files
        r, c = len(grid), len(grid[0])
        out.append(dict(scene="hci_tower_4d central row", every=every, **_summary(check_files(grid[r // 2]))))
        column = [grid[i][c // 2] for i in range(r)]
        out.append(dict(scene="hci_tower_4d central column", every=every,
                        **_summary(check_files(column, across="horizontal"))))
    return out


def _rotated(image: np.ndarray, degrees: float) -> np.ndarray:
    """``image`` rotated about its centre (Keys cubic, edges clamped)."""
    h, w = image.shape
    t = np.radians(degrees)
    y, x = np.mgrid[0:h, 0:w].astype(np.float64)
    cy, cx = (h - 1) / 2, (w - 1) / 2
    sy = cy + (x - cx) * np.sin(t) + (y - cy) * np.cos(t)
    sx = cx + (x - cx) * np.cos(t) - (y - cy) * np.sin(t)
    y0, x0 = np.floor(sy).astype(int), np.floor(sx).astype(int)
    wy, wx = _cubic_weights(sy - y0), _cubic_weights(sx - x0)  # taps -1 .. 2 from the floor
    out = np.zeros_like(image)
    for j in range(-1, 3):
        for i in range(-1, 3):
            out += wy[j + 1] * wx[i + 1] * image[np.clip(y0 + j, 0, h - 1), np.clip(x0 + i, 0, w - 1)]
    return out


def response() -> list[dict]:
    files = read_folder(DATA / "hci_backgammon_row4", load=False).files
    a, b = (_gray(read_image(f)) for f in files[4:6])
    h, w = b.shape
    out = []
    for dy in SHIFTS:
        moved = _sampled(b, 0, 0, h, w, -dy, 0.0)  # content dy px lower
        found = check_rectification(np.stack([a, moved]))
        out.append(dict(change=f"shift {dy} px", expected_px=dy, **_summary(found)))
    for degrees in ROTATIONS:
        found = check_rectification(np.stack([a, _rotated(b, degrees)]))
        corner = float(w / 2 * np.sin(np.radians(degrees)))  # the vertical offset at the left and right edges
        out.append(dict(change=f"rotation {degrees} degrees", expected_px=round(corner, 3), **_summary(found)))
    return out


def cost() -> list[dict]:
    out = []
    for scene, rate in COST_CASES:
        views = read_folder(DATA / scene).views
        y0 = views.shape[1] // 2 - 16
        truth = views[:, y0 : y0 + 32]
        drange = estimate_disparity(views[::rate, y0 - 24 : y0 + 56])
        for d in COST_OFFSETS:
            inputs = []
            for k, view in enumerate(views[::rate]):
                shift = d * (0.5 if k % 2 else -0.5)
                channels = [_sampled(view[..., ch].astype(np.float64), 0, 0, view.shape[0], view.shape[1], -shift, 0)
                            for ch in range(view.shape[-1])]
                inputs.append(np.clip(np.stack(channels, axis=-1), 0, 255)[y0 : y0 + 32])
            moved = np.stack(inputs).round().astype(np.uint8)
            start = time.perf_counter()
            info = lfcl.reconstruct_with_info(moved, rate, quality="balanced", disparity=drange)
            seconds = time.perf_counter() - start
            s = score(info.views, truth, rate)
            out.append(dict(scene=scene, rate=rate, offset_px=d, disparity=list(drange),
                            psnr_mean=round(s["psnr_mean"], 3), check=info.details.get("rectification"),
                            seconds=round(seconds, 2)))
            print(f"{scene} x{rate} offset {d}: {s['psnr_mean']:.2f} dB", flush=True)
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--cost", action="store_true", help="also what an offset costs balanced (a few minutes)")
    parser.add_argument("--out", type=Path, default=ROOT / "bench" / "out" / "rectification.json")
    args = parser.parse_args()
    start = time.perf_counter()
    result = {"scenes": scenes(), "response": response()}
    for case in result["scenes"]:
        print(f"{case['scene']} every {case['every']}: up to {case['worst_edge_px']} px, "
              f"rectified {case['rectified']}")
    for case in result["response"]:
        print(f"{case['change']}: reads {case['worst_edge_px']} px (expected {case['expected_px']})")
    if args.cost:
        result["cost"] = cost()
    result["seconds"] = round(time.perf_counter() - start, 1)
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(result, indent=1))
    print(f"-> {args.out} in {result['seconds']:.0f} s")


if __name__ == "__main__":
    main()
