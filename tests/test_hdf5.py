"""HDF5 light fields (lfcl.hdf5): rows and grids read from one dataset stream through the
command line as folders do, give the same bytes, evaluate against the file, and bad names
or axes are one-line errors."""

import json

import numpy as np
import pytest

from lfcl.cli import main
from lfcl.hdf5 import open_light_field
from lfcl.io import read_grid, read_image, write_image
from lfcl.synthetic import make_scene

h5py = pytest.importorskip("h5py")


@pytest.fixture(scope="module")
def row_views():
    scene = make_scene(height=16, width=64, disparities=(0.0, 1.0, 2.0), seed=11)
    return np.stack([np.rint(scene.render(k) * 255).astype(np.uint8) for k in range(5)])  # (5, 16, 64, 3)


@pytest.fixture(scope="module")
def row_sources(tmp_path_factory, row_views):
    """The same row as numbered PNGs, as an HDF5 dataset (u, y, x, c) and (y, x, c, u)."""
    root = tmp_path_factory.mktemp("h5row")
    folder = root / "pngs"
    folder.mkdir()
    for k, view in enumerate(row_views):
        write_image(folder / f"{k + 1:04d}.png", view)
    with h5py.File(root / "row.h5", "w") as f:
        f.create_dataset("LF", data=row_views, chunks=(1, 4, 64, 3))
        f.create_dataset("meta/transposed", data=np.moveaxis(row_views, 0, -1))
        f.create_dataset("big_endian_16", data=row_views.astype(">u2") * 257)  # 16 bits, stored big-endian
    return folder, root / "row.h5"


def _images(out):
    manifest = json.loads((out / "manifest.json").read_text())
    return manifest, [read_image(out / v["file"]) for v in manifest["views"]]


def test_a_row_in_hdf5_gives_the_bytes_of_the_same_row_as_images(row_sources, row_views, tmp_path, capsys):
    folder, h5 = row_sources
    common = ["--rate", "2", "--backend", "numpy", "--disparity", "0", "2", "--quality", "fast", "--quiet"]
    assert main(["reconstruct", str(folder), "-o", str(tmp_path / "a"), *common]) == 0
    assert main(["reconstruct", str(h5), "-o", str(tmp_path / "b"), *common]) == 0
    assert main(["reconstruct", f"{h5}::meta/transposed", "-o", str(tmp_path / "c"), "--h5-axes", "yxcu", *common]) == 0
    assert main(["reconstruct", f"{h5}::big_endian_16", "-o", str(tmp_path / "e"), *common]) == 0
    (_, sixteen) = _images(tmp_path / "e")
    assert sixteen[0].dtype == np.uint16 and np.array_equal(sixteen[0], row_views[0].astype(np.uint16) * 257)
    (_, a), (mb, b), (_, c) = _images(tmp_path / "a"), _images(tmp_path / "b"), _images(tmp_path / "c")
    assert len(a) == len(b) == len(c) == 9
    assert all(np.array_equal(x, y) and np.array_equal(x, z) for x, y, z in zip(a, b, c))
    assert [v["file"] for v in mb["views"]][:2] == ["row_0001.png", "row_0002.png"]
    assert mb["views"][2]["source_file"] == "row.h5::LF[1]" and mb["h5_axes"] == "uyxc"
    capsys.readouterr()
    every2 = ["--every", "2", "--rate", "2", "--backend", "numpy", "--disparity", "0", "4", "--quality", "fast",
              "--quiet"]
    assert main(["reconstruct", str(h5), "-o", str(tmp_path / "d"), *every2]) == 0
    assert main(["evaluate", str(tmp_path / "d"), str(h5), "--json"]) == 0  # the truth read from the same file
    report = json.loads(capsys.readouterr().out)
    assert [v["truth"] for v in report["views"]] == ["row.h5::LF[1]", "row.h5::LF[3]"] and report["psnr_mean"] > 25


def test_a_grid_in_hdf5_is_reconstructed_and_evaluated_like_a_folder(tmp_path, capsys):
    scene = make_scene(height=16, width=48, disparities=(0.0, 1.0), seed=5)
    row = np.stack([np.rint(scene.render(k) * 255).astype(np.uint8) for k in range(3)])
    grid = np.stack([np.roll(row, -i, axis=1) for i in range(3)])  # (3, 3, 16, 48, 3): 1 px per row downward
    with h5py.File(tmp_path / "grid.h5", "w") as f:
        f.create_dataset("LF", data=grid)
    lf = open_light_field(tmp_path / "grid.h5")
    assert lf.grid == (3, 3) and lf.image == (16, 48, 3) and lf.axes == "vuyxc"
    assert read_grid(tmp_path / "grid.h5", load=True).views.shape == grid.shape
    out = tmp_path / "dense"
    assert main(["reconstruct", str(tmp_path / "grid.h5"), "-o", str(out), "--rate", "2", "--every", "2", "--backend",
                 "numpy", "--disparity", "0", "2", "--disparity-v", "0", "2", "--quality", "fast", "--quiet"]) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["grid"]["output_shape"] == [3, 3] and manifest["views"][0]["file"] == "grid_000.png"
    assert main(["evaluate", str(out), str(tmp_path / "grid.h5"), "--json"]) == 0
    report = json.loads(capsys.readouterr().out)
    assert len(report["views"]) == 5 and report["views"][0]["truth"] == "grid.h5::LF[0, 1]"


