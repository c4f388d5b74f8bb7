"""The rectification check (lfcl.rectification): rectified rows pass, shifted and rotated
views are measured at the right offset, flat views are not measured, and the API and the
command line warn."""

import json
import warnings

import numpy as np
import pytest

import lfcl
from lfcl.cli import main
from lfcl.io import write_image
from lfcl.rectification import LIMIT, RectificationWarning, check_files, check_rectification

H, W = 96, 160


def _texture(x, y, seed=0):
    """A smooth random 2-D texture in 0..1 at real coordinates (exact at any shift or rotation)."""
    rng = np.random.default_rng(seed)
    out = np.zeros(np.broadcast(x, y).shape)
    for _ in range(40):
        f, angle, phase = rng.uniform(0.02, 0.2), rng.uniform(0, np.pi), rng.uniform(0, 2 * np.pi)
        out += np.cos(2 * np.pi * f * (x * np.cos(angle) + y * np.sin(angle)) + phase) / 40
    return 0.5 + out


def _row(n=5, disparity=1.5, moved=None, dy=0.0, degrees=0.0, seed=0):
    """n views of a fronto-parallel layer (content moves by ``disparity`` px toward smaller x per
    view); view ``moved`` also shifted down by ``dy`` px and rotated by ``degrees`` about the centre."""
    y, x = np.mgrid[0:H, 0:W].astype(np.float64)
    views = []
    for k in range(n):
        xs, ys = x, y
        if k == moved:
            t = np.radians(degrees)
            cx, cy = (W - 1) / 2, (H - 1) / 2
            xs = cx + (x - cx) * np.cos(t) - (y - cy) * np.sin(t)
            ys = cy + (x - cx) * np.sin(t) + (y - cy) * np.cos(t) - dy
        views.append(_texture(xs + disparity * k, ys, seed))
    return np.stack(views)


def test_a_rectified_row_passes_and_a_shifted_view_is_measured():
    found = check_rectification(_row())
    assert found.rectified is True and found.worst.edge < 0.06 and all(p.tiles >= 8 for p in found.pairs)
    shifted = check_rectification(_row(moved=2, dy=0.7), pairs=4)
    assert shifted.rectified is False
    worst = shifted.worst
    assert (worst.first, worst.second) in ((1, 2), (2, 3)) and abs(worst.edge - 0.7) < 0.05
    by_pair = {(p.first, p.second): p.median for p in shifted.pairs}
    assert by_pair[(1, 2)] == pytest.approx(0.7, abs=0.05)  # the second view's content lies lower
    assert by_pair[(2, 3)] == pytest.approx(-0.7, abs=0.05)
    assert check_rectification(_row(moved=2, dy=0.3)).rectified is True  # under LIMIT, and measured so
    assert check_rectification(_row(moved=2, dy=0.3)).worst.edge == pytest.approx(0.3, abs=0.05)
    assert LIMIT == 0.5


def test_a_rotation_shows_at_the_corners_not_in_the_median():
    found = check_rectification(_row(moved=1, degrees=0.5))
    corner = np.hypot(W, 0) / 2 * np.tan(np.radians(0.5))  # the offset a rotation makes at the left and right edges
    worst = found.worst
    assert found.rectified is False and abs(worst.median) < 0.15
    assert worst.edge == pytest.approx(corner, rel=0.25)


def test_a_column_of_cameras_is_measured_across_x():
    column = np.swapaxes(_row(moved=3, dy=0.8, disparity=2.0), 1, 2)  # transposed: cameras one above another
    rotated = check_rectification(column)  # read as a row: its content moves 2 px vertically from view to view
    assert rotated.rectified is False and rotated.worst.median == pytest.approx(-2.0, abs=0.1)
    assert "rotated by 90 degrees" in rotated.message()
    found = check_rectification(column, across="horizontal")
    assert found.rectified is False and found.worst.edge == pytest.approx(0.8, abs=0.05)
    with pytest.raises(ValueError, match="across"):
        check_rectification(column, across="diagonal")


def test_flat_and_one_dimensional_views_are_not_measured():
    flat = np.full((4, H, W), 0.5)
    assert check_rectification(flat).rectified is None
    stripes = np.broadcast_to(_row()[:, :1], (5, H, W))  # constant along y: no vertical offset to see
    found = check_rectification(stripes)
    assert found.rectified is None and "no textured tiles" in found.message()
    assert check_rectification(_row()[:, :8]).rectified is None  # 8 rows: too small to tile


