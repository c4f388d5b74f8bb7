import numpy as np
import pytest

from lfcl.io import InputError, hci_disparity_range, output_names, read_folder, read_image, read_pfm, write_image


@pytest.mark.parametrize("ext,dtype", [(".png", np.uint8), (".png", np.uint16), (".exr", np.float32),
                                       (".exr", np.float16), (".tif", np.uint16)])
def test_images_round_trip_in_their_bit_depth(tmp_path, ext, dtype):
    rng = np.random.default_rng(0)
    if np.dtype(dtype).kind == "u":
        img = rng.integers(0, np.iinfo(dtype).max, size=(5, 7, 3)).astype(dtype)
    else:
        img = rng.uniform(1e-3, 1e3, size=(5, 7, 3)).astype(dtype)
    path = tmp_path / f"a{ext}"
    write_image(path, img)
    back = read_image(path)
    assert back.dtype == img.dtype
    np.testing.assert_array_equal(back, img)
    assert [p.name for p in tmp_path.iterdir()] == [path.name]  # no temporary left behind


@pytest.mark.parametrize("kind, channels, endian", [("PF", 3, "<"), ("Pf", 1, ">")])
def test_pfm_is_read_top_row_first_whatever_the_installed_openimageio_does(tmp_path, kind, channels, endian):
    # a PFM file stores its bottom row first; a negative scale marks little-endian floats
    img = np.arange(4 * 5 * channels, dtype=np.float32).reshape(4, 5, channels)
    path = tmp_path / "d.pfm"
    scale = "-1.0" if endian == "<" else "1.0"
    path.write_bytes(f"{kind}\n5 4\n{scale}\n".encode() + img[::-1].astype(endian + "f4").tobytes())
    np.testing.assert_array_equal(read_image(path), img)
    write_image(tmp_path / "e.pfm", img)  # and written as the format defines
    assert (tmp_path / "e.pfm").read_bytes()[-4 * 5 * channels * 4:] == img[::-1].astype("<f4").tobytes()
    np.testing.assert_array_equal(read_pfm(tmp_path / "e.pfm"), img)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.pfm", "e.pfm"]  # no temporary left behind


def test_bad_pfm_files_are_refused_naming_the_file(tmp_path):
    (tmp_path / "x.pfm").write_bytes(b"P6\n5 4\n255\n" + bytes(60))
    with pytest.raises(InputError, match=r"x\.pfm: not a PFM file"):
        read_image(tmp_path / "x.pfm")
    (tmp_path / "y.pfm").write_bytes(b"Pf\n5 4\n-1.0\n" + bytes(8))
    with pytest.raises(InputError, match=r"y\.pfm: PFM data truncated \(2 of 20 values"):
        read_image(tmp_path / "y.pfm")
    with pytest.raises(InputError, match="PFM holds 1 or 3 channels, not 2"):
        write_image(tmp_path / "z.pfm", np.zeros((2, 2, 2), np.float32))
    assert not (tmp_path / "z.pfm").exists() and not list(tmp_path.glob(".*partial*"))


def _write_views(folder, names, shape=(4, 6, 3)):
    folder.mkdir(parents=True, exist_ok=True)
    for k, name in enumerate(names):
        write_image(folder / name, np.full(shape, k * 10, np.uint8))


def test_numbered_views_sort_numerically_and_names_mirror_the_scheme(tmp_path):
    _write_views(tmp_path / "v", ["view_10.png", "view_2.png", "view_1.png"])
    f = read_folder(tmp_path / "v")
    assert [p.name for p in f.files] == ["view_1.png", "view_2.png", "view_10.png"]
    assert f.views[:, 0, 0, 0].tolist() == [20, 10, 0]
    assert output_names(f, 2) == [f"view_{k}.png" for k in range(1, 6)]
    _write_views(tmp_path / "c", ["0001.png", "0002.png", "0003.png"])
    assert output_names(read_folder(tmp_path / "c"), 2)[-1] == "0005.png"
    every = read_folder(tmp_path / "c", every=2)
    assert [p.name for p in every.files] == ["0001.png", "0003.png"]


def test_hci_and_stanford_schemes(tmp_path):
    _write_views(tmp_path / "h", [f"input_Cam{k:03d}.png" for k in range(36, 39)])
    (tmp_path / "h" / "parameters.cfg").write_text("[meta]\ndisp_min = -1.5\ndisp_max = 2.0\n")
    h = read_folder(tmp_path / "h")
    assert h.scheme == "hci" and hci_disparity_range(tmp_path / "h") == (-1.5, 2.0)
    assert output_names(h, 2)[:2] == ["input_Cam036.png", "input_Cam037.png"]
    _write_views(tmp_path / "s", ["out_00_00_-1.0_10.0_.png", "out_00_01_-1.0_20.0_.png"])
    s = read_folder(tmp_path / "s")
    assert s.scheme == "stanford"
    assert output_names(s, 2) == ["out_00_00_-1.000000_10.000000_.png", "out_00_01_-1.000000_15.000000_.png",
                                  "out_00_02_-1.000000_20.000000_.png"]
    _write_views(tmp_path / "g", ["out_00_00_0_0_.png", "out_01_00_0_0_.png"])
    with pytest.raises(InputError, match="grid rows"):
        read_folder(tmp_path / "g")


def test_folder_errors_name_the_problem(tmp_path):
    with pytest.raises(InputError, match="no such folder"):
        read_folder(tmp_path / "missing")
    (tmp_path / "empty").mkdir()
    with pytest.raises(InputError, match="no image files"):
        read_folder(tmp_path / "empty")
    _write_views(tmp_path / "one", ["0001.png"])
    with pytest.raises(InputError, match="need at least 2 views"):
        read_folder(tmp_path / "one")
    _write_views(tmp_path / "bad", ["0001.png", "0002.png"])
    (tmp_path / "bad" / "0003.png").write_text("not an image")
    with pytest.raises(InputError, match="0003.png: cannot read"):
        read_folder(tmp_path / "bad")
    _write_views(tmp_path / "size", ["0001.png"])
    write_image(tmp_path / "size" / "0002.png", np.zeros((5, 6, 3), np.uint8))
    with pytest.raises(InputError, match="0002.png: size 6x5"):
        read_folder(tmp_path / "size")
    (tmp_path / "nan").mkdir()
    write_image(tmp_path / "nan" / "0001.exr", np.zeros((4, 4, 3), np.float32))
    write_image(tmp_path / "nan" / "0002.exr", np.full((4, 4, 3), np.nan, np.float32))
    with pytest.raises(InputError, match="0002.exr: 48 NaN/Inf"):
        read_folder(tmp_path / "nan")