def test_an_unrectified_hdf5_row_is_warned_about_by_view_name(tmp_path, capsys):
    scene = make_scene(height=96, width=160, disparities=(0.0, 1.0, 2.0), seed=11)  # tall enough to tile
    moved = np.stack([np.rint(scene.render(k) * 255).astype(np.uint8) for k in range(5)])
    moved[3] = np.roll(moved[3], 2, axis=0)  # view 3 two rows lower
    with h5py.File(tmp_path / "moved.h5", "w") as f:
        f.create_dataset("LF", data=moved)
    assert main(["reconstruct", str(tmp_path / "moved.h5"), "-o", str(tmp_path / "out"), "--rate", "2", "--backend",
                 "numpy", "--disparity", "0", "2", "--quality", "fast", "--quiet", "--rows", "0:16"]) == 0
    warning = [line for line in capsys.readouterr().err.splitlines() if line.startswith("lfcl: warning:")]
    assert len(warning) == 1 and "moved.h5::LF[" in warning[0] and "vertically" in warning[0]


def test_hdf5_names_and_axes_that_do_not_fit_are_one_line_errors(row_sources, tmp_path, capsys):
    _, h5 = row_sources
    with h5py.File(tmp_path / "two.h5", "w") as f:
        f.create_dataset("a", data=np.zeros((2, 8, 8)))
        f.create_dataset("b", data=np.zeros((2, 8, 8)))
        f.create_dataset("text", data=np.zeros((2, 8, 8), dtype=np.int32))
    cases = [
        ([str(tmp_path / "two.h5")], "several datasets of 3 to 5 axes (a, b, text); name one as"),
        ([f"{h5}::nothing"], "no dataset 'nothing'"),
        ([f"{tmp_path / 'two.h5'}::text"], "pixel type int32 is not an image's"),
        ([str(h5), "--h5-axes", "uyx"], "axes 'uyx' do not fit a dataset of shape (5, 16, 64, 3)"),
        ([str(h5), "--h5-axes", "ccxy"], "do not fit"),
        ([str(tmp_path / "missing.h5")], "missing.h5: no such file"),
    ]
    for argv, message in cases:
        assert main(["reconstruct", *argv, "-o", str(tmp_path / "out"), "--rate", "2"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and message in err, err


def test_tower_4d_from_hdf5_streams_to_the_bytes_of_its_png_folder(shared, tmp_path):
    """Real data: Tower 4-D's 9 x 9 grid as one HDF5 dataset (chunked by image rows), a window
    of it reconstructed with the same ranges from the file and from the PNG folder."""
    folder = shared("data", "hci_tower_4d")
    grid = read_grid(folder, every=(4, 4)).loaded()
    with h5py.File(tmp_path / "tower.h5", "w") as f:
        f.create_dataset("LF", data=grid, chunks=(1, 1, 32, grid.shape[3], 3))
    common = ["--rate", "2", "--rows", "240:256", "--cols", "240:288", "--disparity", "-7.2", "6.4", "--disparity-v",
              "-7.2", "6.4", "--quality", "fast", "--quiet", "--backend", "numpy"]
    assert main(["reconstruct", str(folder), "-o", str(tmp_path / "png"), "--every", "4", *common]) == 0
    assert main(["reconstruct", str(tmp_path / "tower.h5"), "-o", str(tmp_path / "h5"), *common]) == 0
    (_, a), (_, b) = _images(tmp_path / "png"), _images(tmp_path / "h5")
    assert len(a) == len(b) == 25 and all(np.array_equal(x, y) for x, y in zip(a, b))


def test_an_hdf5_row_killed_with_sigkill_resumes_to_the_uninterrupted_bytes(tmp_path):
    """Bands read from the dataset's hyperslabs resume like a folder's (kill -9, then --resume)."""
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    from lfcl.stream import WORK_DIR

    scene = make_scene(height=48, width=96, disparities=(0.0, 1.0, 2.0), seed=9)
    with h5py.File(tmp_path / "row.h5", "w") as f:
        f.create_dataset("LF", data=np.rint(np.stack(scene.views(np.arange(5))) * 255).astype(np.uint8))
    args = ["--rate", "2", "--disparity", "0", "2", "--quality", "fast", "--band-rows", "6", "--quiet"]
    assert main(["reconstruct", str(tmp_path / "row.h5"), "-o", str(tmp_path / "ref"), *args]) == 0
    out = tmp_path / "out"
    state = out / WORK_DIR / "state.json"
    run = "import sys; from lfcl.cli import main; sys.exit(main(sys.argv[1:]))"
    proc = subprocess.Popen([sys.executable, "-c", run, "reconstruct", str(tmp_path / "row.h5"), "-o", str(out), *args],
                            cwd=Path(__file__).resolve().parents[1], stderr=subprocess.PIPE)
    deadline = time.time() + 180
    while time.time() < deadline and proc.poll() is None:
        try:
            if 1 <= len(json.loads(state.read_text())["done"]) < 8:
                break
        except (OSError, ValueError):
            pass
        time.sleep(0.02)
    assert proc.poll() is None, "the run ended before it could be killed"
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    assert main(["reconstruct", str(tmp_path / "row.h5"), "-o", str(out), "--resume", *args]) == 0
    assert json.loads((out / "manifest.json").read_text())["memory"]["bands_resumed"] >= 1
    (_, a), (_, b) = _images(tmp_path / "ref"), _images(out)
    assert len(a) == 9 and all(np.array_equal(x, y) for x, y in zip(a, b))
