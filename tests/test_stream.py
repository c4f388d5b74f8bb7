"""Streaming in bands, bounded memory, resume after kill -9 and a full disk, Dask workers."""

import errno
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from lfcl.cli import main
from lfcl.io import read_folder, write_image
from lfcl.stream import WORK_DIR, parse_memory
from lfcl.synthetic import make_scene

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def row_folder(tmp_path_factory):
    """5 views of 48 x 96 in a folder (a synthetic row, every 2nd view of 9)."""
    scene = make_scene(height=48, width=96, disparities=(0.0, 1.0, 2.0), seed=9)
    folder = tmp_path_factory.mktemp("row")
    for k, view in enumerate(scene.views(np.arange(5))):
        write_image(folder / f"{k:04d}.png", np.rint(view * 255).astype(np.uint8))
    return folder


ARGS = ["--rate", "2", "--disparity", "0", "2", "--quality", "fast", "--band-rows", "6", "--quiet"]


def _images(folder: Path) -> dict:
    return {f.name: f.read_bytes() for f in sorted(folder.glob("*.png"))}


@pytest.fixture(scope="module")
def reference(row_folder, tmp_path_factory):
    out = tmp_path_factory.mktemp("ref") / "out"
    assert main(["reconstruct", str(row_folder), "-o", str(out)] + ARGS) == 0
    return out


def test_a_streamed_run_writes_every_view_and_records_memory(reference, row_folder):
    manifest = json.loads((reference / "manifest.json").read_text())
    assert len(_images(reference)) == 9 and not (reference / WORK_DIR).exists()
    mem = manifest["memory"]
    assert mem["bands"] == 8 and mem["rows_per_band"] == 6 and mem["peak_rss_bytes"] > 0
    views = read_folder(reference).loaded()
    np.testing.assert_array_equal(views[::2], read_folder(row_folder).loaded())  # captured views bit-exact



def _kill_9_when(cmd: list, ready, timeout: float = 180) -> None:
    """Run ``cmd`` and SIGKILL it as soon as ``ready()`` is true (it must still be running)."""
    proc = subprocess.Popen(cmd, cwd=ROOT, stderr=subprocess.PIPE)
    deadline = time.time() + timeout
    while time.time() < deadline and proc.poll() is None and not ready():
        time.sleep(0.02)
    assert proc.poll() is None, f"the run ended before it could be killed: {proc.stderr.read().decode()[-500:]}"
    proc.send_signal(signal.SIGKILL)
    proc.wait()

def test_kill_9_then_resume_gives_the_uninterrupted_result(reference, row_folder, tmp_path):
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from lfcl.cli import main; sys.exit(main(sys.argv[1:]))",
           "reconstruct", str(row_folder), "-o", str(out)] + ARGS
    state = out / WORK_DIR / "state.json"

    def some_bands_done() -> bool:
        try:
            return 1 <= len(json.loads(state.read_text())["done"]) < 8
        except (OSError, ValueError):
            return False

    _kill_9_when(cmd, some_bands_done)
    assert not list(out.glob("*.png")), "no image under a final name before the run finished"
    assert main(["reconstruct", str(row_folder), "-o", str(out)] + ARGS) == 2  # needs --resume
    assert main(["reconstruct", str(row_folder), "-o", str(out), "--resume"] + ARGS) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["memory"]["bands_resumed"] >= 1
    assert _images(out) == _images(reference)
    assert not (out / WORK_DIR).exists() and not list(out.glob(".*partial*"))



@pytest.fixture(scope="module")
def grid_folder(tmp_path_factory):
    """A 3 x 3 grid of 24 x 40 views, numbered row-major (every 2nd view of a 5 x 5 grid)."""
    scene = make_scene(height=24, width=40, disparities=(0.0, 1.0, 2.0), seed=5)
    folder = tmp_path_factory.mktemp("grid")
    for i, row in enumerate(scene.grid(np.arange(3.0), np.arange(3.0))):
        for j, view in enumerate(row):
            write_image(folder / f"{i * 3 + j:03d}.png", np.rint(view * 255).astype(np.uint8))
    return folder


GRID_ARGS = ["--grid", "3x3", "--rate", "2", "--disparity", "0", "2", "--disparity-v", "0", "2",
             "--quality", "fast", "--band-rows", "4", "--quiet"]


