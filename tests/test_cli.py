import json

import numpy as np
import pytest

from lfcl.cli import main
from lfcl.io import read_folder, write_image
from lfcl.synthetic import make_scene


@pytest.fixture(scope="module")
def full_row(tmp_path_factory):
    """A synthetic 9-view row (8-bit PNG) with layers at 0..2 px per view step."""
    folder = tmp_path_factory.mktemp("full")
    scene = make_scene(height=12, width=72, disparities=(0.0, 1.0, 2.0), seed=7)
    for k in range(9):
        write_image(folder / f"{k + 1:04d}.png", np.rint(scene.render(k) * 255).astype(np.uint8))
    return folder


def test_reconstruct_writes_views_manifest_and_evaluate_reads_them(full_row, tmp_path, capsys):
    out = tmp_path / "dense"
    rc = main(["reconstruct", str(full_row), "-o", str(out), "--rate", "2", "--every", "2", "--backend", "numpy",
               "--disparity", "0", "4", "--iterations", "10"])
    assert rc == 0
    err = capsys.readouterr().err
    assert "disparity +0.00 .. +4.00 px" in err and "wrote 9 views (4 new)" in err
    manifest = json.loads((out / "manifest.json").read_text())
    assert [v["file"] for v in manifest["views"]] == [f"{k:04d}.png" for k in range(1, 10)]
    assert [v["position"] for v in manifest["views"]][:3] == [0.0, 0.5, 1.0]
    assert [v["captured"] for v in manifest["views"]][:3] == [True, False, True]
    assert manifest["frame"]["scales"] == 2 and manifest["frame"]["channels"] == 9
    assert manifest["disparity"]["min"] == 0 and manifest["seconds"] > 0 and manifest["device"]
    inputs = read_folder(full_row, every=2).views
    outputs = read_folder(out).views
    np.testing.assert_array_equal(outputs[::2], inputs)
    assert main(["evaluate", str(out), str(full_row), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert len(report["views"]) == 4 and report["psnr_mean"] > 25 and report["peak"] == 255
    assert [v["truth"] for v in report["views"]] == ["0002.png", "0004.png", "0006.png", "0008.png"]


def test_evaluate_matches_a_dense_truth_folder_in_order_when_the_inputs_were_their_own_folder(full_row, tmp_path,
                                                                                              capsys):
    """Inputs given as a folder of their own (no --every): a truth folder with one view per output
    view is the dense row, matched in order; any other truth folder is refused with the fix."""
    inputs = tmp_path / "inputs"
    inputs.mkdir()
    for f in sorted(full_row.iterdir())[::2]:
        (inputs / f.name).symlink_to(f)
    out = tmp_path / "dense"
    assert main(["reconstruct", str(inputs), "-o", str(out), "--rate", "2", "--backend", "numpy",
                 "--disparity", "0", "4", "--iterations", "10", "--quiet"]) == 0
    assert main(["evaluate", str(out), str(full_row), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert [v["truth"] for v in report["views"]] == ["0002.png", "0004.png", "0006.png", "0008.png"]
    assert report["psnr_mean"] > 25
    assert main(["evaluate", str(out), str(inputs)]) == 2  # five views for nine: no order to match
    assert "give the full row the inputs were taken from" in capsys.readouterr().err


def test_user_errors_are_one_line_without_traceback(full_row, tmp_path, capsys):
    cases = [
        (["reconstruct", str(tmp_path / "nope"), "-o", str(tmp_path / "o"), "--rate", "2"], "no such folder"),
        (["reconstruct", str(full_row), "-o", str(tmp_path / "o"), "--rate", "2", "--disparity", "-60", "60",
          "--backend", "numpy"], "at most 6 scales"),
        (["reconstruct", str(full_row), "-o", str(tmp_path / "o"), "--rate", "2", "--every", "9"],
         "need at least 2 views"),
        (["reconstruct", str(full_row), "-o", str(tmp_path / "o"), "--rate", "2", "--rows", "5:900"], "--rows"),
        (["evaluate", str(tmp_path), str(full_row)], "no manifest.json"),
    ]
    for argv, message in cases:
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and err.count("\n") == 1
    with pytest.raises(SystemExit) as exc:
        main(["reconstruct", str(full_row), "-o", str(tmp_path / "o"), "--rate", "0"])
    assert exc.value.code == 2


def test_output_folder_with_other_files_is_refused(full_row, tmp_path, capsys):
    busy = tmp_path / "busy"
    busy.mkdir()
    (busy / "notes.txt").write_text("mine")
    assert main(["reconstruct", str(full_row), "-o", str(busy), "--rate", "2", "--disparity", "0", "2"]) == 2
    assert "holds other files" in capsys.readouterr().err
    assert [p.name for p in busy.iterdir()] == ["notes.txt"]


def test_an_interrupted_write_leaves_no_partial_image(tmp_path, monkeypatch):
    import lfcl.io as io

    class Boom(Exception):
        pass

    real_create = io._oiio().ImageOutput.create

    def failing_create(path):
        out = real_create(path)

        class Wrapper:
            def open(self, *a):
                return out.open(*a)

            def write_image(self, *a):
                raise Boom()

            def close(self):
                return out.close()

            def geterror(self):
                return ""

        return Wrapper()

    monkeypatch.setattr(io._oiio().ImageOutput, "create", staticmethod(failing_create))
    with pytest.raises(Boom):
        write_image(tmp_path / "x.png", np.zeros((4, 4, 3), np.uint8))
    assert list(tmp_path.iterdir()) == []


def test_the_readme_demo_runs_and_beats_blending(tmp_path, capsys):
    assert main(["demo", str(tmp_path / "demo")]) == 0
    out = capsys.readouterr().out
    line = [text for text in out.splitlines() if "PSNR mean" in text][0]
    lfcl_psnr = float(line.split("PSNR mean ")[1].split(" dB")[0])
    blend_psnr = float(line.split("linear blending ")[1].split(" dB")[0])
    assert lfcl_psnr > blend_psnr + 3
    assert len(list((tmp_path / "demo" / "dense").glob("*.png"))) == 17


def test_small_change_reaches_the_guide_and_is_checked(capsys):
    from lfcl.cli import build_parser, solver_settings

    args = build_parser().parse_args(["reconstruct", "in", "-o", "out", "--rate", "2", "--small-change", "0.08"])
    assert solver_settings(args)["guide_options"].small_change == 0.08
    args = build_parser().parse_args(["reconstruct", "in", "-o", "out", "--rate", "2"])
    assert solver_settings(args)["guide_options"].small_change == 0.0  # off by default
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["reconstruct", "in", "-o", "out", "--rate", "2", "--small-change", "1.5"])
    assert exc.value.code == 2 and "must be between 0 and 1, got '1.5'" in capsys.readouterr().err


def test_the_matcher_reaches_the_guide_and_is_checked(capsys):
    from lfcl.cli import build_parser, solver_settings
    from lfcl.disparity import DEFAULT_MATCHER

    args = build_parser().parse_args(["reconstruct", "in", "-o", "out", "--rate", "2", "--matcher", "two-sided"])
    assert solver_settings(args)["guide_options"].matcher == "two-sided"
    args = build_parser().parse_args(["reconstruct", "in", "-o", "out", "--rate", "2"])
    assert solver_settings(args)["guide_options"].matcher == DEFAULT_MATCHER == "two-sided-halfshift"
    with pytest.raises(SystemExit) as exc:
        build_parser().parse_args(["reconstruct", "in", "-o", "out", "--rate", "2", "--matcher", "sgm"])
    assert exc.value.code == 2 and "invalid choice: 'sgm'" in capsys.readouterr().err
