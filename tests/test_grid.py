"""Full parallax: rows, then columns of a grid of views."""

import numpy as np
import pytest

from lfcl.baselines import blend_grid
from lfcl.grid import parse_rates, reconstruct_grid, reconstruct_grid_with_info
from lfcl.metrics import psnr
from lfcl.synthetic import make_scene


def _grid(rates=(2, 2), inputs=(3, 3), size=(40, 48), disparities=(0.0, 2.0), seed=3):
    scene = make_scene(height=size[0], width=size[1], disparities=disparities, seed=seed)
    ry, rx = rates
    rows = np.arange((inputs[0] - 1) * ry + 1) / ry
    cols = np.arange((inputs[1] - 1) * rx + 1) / rx
    return scene.grid(rows, cols)


def _left_out(out, truth, rates):
    ry, rx = rates
    return np.mean([psnr(out[i, j], truth[i, j], 1.0) for i in range(truth.shape[0]) for j in range(truth.shape[1])
                    if i % ry or j % rx])


def test_parse_rates():
    assert parse_rates(4) == (4, 4) and parse_rates((2, 4)) == (2, 4)
    for bad in (0, (2,), (2, 0), "x"):
        with pytest.raises(ValueError, match="rate"):
            parse_rates(bad)


@pytest.mark.parametrize("guide", ["dibr", "none"])
def test_a_grid_is_reconstructed_rows_then_columns_and_beats_bilinear_blending(guide):
    rates = (2, 2)
    truth = _grid(rates)
    inputs = truth[::2, ::2]
    result = reconstruct_grid_with_info(inputs, 2, disparity=(0, 2), disparity_v=(0, 2), guide=guide, backend="numpy")
    assert result.views.shape == truth.shape and result.views.dtype == truth.dtype
    np.testing.assert_array_equal(result.views[::2, ::2], inputs)  # captured views unchanged
    assert len(result.passes) == 3 + 5  # three rows, then five columns
    assert _left_out(result.views, truth, rates) > _left_out(blend_grid(inputs, rates), truth, rates) + 2.0
    np.testing.assert_allclose(result.positions()[3, 1], (1.5, 0.5))


def test_a_wrong_vertical_sign_fails():
    """The vertical convention follows the layout (top row first): flipping it must cost."""
    rates = (2, 1)
    truth = _grid(rates, inputs=(3, 2))
    inputs = truth[::2]
    kw = dict(disparity=(0, 2), guide="none", backend="numpy")
    right = reconstruct_grid_with_info(inputs, rates, disparity_v=(0, 2), **kw)
    wrong = reconstruct_grid_with_info(inputs, rates, disparity_v=(-2, 0), **kw)
    base = _left_out(blend_grid(inputs, rates), truth, rates)
    assert _left_out(right.views, truth, rates) > base + 2.0
    assert _left_out(wrong.views, truth, rates) < base


def test_orders_grey_and_rectangular_rates():
    rates = (1, 2)
    truth = _grid(rates, inputs=(2, 3))[..., 0]  # grey
    inputs = truth[:, ::2]
    for order in ("rows", "columns", "mean"):
        out = reconstruct_grid(inputs, rates, disparity=(0, 2), disparity_v=(0, 2), order=order, guide="none",
                               backend="numpy", iterations=5)
        assert out.shape == truth.shape
        np.testing.assert_array_equal(out[:, ::2], inputs)
    with pytest.raises(ValueError, match="order must be one of"):
        reconstruct_grid(inputs, rates, order="diagonal")
    with pytest.raises(ValueError, match="grid of views"):
        reconstruct_grid(inputs[0], 2)