def test_a_grid_killed_in_its_column_pass_resumes_to_the_uninterrupted_result(grid_folder, tmp_path):
    reference = tmp_path / "ref"
    assert main(["reconstruct", str(grid_folder), "-o", str(reference)] + GRID_ARGS) == 0
    assert len(_images(reference)) == 25
    out = tmp_path / "out"
    cmd = [sys.executable, "-c", "import sys; from lfcl.cli import main; sys.exit(main(sys.argv[1:]))",
           "reconstruct", str(grid_folder), "-o", str(out)] + GRID_ARGS
    _kill_9_when(cmd, lambda: bool(list((out / WORK_DIR).glob("col_*/state.json"))))  # the column pass begun
    assert not list(out.glob("*.png")), "no image under a final name before the run finished"
    assert main(["reconstruct", str(grid_folder), "-o", str(out), "--resume"] + GRID_ARGS) == 0
    memory = json.loads((out / "manifest.json").read_text())["memory"]
    assert memory["bands_resumed"] >= 3 * 6, "the finished row passes (3 rows x 6 bands) were not redone"
    assert _images(out) == _images(reference)
    assert not (out / WORK_DIR).exists()


def test_a_streamed_grid_runs_columns_first_when_asked_and_resumes(grid_folder, tmp_path):
    """--order columns: the captured columns first, then every dense row; unguided, it gives
    the in-memory grid of the same order exactly (not the rows-first one), and resumes after kill -9."""
    from lfcl.grid import reconstruct_grid
    from lfcl.io import read_grid

    args = GRID_ARGS + ["--order", "columns", "--guide", "none", "--iterations", "3"]
    out = tmp_path / "cols"
    assert main(["reconstruct", str(grid_folder), "-o", str(out)] + args) == 0
    assert json.loads((out / "manifest.json").read_text())["grid"]["order"] == "columns"
    streamed = read_grid(out, grid=(5, 5)).loaded().astype(np.float64)
    inputs = read_grid(grid_folder, grid=(3, 3)).loaded()
    kw = dict(disparity=(0, 2), disparity_v=(0, 2), guide="none", iterations=3, check_rectified=False)
    columns, rows = (reconstruct_grid(inputs, 2, order=o, **kw).astype(np.float64) for o in ("columns", "rows"))
    np.testing.assert_array_equal(streamed, columns)
    assert np.abs(streamed - rows).mean() > 0.1
    killed = tmp_path / "killed"
    cmd = [sys.executable, "-c", "import sys; from lfcl.cli import main; sys.exit(main(sys.argv[1:]))",
           "reconstruct", str(grid_folder), "-o", str(killed)] + args
    _kill_9_when(cmd, lambda: bool(list((killed / WORK_DIR).glob("row_*/state.json"))))  # the row pass begun
    assert main(["reconstruct", str(grid_folder), "-o", str(killed), "--resume"] + args) == 0
    assert _images(killed) == _images(out) and not (killed / WORK_DIR).exists()
    assert main(["reconstruct", str(grid_folder), "-o", str(tmp_path / "mean"), "--order", "mean"] + GRID_ARGS) == 2


def test_the_streamed_run_honours_luma_only(reference, row_folder, tmp_path):
    out = tmp_path / "luma"
    assert main(["reconstruct", str(row_folder), "-o", str(out), "--luma-only"] + ARGS) == 0
    assert json.loads((out / "manifest.json").read_text())["parameters"]["luma_only"] is True
    luma, full = read_folder(out).loaded(), read_folder(reference).loaded()
    np.testing.assert_array_equal(luma[::2], full[::2])  # captured views exact through the colour transform
    assert np.abs(luma.astype(int) - full.astype(int)).max() > 0  # it did take the luma-only path

def test_a_full_disk_is_one_line_leaves_no_partial_image_and_resumes(reference, row_folder, tmp_path, monkeypatch,
                                                                     capsys):
    import lfcl.stream as stream

    out = tmp_path / "out"
    real = stream._ensure_space
    calls = []

    def full_after_three(folder, needed, what):
        calls.append(what)
        if len(calls) > 3:
            raise OSError(errno.ENOSPC, "No space left on device", str(what))
        real(folder, needed, what)

    monkeypatch.setattr(stream, "_ensure_space", full_after_three)
    assert main(["reconstruct", str(row_folder), "-o", str(out)] + ARGS) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err[-1].startswith("lfcl: error: ") and "no space left" in err[-1] and "--resume" in err[-1]
    assert "Traceback" not in "".join(err)
    assert len(_images(out)) == 3 and not list(out.glob(".*partial*"))  # three complete, nothing half-written
    monkeypatch.setattr(stream, "_ensure_space", real)  # space freed
    assert main(["reconstruct", str(row_folder), "-o", str(out), "--resume"] + ARGS) == 0
    assert _images(out) == _images(reference)