def test_reconstruct_warns_on_unrectified_views_and_says_so_in_its_details():
    views = (np.clip(_row(n=3, moved=1, dy=1.0), 0, 1) * 255).round().astype(np.uint8)[:, :32]
    with pytest.warns(RectificationWarning, match=r"view 0 and view 1 are up to \d\.\d\d px apart vertically"):
        info = lfcl.reconstruct_with_info(views, 2, disparity=(-2, 0), backend="numpy", quality="fast")
    assert info.details["rectification"]["rectified"] is False
    with warnings.catch_warnings():
        warnings.simplefilter("error", RectificationWarning)
        info = lfcl.reconstruct_with_info(views, 2, disparity=(-2, 0), backend="numpy", quality="fast",
                                          check_rectified=False)
    assert "rectification" not in info.details


def test_a_grid_is_checked_once_along_its_central_row_and_column():
    row = (np.clip(_row(n=3), 0, 1) * 255).round().astype(np.uint8)[:, :64]
    grid = np.stack([row, row, row])  # rows identical: the central column has no offset either way
    with warnings.catch_warnings():
        warnings.simplefilter("error", RectificationWarning)
        info = lfcl.reconstruct_grid_with_info(grid, 2, disparity=(-2, 0), disparity_v=(0, 0), backend="numpy",
                                               quality="fast", guide="none")
    assert info.rectification["rows"]["rectified"] is True and info.rectification["columns"]["rectified"] is True
    assert not any("rectification" in p.details for p in info.passes)


@pytest.fixture
def shifted_folder(tmp_path):
    folder = tmp_path / "row"
    folder.mkdir()
    views = (np.clip(_row(moved=3, dy=0.9), 0, 1) * 255).round().astype(np.uint8)
    for k, view in enumerate(views):
        write_image(folder / f"{k + 1:04d}.png", view)
    return folder


def test_the_check_command_names_the_views_and_fails_where_they_are_not_rectified(shifted_folder, tmp_path, capsys):
    assert main(["check", str(shifted_folder)]) == 1
    out = capsys.readouterr().out
    assert "row (5 views): NOT rectified" in out and ("0003.png and 0004.png are up to 0.9" in out or
                                            "0004.png and 0005.png are up to 0.9" in out)
    assert main(["check", str(shifted_folder), "--every", "2", "--json"]) == 0  # 0001, 0003, 0005: not 0004
    report = json.loads(capsys.readouterr().out)["row"]
    assert report["rectification"]["rectified"] is True
    lo, hi = report["disparity"]["estimated"]  # the layer moves 1.5 px per view toward smaller x: 3 px two apart
    assert lo <= 3.0 <= hi and hi - lo < 2
    found = check_files(sorted(shifted_folder.iterdir()))
    assert found.rectified is False


def test_reconstruct_warns_on_one_line_and_records_the_check(shifted_folder, tmp_path, capsys):
    out = tmp_path / "dense"
    assert main(["reconstruct", str(shifted_folder), "-o", str(out), "--rate", "2", "--backend", "numpy",
                 "--disparity", "-2", "0", "--quality", "fast", "--rows", "0:16", "--quiet"]) == 0
    err = capsys.readouterr().err
    warning = [line for line in err.splitlines() if "not rectified" in line]
    assert len(warning) == 1 and warning[0].startswith(("lfcl: warning: 0003.png and 0004.png",
                                                        "lfcl: warning: 0004.png and 0005.png"))
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["rectification"]["rectified"] is False  # measured on the whole images, not --rows' 16
    out2 = tmp_path / "dense2"
    assert main(["reconstruct", str(shifted_folder), "-o", str(out2), "--rate", "2", "--backend", "numpy",
                 "--disparity", "-2", "0", "--quality", "fast", "--rows", "0:16", "--quiet",
                 "--no-rectification-check"]) == 0
    assert "not rectified" not in capsys.readouterr().err
    assert json.loads((out2 / "manifest.json").read_text())["rectification"] is None


def test_the_shared_rows_are_rectified(shared):
    """No false alarm on real data: the HCI renders and the Lytro row read under 0.2 px."""
    from lfcl.io import read_folder

    for scene in ("hci_backgammon_row4", "hci_tower_row4", "lytro_2067_row05"):
        found = check_files(read_folder(shared("data", scene), every=2, load=False).files, pairs=2)
        assert found.rectified is True and found.worst.edge < 0.2, scene