def test_the_cli_reconstructs_and_evaluates_a_numbered_grid(tmp_path):
    import json

    from lfcl.cli import evaluate_folder, main
    from lfcl.io import write_image

    truth = _grid((2, 2), size=(24, 40))
    folder = tmp_path / "grid"
    folder.mkdir()
    rows, cols = truth.shape[:2]
    for i in range(rows):
        for j in range(cols):
            write_image(folder / f"{i * cols + j:03d}.png", np.rint(truth[i, j] * 255).astype(np.uint8))
    out = tmp_path / "dense"
    assert main(["reconstruct", str(folder), "-o", str(out), "--grid", "5x5", "--every", "2", "--rate", "2",
                 "--disparity", "0", "2", "--disparity-v", "0", "2", "--quality", "fast", "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["grid"]["output_shape"] == [5, 5] and len(manifest["views"]) == 25
    assert manifest["views"][7]["position"] == [0.5, 1.0] and manifest["views"][12]["file"] == "012.png"
    assert manifest["views"][12]["captured"] and manifest["views"][12]["source_file"] == "012.png"
    report = evaluate_folder(out, folder)
    assert len(report["views"]) == 16 and (out / "psnr_map.png").is_file()
    blend = blend_grid(np.rint(truth[::2, ::2] * 255).astype(np.uint8), (2, 2))
    base = _left_out(blend.astype(np.float64) / 255, truth, (2, 2))
    assert report["psnr_mean"] > base + 1.0
    # a row of views takes one rate
    assert main(["reconstruct", str(folder), "-o", str(tmp_path / "x"), "--rate", "2x4"]) == 2


def _anisotropic_grid(noise=0.01, seed=3, size=(32, 48)):
    """A noisy texture, fine along x and smooth along y, 1.3 px between inputs both ways: the
    rows' fine detail wants Lanczos-3, the columns (smooth along their EPIs' x) only see the
    noise and want Keys cubic alone; the rows' gain is the larger."""
    rng = np.random.default_rng(seed)
    fx = rng.uniform(0.05, 0.4, 12) * rng.choice([-1, 1], 12)
    fy, phase = rng.uniform(-0.04, 0.04, 12), rng.uniform(0, 2 * np.pi, 12)
    y, x = np.mgrid[0 : size[0], 0 : size[1]].astype(np.float64)
    inputs = np.empty((3, 3, *size, 1), np.float32)
    for i in range(3):
        for j in range(3):
            texture = sum(np.cos(2 * np.pi * (a * (x + 1.3 * j) + b * (y + 1.3 * i)) + p)
                          for a, b, p in zip(fx, fy, phase))
            inputs[i, j, ..., 0] = 0.5 + texture / 24 + rng.normal(0, noise, size)
    return inputs, (1.0, 1.6), (1.0, 1.6)


def test_a_grid_renders_every_pass_with_one_sampler_from_all_its_rows_and_columns():
    from lfcl.api import guide_maps
    from lfcl.baselines import choose_interpolation
    from lfcl.grid import _transposed
    from lfcl.guide import GuideOptions

    inputs, dh, dv = _anisotropic_grid()
    alone = {"rows": {choose_interpolation(row, guide_maps(row, dh)) for row in inputs},
             "columns": {choose_interpolation(col, guide_maps(col, dv))
                         for col in (_transposed(inputs[:, j]) for j in range(3))}}
    assert alone == {"rows": {"lanczos3"}, "columns": {"cubic"}}  # each line alone disagrees
    kw = dict(disparity=dh, disparity_v=dv, backend="numpy", quality="fast")
    result = reconstruct_grid_with_info(inputs, 2, **kw)
    assert result.interpolation == "lanczos3"  # the rows' gain outweighs the columns' (summed errors)
    assert {p.settings.guide_options.interpolation for p in result.passes} == {"lanczos3"}
    assert result.outer in ("on", "off") and {p.settings.guide_options.outer for p in result.passes} == {result.outer}
    forced = reconstruct_grid(inputs, 2, guide_options=GuideOptions(interpolation="lanczos3"), **kw)
    np.testing.assert_array_equal(result.views, forced)
    assert reconstruct_grid_with_info(inputs, 2, guide="none", iterations=2, **kw).interpolation is None


def test_the_streamed_grid_renders_every_pass_with_the_grid_sampler(tmp_path):
    from lfcl.io import write_image
    from lfcl.jobs import grid_sampler, run_grid
    from lfcl.options import Options

    inputs, dh, dv = _anisotropic_grid()
    files = []
    for i in range(3):
        files.append([])
        for j in range(3):
            files[i].append(tmp_path / f"in_{i}{j}.png")
            write_image(files[i][j], np.rint(inputs[i, j] * 255).astype(np.uint8))
    assert grid_sampler(files, None, (2, 2), dh, dv, Options())[0] == "lanczos3"
    names = [[f"{i}{j}.png" for j in range(5)] for i in range(5)]
    job = run_grid(files, tmp_path / "out", names, (2, 2), disparity=dh, disparity_v=dv, backend="numpy",
                   options={"quality": "fast"})
    assert len(job.columns) == 5 and {p.settings.guide_options.interpolation for p in job.rows + job.columns} == \
        {"lanczos3"}
    assert len({p.settings.guide_options.outer for p in job.rows + job.columns}) == 1
    assert (tmp_path / "out" / "22.png").is_file()