def test_a_disk_too_small_for_the_work_store_fails_before_any_work(row_folder, tmp_path, monkeypatch, capsys):
    import lfcl.stream as stream

    def no_space(fd, size):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(stream, "_allocate", no_space)
    out = tmp_path / "out"
    assert main(["reconstruct", str(row_folder), "-o", str(out)] + ARGS) == 2
    assert "no space left" in capsys.readouterr().err
    assert not (out / WORK_DIR).exists() and not list(out.iterdir())


def test_memory_budgets_are_parsed_and_checked(row_folder, tmp_path, capsys):
    assert parse_memory("2GB") == 2_000_000_000 and parse_memory("512M") == 512_000_000
    with pytest.raises(ValueError, match="expected a size"):
        parse_memory("lots")
    out = tmp_path / "out"
    args = [a for a in ARGS if a not in ("--band-rows", "6")]
    assert main(["reconstruct", str(row_folder), "-o", str(out), "--memory", "20MB"] + args) == 2
    assert "too little" in capsys.readouterr().err


def test_the_library_default_budget_is_the_command_lines_not_a_fixed_2gb(row_folder, tmp_path, monkeypatch):
    # A caller's process may already hold more than 2 GB (a notebook; this suite, seen at
    # 1.8 GB): without a budget run_row takes the CLI's default (a quarter of the available
    # memory), so it ran where a fixed 2 GB raised "too little".
    import lfcl.jobs
    from lfcl.io import output_names
    from lfcl.jobs import run_row

    monkeypatch.setattr(lfcl.jobs, "current_rss_bytes", lambda: int(2.5e9))
    monkeypatch.setattr(lfcl.jobs, "default_memory", lambda: int(8e9))
    folder = read_folder(row_folder, load=False)
    job = run_row(folder.files, tmp_path / "out", output_names(folder, 2), 2, disparity=(0, 2),
                  options=dict(quality="fast"))
    assert job.memory_budget == int(8e9) and len(list((tmp_path / "out").glob("*.png"))) == 9
    with pytest.raises(ValueError, match="too little"):  # an explicit budget still binds
        run_row(folder.files, tmp_path / "out2", output_names(folder, 2), 2, disparity=(0, 2),
                memory=int(2e9), options=dict(quality="fast"))


@pytest.fixture(scope="module")
def cluster():
    pytest.importorskip("distributed")
    from lfcl.distributed import local_cluster

    client = local_cluster(2)
    yield client
    client.close()
    client.cluster.close()


def test_two_dask_workers_give_the_single_process_result(reference, row_folder, tmp_path, cluster):
    from lfcl.io import output_names
    from lfcl.jobs import run_row

    folder = read_folder(row_folder, load=False)
    out = tmp_path / "out"
    out.mkdir()
    job = run_row(folder.files, out, output_names(folder, 2), 2, disparity=(0, 2), client=cluster,
                  options=dict(quality="fast", rows_per_block=6))
    assert _images(out) == _images(reference)
    assert job.details["workers"] == 2 and sum(job.details["bands_on"].values()) == 8



def _local_and_dask_runs(folder: Path, tmp_path: Path, cluster, disparity, options) -> dict:
    """The row in ``folder`` streamed in this process and on the two Dask workers: the same images."""
    from lfcl.io import output_names
    from lfcl.jobs import run_row

    files = read_folder(folder, load=False)
    jobs = {}
    for where, client in (("local", None), ("dask", cluster)):
        out = tmp_path / where
        out.mkdir()
        jobs[where] = run_row(files.files, out, output_names(files, 2), 2, disparity=disparity, client=client,
                              options=options)
    assert _images(tmp_path / "local") == _images(tmp_path / "dask")
    return jobs


def test_frames_fitted_per_band_on_dask_workers_match_the_local_run(row_folder, tmp_path, cluster):
    # a given range far wider than the scene's 0 .. 2 px: every band fits a smaller frame
    jobs = _local_and_dask_runs(row_folder, tmp_path, cluster, (0, 6),
                                dict(quality="fast", rows_per_block=12, frame_fit="band"))
    for job in jobs.values():
        used = job.details["bands_per_scales"]
        assert sum(used.values()) == 4 and max(int(k[2:]) for k in used) < job.plan.scales, used


