"""Frames fitted to each band of rows: the band's own range from its maps, its own plan."""

import json

import numpy as np

import lfcl
from lfcl.bandframes import band_range
from lfcl.metrics import psnr
from lfcl.synthetic import make_scene


def test_band_range_is_the_maps_robust_range_rounded_out_and_within_the_scene():
    rng = np.random.default_rng(0)
    maps = rng.uniform(0.42, 1.37, size=(3, 8, 200))
    maps[0, 0, :3] = 9.0  # a few outliers: below the 99th percentile's reach
    lo, hi = band_range(maps, (-2.0, 6.0))
    assert lo == 0.4 and hi == 1.4
    assert band_range(maps, (0.5, 1.2)) == (0.5, 1.2)  # never wider than the scene's range
    assert band_range(np.full((2, 4, 4), np.nan), (-1.0, 2.0)) == (-1.0, 2.0)
    assert band_range(np.full((2, 4, 4), 7.0), (-1.0, 2.0)) == (-1.0, 2.0)  # maps outside the range


def _two_part_row(rate=4, n=3, width=96):
    """Top 8 rows: a far scene (0 .. 0.5 px); bottom 8 rows: a deep one (0 .. 6 px)."""
    positions = np.arange((n - 1) * rate + 1) / rate
    top = make_scene(height=8, width=width, disparities=(0.0, 0.5), seed=3).views(positions)
    bottom = make_scene(height=8, width=width, disparities=(0.0, 3.0, 6.0), seed=4).views(positions)
    return np.concatenate([top, bottom], axis=1)


def test_each_band_gets_the_frame_its_range_needs_and_loses_nothing():
    truth = _two_part_row()
    inputs = truth[::4]
    runs = {fit: lfcl.reconstruct_with_info(inputs, 4, disparity=(0.0, 6.0), frame_fit=fit, rows_per_block=8)
            for fit in ("scene", "band")}
    used = runs["band"].details["bands_per_scales"]
    assert len(used) == 2 and sum(used.values()) == 2, used  # the far band a smaller frame than the deep one
    assert "bands_per_scales" not in runs["scene"].details
    score = {fit: np.mean([psnr(r.views[k], truth[k], 1.0) for k in range(len(truth)) if k % 4])
             for fit, r in runs.items()}
    assert score["band"] > score["scene"] - 0.3, score
    # the deep band needs the scene's scales: it keeps the scene's plan, so the same rows
    np.testing.assert_array_equal(runs["band"].views[:, 8:], runs["scene"].views[:, 8:])
    assert not np.array_equal(runs["band"].views[:, :8], runs["scene"].views[:, :8])


def test_the_command_line_fits_frames_per_band_and_takes_the_presets_frame(tmp_path):
    from lfcl.cli import main
    from lfcl.io import write_image

    truth = _two_part_row()
    folder = tmp_path / "row"
    folder.mkdir()
    for k, view in enumerate(truth[::4]):
        write_image(folder / f"{k:04d}.png", np.rint(view * 255).astype(np.uint8))
    out = tmp_path / "band"
    args = ["--rate", "4", "--disparity", "0", "6", "--band-rows", "8", "--quiet"]
    assert main(["reconstruct", str(folder), "-o", str(out), "--frame-fit", "band", "--quality", "fast"] + args) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["parameters"]["frame_fit"] == "band" and len(manifest["details"]["bands_per_scales"]) == 2
    # --quality best solves with the preset's two frames unless --frame says otherwise
    out = tmp_path / "best"
    assert main(["reconstruct", str(folder), "-o", str(out), "--quality", "best", "--rows", "8:16"] + args) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["parameters"]["frame"] == "ensemble"
    assert manifest["details"]["ensemble_blocks"] >= 1  # and in how many of them the stray rule fired:
    assert 0 <= manifest["details"]["ensemble_blocks_strayed"] <= manifest["details"]["ensemble_blocks"]


def test_row_passes_whose_plans_differ_only_in_range_share_a_solver():
    from lfcl.bandframes import BandFrames
    from lfcl.epi import plan_epis
    from lfcl.options import Options

    built = []

    def build(plan, settings, solver=None):
        built.append(solver)
        return type("Pass", (), {"solver": solver or object(), "plan": plan})()

    settings = Options(iterations=5, lambda_max=0.5)
    wide = plan_epis(3, 96, 2, 0.0, 1.0, min_width=160)
    shifted = plan_epis(3, 96, 2, -0.5, 0.5, min_width=160)  # same EPI size and rows, another range
    other = plan_epis(3, 96, 2, 0.0, 1.0, min_width=200)  # another EPI size
    assert (wide.epi_height, wide.epi_width) == (shifted.epi_height, shifted.epi_width) != (other.epi_height,
                                                                                            other.epi_width)
    frames = BandFrames((0.0, 1.0), (wide, settings), None, build)
    first = frames.for_band_plan(wide, settings)
    assert frames.for_band_plan(shifted, settings).solver is first.solver
    assert frames.for_band_plan(other, settings).solver is not first.solver
    assert built == [None, first.solver, None]
