"""Quality presets: iterations by frame size, overrides, the CLI flag and the manifest."""

import json

import numpy as np
import pytest

import lfcl
from lfcl.cli import main
from lfcl.presets import LAMBDA_MIN, QUALITIES, WINDOW_MAX_WORK, preset_iterations
from lfcl.synthetic import make_scene


def test_presets_order_and_ratio():
    from lfcl.presets import preset

    for scales in (1, 2, 3, 4, 5, 6):
        for guided in (False, True):
            work = {q: p.iterations * (2 if p.frame == "ensemble" else 1)
                    for q in ("fast", "balanced", "best") for p in [preset(q, "dore", scales, guided)]}
            assert work["fast"] < work["balanced"] < work["best"]
            assert work["best"] >= 5 * work["fast"]  # fast at least 5x cheaper than best, in solver iterations
    # more scales, more iterations (the frame's finer shears take longer to fill in)
    best = [preset_iterations("best", "dore", j) for j in (2, 3, 4)]
    assert best[2] > best[1] > best[0]
    assert preset_iterations("balanced", "iht", 3) == 3 * preset_iterations("balanced", "dore", 3)


def test_unknown_quality_is_named():
    with pytest.raises(ValueError, match="quality must be one of fast, balanced, best"):
        preset_iterations("ultra", "dore", 3)
    views = np.zeros((3, 4, 16), dtype=np.float32)
    with pytest.raises(ValueError, match="quality"):
        lfcl.reconstruct(views, 2, disparity=(0, 1), quality="ultra", backend="numpy")


@pytest.fixture(scope="module")
def inputs():
    scene = make_scene(height=8, width=48, disparities=(0.0, 2.0), seed=5)
    return (np.clip(scene.views(np.arange(3)), 0, 1) * 255).round().astype(np.uint8)


@pytest.mark.parametrize("quality", QUALITIES)
@pytest.mark.parametrize("guide", ["dibr", "none"])
def test_quality_sets_iterations_from_the_frame(inputs, quality, guide):
    info = lfcl.reconstruct_with_info(inputs, 2, disparity=(0, 6), quality=quality, guide=guide, backend="numpy")
    assert info.quality == quality and info.details["guided"] == (guide == "dibr")
    assert info.options.iterations == preset_iterations(quality, "dore", info.plan.scales, guided=guide == "dibr")
    assert info.options.lambda_max == (0.5 if guide == "dibr" else 2.0)
    assert info.options.lambda_min == LAMBDA_MIN[guide == "dibr"]
    assert info.settings is not None and info.settings.window_max_work == WINDOW_MAX_WORK[quality]


def test_explicit_thresholds_override_the_preset(inputs):
    info = lfcl.reconstruct_with_info(inputs, 2, disparity=(0, 6), lambda_min=0.07, window_max_work=0.9,
                                      backend="numpy")
    assert info.options.lambda_min == 0.07
    assert info.settings is not None and info.settings.window_max_work == 0.9


def test_explicit_iterations_override_the_preset(inputs):
    info = lfcl.reconstruct_with_info(inputs, 2, disparity=(0, 2), quality="best", iterations=2, backend="numpy")
    assert info.options.iterations == 2 and info.quality is None


def test_default_is_balanced(inputs):
    info = lfcl.reconstruct_with_info(inputs, 2, disparity=(0, 2), backend="numpy")
    assert info.quality == "balanced"


def test_cli_quality_flag_reaches_the_manifest(tmp_path, inputs):
    from lfcl.io import write_image

    src = tmp_path / "in"
    src.mkdir()
    for i, v in enumerate(inputs):
        write_image(src / f"{i:03d}.png", v)
    out = tmp_path / "out"
    assert main(["reconstruct", str(src), "-o", str(out), "--rate", "2", "--disparity", "0", "2", "--quality", "fast",
                 "--backend", "numpy", "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["parameters"]["quality"] == "fast"
    assert manifest["parameters"]["guide"] == "dibr"
    assert manifest["parameters"]["iterations"] == preset_iterations("fast", "dore", manifest["frame"]["scales"], True)


def test_guided_presets_fit_frames_per_band():
    from lfcl.presets import preset

    assert preset("balanced", "dore", 4, guided=True).frame_fit == "window"
    assert preset("best", "dore", 4, guided=True).frame_fit == "window"
    assert preset("fast", "dore", 4, guided=True).frame_fit == "window"
    assert preset("balanced", "dore", 4, guided=False).frame_fit == "scene"  # band frames need the maps


def test_best_trusts_a_frame_less_where_its_solve_strays_from_the_render():
    from lfcl.epi import plan_epis
    from lfcl.pipeline import ENSEMBLE_STRAY, ENSEMBLE_STRAY_WEIGHT, ensemble_choice, render_stray, stray_fires

    plan = plan_epis(3, 32, 4, 0.0, 4.0)
    rng = np.random.default_rng(0)
    shape = (2, plan.epi_height, plan.epi_width)
    values = rng.random(shape).astype(np.float32)
    weight = np.ones(shape, dtype=np.float32)
    authors = values + 0.01 * rng.standard_normal(shape).astype(np.float32)
    close = values + 0.011 * rng.standard_normal(shape).astype(np.float32)
    astray = values + 0.02 * rng.standard_normal(shape).astype(np.float32)
    guidance = (values, weight)

    def strayed(solved):
        return stray_fires([render_stray(s, guidance, plan) for s in solved])

    assert render_stray(astray, guidance, plan) > ENSEMBLE_STRAY * render_stray(authors, guidance, plan)
    assert strayed([authors, astray]) and not strayed([authors, close])
    np.testing.assert_allclose(ensemble_choice([authors, astray], strayed([authors, astray])),
                               ENSEMBLE_STRAY_WEIGHT * authors + (1 - ENSEMBLE_STRAY_WEIGHT) * astray, rtol=1e-6)
    np.testing.assert_array_equal(ensemble_choice([authors, astray], True, stray_weight=1.0), authors)
    np.testing.assert_allclose(ensemble_choice([authors, close], strayed([authors, close])), (authors + close) / 2,
                               rtol=1e-6)
    # unguided (no render to measure against: RowPass.solve passes strayed=False): always the mean
    np.testing.assert_allclose(ensemble_choice([authors, astray], False), (authors + astray) / 2, rtol=1e-6)
    # the render's confidence weights the stray: where it is 0 a solve may differ freely
    far = authors.copy()
    assert plan.top + 1 not in plan.known_rows
    far[:, plan.top + 1] += 5.0  # an unknown dense row
    untrusted = weight.copy()
    untrusted[:, plan.top + 1] = 0.0
    assert render_stray(far, (values, untrusted), plan) == render_stray(authors, (values, untrusted), plan)


def test_the_manifest_counts_the_ensembles_blocks(inputs):
    info = lfcl.reconstruct_with_info(inputs, 2, disparity=(0, 6), quality="best", backend="numpy")
    assert info.settings is not None and info.settings.frame == "ensemble"
    blocks, strayed = info.details["ensemble_blocks"], info.details["ensemble_blocks_strayed"]
    assert blocks >= 1 and 0 <= strayed <= blocks
    single = lfcl.reconstruct_with_info(inputs, 2, disparity=(0, 6), quality="balanced", backend="numpy")
    assert "ensemble_blocks" not in single.details