def test_frames_fitted_per_window_on_dask_workers_match_the_local_run(tmp_path, cluster):
    positions = np.arange(5) / 2
    deep = make_scene(height=12, width=64, disparities=(0.0, 2.0, 4.0), seed=4).views(positions)
    flat = make_scene(height=12, width=256, disparities=(0.0, 0.3), seed=3).views(positions)
    folder = tmp_path / "row"
    folder.mkdir()
    for k, view in enumerate(np.concatenate([deep, flat], axis=2)[::2]):
        write_image(folder / f"{k:04d}.png", np.rint(view * 255).astype(np.uint8))
    jobs = _local_and_dask_runs(folder, tmp_path, cluster, (0, 4),
                                # windows wherever they save a scale and no work (the client decides)
                                dict(quality="fast", rows_per_block=6, frame_fit="window", frame_window=64,
                                     window_max_work=1.0))
    for job in jobs.values():
        # at least one band's windows were fitted apart (a flat window: a smaller frame than the deep one's)
        assert job.details["windowed_bands"] >= 1 and len(job.details["windows_per_scales"]) == 2, job.details


def test_dask_workers_report_the_ensembles_blocks_and_strays(row_folder, tmp_path, cluster):
    """best's two frames on the workers: the manifest counts their blocks as a local run does."""
    jobs = _local_and_dask_runs(row_folder, tmp_path, cluster, (0, 2), dict(quality="best", rows_per_block=12))
    local, dask = (jobs[k].details for k in ("local", "dask"))
    assert local["ensemble_blocks"] == dask["ensemble_blocks"] == 4, dask
    assert local["ensemble_blocks_strayed"] == dask["ensemble_blocks_strayed"]


def test_a_worker_killed_mid_run_is_replaced_and_the_output_is_complete(reference, row_folder, tmp_path, cluster):
    from lfcl.io import output_names
    from lfcl.jobs import run_row

    folder = read_folder(row_folder, load=False)
    out = tmp_path / "out"
    out.mkdir()
    pids = list(cluster.run(os.getpid).values())
    result = {}

    def run():
        result["job"] = run_row(folder.files, out, output_names(folder, 2), 2, disparity=(0, 2), client=cluster,
                                options=dict(quality="fast", rows_per_block=3))

    thread = threading.Thread(target=run)
    thread.start()
    state = out / WORK_DIR / "state.json"
    deadline = time.time() + 120
    while time.time() < deadline:
        try:
            if len(json.loads(state.read_text())["done"]) >= 1:
                break
        except (OSError, ValueError):
            pass
        time.sleep(0.02)
    killed_while_running = thread.is_alive()
    os.kill(pids[0], signal.SIGKILL)
    thread.join(timeout=300)
    assert "job" in result, "the run did not finish after a worker was killed"
    assert killed_while_running
    # the band height differs from the reference run's, so compare with a single-process run of the same bands
    single = tmp_path / "single"
    single.mkdir()
    run_row(folder.files, single, output_names(folder, 2), 2, disparity=(0, 2),
            options=dict(quality="fast", rows_per_block=3))
    assert _images(out) == _images(single) and len(_images(out)) == 9


def test_previews_are_written_and_listed(tmp_path):
    import OpenImageIO as oiio

    scene = make_scene(height=24, width=64, disparities=(0.0, 1.0), seed=2)
    full = tmp_path / "full"
    full.mkdir()
    for k, view in enumerate(scene.views(np.arange(9) / 2)):
        write_image(full / f"{k:04d}.png", np.rint(view * 255).astype(np.uint8))
    out = tmp_path / "out"
    assert main(["reconstruct", str(full), "-o", str(out), "--every", "2", "--preview"] + ARGS) == 0
    manifest = json.loads((out / "manifest.json").read_text())
    assert manifest["preview"] == {"sweep": "preview.gif", "epi": "epi.png", "epi_panels": ["input rows",
                                   "reconstruction"], "epi_image_row": 12}
    gif = oiio.ImageInput.open(str(out / "preview.gif"))
    frames = 0
    while gif.seek_subimage(frames, 0):
        frames += 1
    gif.close()
    assert frames == 9 + 7  # along the row and back
    assert main(["preview", str(out), "--truth", str(full)]) == 0
    assert json.loads((out / "manifest.json").read_text())["preview"]["epi_panels"][-1] == "error x4"
