"""The ``lfcl`` command line: reconstruct, evaluate, devices, cache, demo.

User mistakes (bad folders, files, parameters) end in one ``lfcl: error: ...`` line and
exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from .io import ViewSource

from . import __version__
from .baselines import INTERPOLATIONS
from .disparity import DEFAULT_MATCHER, MATCHERS
from .guide import OUTER_CHOICES, UNSHIFTED_LIMIT, GuideOptions
from .options import (
    FFT_SIZES,
    FRAME_FITS,
    FRAME_WINDOW,
    FRAMES,
    GUIDES,
    INITS,
    METHODS,
    PRECISIONS,
    SCHEDULES,
    SHEARS,
)
from .presets import DEFAULT_QUALITY, QUALITIES
from .solvers import BACKENDS
from .stream import parse_memory

MANIFEST = "manifest.json"


class UserError(Exception):
    """An error caused by the user's input: reported without a traceback."""


def _fail(message: str) -> int:
    print(f"lfcl: error: {message}", file=sys.stderr)
    return 2


def _int_at_least(minimum: int, text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
    if value < minimum:
        raise argparse.ArgumentTypeError(f"must be >= {minimum}, got {value}")
    return value


def _positive_int(text: str) -> int:
    return _int_at_least(1, text)


def _nonnegative_int(text: str) -> int:
    return _int_at_least(0, text)


def _pair(text: str, what: str) -> tuple[int, int]:
    """'4' -> (4, 4); '2x4' -> (2, 4) (vertical x horizontal), each >= 1."""
    parts = text.lower().split("x")
    try:
        values = [int(p) for p in parts]
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected N or NxM for {what}, got {text!r}") from None
    if len(values) == 1:
        values *= 2
    if len(values) != 2 or min(values) < 1:
        raise argparse.ArgumentTypeError(f"expected N or NxM (integers >= 1) for {what}, got {text!r}")
    return values[0], values[1]


def _rates(text: str) -> tuple[int, int]:
    return _pair(text, "--rate")


def _every(text: str) -> tuple[int, int]:
    return _pair(text, "--every")


def _grid(text: str) -> tuple[int, int]:
    return _pair(text, "--grid")


def _positive_float(text: str) -> float:
    value = _finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text!r}")
    return value


def _nonnegative_float(text: str) -> float:
    value = _finite_float(text)
    if value < 0:
        raise argparse.ArgumentTypeError(f"must be >= 0, got {text!r}")
    return value


def _share(text: str) -> float:
    value = _finite_float(text)
    if not 0 <= value <= 1:
        raise argparse.ArgumentTypeError(f"must be between 0 and 1, got {text!r}")
    return value


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not np.isfinite(value):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return value


def _add_solver_options(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("solver")
    g.add_argument("--quality", choices=list(QUALITIES), default=DEFAULT_QUALITY,
                   help="preset, from the measured trade-off (lfcl/presets.py; default balanced)")
    g.add_argument("--guide", choices=list(GUIDES), default=None,
                   help="dibr (default): start from a depth-based render of every view and repair it with the "
                        "sparse prior; none: the published, unguided solve")
    g.add_argument("--method", choices=list(METHODS), default="dore", help="DORE-accelerated (default) or plain IHT")
    g.add_argument("--iterations", type=_positive_int, help="iterations (overrides --quality)")
    g.add_argument("--precision", choices=list(PRECISIONS), default="float32")
    g.add_argument("--luma-only", action="store_true",
                   help="RGB: full iterations on luma only, a fifth on chroma (about half the solver time)")
    g.add_argument("--lenslet", action="store_true",
                   help="views decoded from a lenslet (plenoptic) camera, e.g. a Lytro: put back the fine detail "
                        "that neighbouring views share at the same pixel (README 'Lenslet cameras')")
    g.add_argument("--render-interpolation", choices=("auto",) + INTERPOLATIONS, default="auto",
                   help="the guide's render samples the inputs with Keys cubic, Lanczos-3 or Lanczos-6; auto "
                        "(default): Lanczos-3 unless another renders each inner input from its neighbours "
                        "clearly better (README 'The render's interpolation')")
    g.add_argument("--unshifted", type=_nonnegative_float, default=UNSHIFTED_LIMIT, metavar="PX",
                   help="where the maps' disparity is at most PX px between inputs, the render takes the inputs' "
                        "plain blend where they agree better unshifted than warped (default %(default)s; 0: never; "
                        "README 'The unshifted hypothesis')")
    g.add_argument("--outer-views", choices=OUTER_CHOICES, default="auto",
                   help="the guide's render also mixes in the next input on each side where it sees the same "
                        "surface and agrees; auto (default): where the inputs predict each other better with them "
                        "(README 'The outer views')")
    g.add_argument("--matcher", choices=MATCHERS, default=DEFAULT_MATCHER,
                   help="the guide's per-view disparity maps: two-sided-halfshift (default: both neighbours, the "
                        "sub-pixel fit's bias cancelled by a half-shifted match), two-sided (the maps before "
                        "2026-12-24), two-sided-parabola / -equiangular (one sub-pixel fit alone) or pair (each "
                        "view against its right neighbour; README 'The disparity maps')")
    g.add_argument("--small-change", type=_share, default=0.0, metavar="SHARE",
                   help="keep the render where the solve changes it by less than about SHARE of each EPI's range "
                        "(0.08 lifted HCI Tower 4-D's columns 0.06-0.10 dB and cost Backgammon 0.08-0.19; "
                        "default 0: off; README 'What the guide changes')")
    g.add_argument("--lambda-max", type=_positive_float, help="first threshold level (default: the preset's)")
    g.add_argument("--lambda-min", type=_positive_float, help="last threshold level (default: the preset's)")
    g.add_argument("--schedule", choices=list(SCHEDULES), default="linear")
    g.add_argument("--tolerance", type=_nonnegative_float, default=0.0,
                   help="stop early when the relative change is below this (0: never)")
    g.add_argument("--init", choices=list(INITS), default="interp",
                   help="first estimate of an unguided solve: interpolation along the sheared EPI or Gao's low-pass")
    g.add_argument("--shear", choices=list(SHEARS), default=None,
                   help="pre/post-shear interpolation (default: the preset's, lanczos6)")
    g.add_argument("--frame", choices=list(FRAMES),
                   help="authors: the published construction; tight: lfcl's frame fitted to the range; ensemble: "
                        "the mean of both solves, guided 3:1 for the authors' where the tight one strays from the "
                        "render (default: the preset's; best: ensemble, else authors)")
    g.add_argument("--frame-fit", choices=list(FRAME_FITS), default=None,
                   help="scene: one frame for the whole disparity range; band: each band of rows the smallest "
                        "frame its own disparity maps need (guided solve); window: also each window along x "
                        "of a band where that saves a scale (feathered seams); default: the preset's (band for "
                        "the guided presets, scene for the unguided solve)")
    g.add_argument("--frame-window", type=int, default=FRAME_WINDOW, metavar="PX",
                   help="--frame-fit window: the width of a window's core (px; default %(default)s)")
    g.add_argument("--window-max-work", type=float, metavar="SHARE",
                   help="--frame-fit window: cut a band into windows only where their work is at most this share "
                        "of the band's (default: the preset's; up to 1 is faster on large bands)")
    g.add_argument("--fft-size", choices=list(FFT_SIZES), default="smooth", help="EPI padding: 2^a3^b5^c or 2^a")
    g.add_argument("--scales", type=_positive_int, help="frame scales J (default: the smallest the disparity needs)")
    g.add_argument("--backend", choices=list(BACKENDS),
                   help="solver backend (default: opencl when a device exists)")
    g.add_argument("--device", help="OpenCL device: cpu, gpu, accelerator (gpu:1 = the second GPU), an index pair "
                                    "like 0:1, or part of its name (see 'lfcl devices')")


H5_AXES_HELP = ("an HDF5 light field's axes, one letter each: v (grid rows), u (columns, or a row's views), y, x, "
                "c (default vuyxc for 5 axes; see lfcl.hdf5)")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lfcl", description="Densely sampled light fields from a few views (shearlet EPI inpainting).")
    parser.add_argument("--version", action="version", version=f"lfcl {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    r = sub.add_parser("reconstruct", help="synthesise the views between captured ones")
    r.add_argument("input", help="folder with one row of rectified views (left camera first), or a grid of views "
                                 "(HCI input_CamNNN with parameters.cfg, Stanford out_YY_XX_*, numbered with --grid), "
                                 "or an HDF5 light field FILE.h5[::DATASET]")
    r.add_argument("--h5-axes", help=H5_AXES_HELP)
    r.add_argument("-o", "--output", required=True,
                   help="output folder (created; must be empty or an earlier lfcl output)")
    r.add_argument("--rate", type=_rates, required=True,
                   help="output views per input gap (R - 1 new views per gap); a grid: R both ways or RVxRH")
    r.add_argument("--disparity", nargs=2, type=_finite_float, metavar=("DMIN", "DMAX"),
                   help="disparity range in px between consecutive input views; positive = content moves toward "
                   "smaller x as the view index grows (HCI sign). Estimated when omitted")
    r.add_argument("--disparity-v", nargs=2, type=_finite_float, metavar=("DMIN", "DMAX"),
                   help="a grid's vertical range, px between consecutive input rows; positive = content moves "
                        "toward smaller y as the row index grows (top row first)")
    r.add_argument("--every", type=_every, default=(1, 1),
                   help="use every K-th view (a grid: K both ways or KVxKH) as input; the others are ground truth "
                        "for 'evaluate'")
    r.add_argument("--grid", type=_grid, help="numbered files form a ROWSxCOLS grid, row-major, top row first")
    r.add_argument("--order", choices=["rows", "columns", "mean"], default="rows",
                   help="a grid: rows first then columns (default) or the reverse; mean (of both) is in "
                        "lfcl.reconstruct_grid only")
    r.add_argument("--rows", help="only image rows Y0:Y1 (a band, for quick trials)")
    r.add_argument("--cols", help="only image columns X0:X1 (with --rows: a window, for quick trials on a grid)")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.add_argument("--memory", help="host memory to use, e.g. 2GB (default: a quarter of the free memory, "
                                    "at most 8GB); bands of image rows are sized to it")
    r.add_argument("--band-rows", type=_positive_int, help="image rows per band (default: from --memory)")
    r.add_argument("--resume", action="store_true",
                   help="finish an interrupted run in this output folder (the bands already done are kept)")
    r.add_argument("--preview", action="store_true", help="also write preview.gif (a sweep) and epi.png")
    r.add_argument("--no-rectification-check", dest="check_rectified", action="store_false",
                   help="skip measuring whether neighbouring inputs are rectified (see 'lfcl check')")
    r.add_argument("--workers", type=_positive_int, help="solve bands on N local Dask worker processes")
    r.add_argument("--scheduler", help="solve bands on a running Dask cluster, e.g. tcp://HOST:8786")
    _add_solver_options(r)

    k = sub.add_parser("check", help="measure whether a row or grid of views is rectified (exit status 1 if not), "
                                     "its disparity range and, with --rate, the frame that range needs")
    k.add_argument("input", help="folder of views or HDF5 light field, as for 'reconstruct'")
    k.add_argument("--h5-axes", help=H5_AXES_HELP)
    k.add_argument("--every", type=_every, default=(1, 1), help="check every K-th view (KVxKH for a grid)")
    k.add_argument("--grid", type=_grid, help="numbered files form a ROWSxCOLS grid, row-major, top row first")
    k.add_argument("--pairs", type=_positive_int, default=4, help="neighbouring pairs to check along each line")
    k.add_argument("--rate", type=_positive_int, help="also the frame 'reconstruct --rate R' would use")
    k.add_argument("--json", action="store_true", help="print what was found as one JSON object")

    e = sub.add_parser("evaluate", help="PSNR/SSIM/MAE of a reconstruction against ground-truth views")
    e.add_argument("output", help="folder written by 'lfcl reconstruct'")
    e.add_argument("truth", help="folder of ground-truth views (the full row), or an HDF5 light field")
    e.add_argument("--h5-axes", help="an HDF5 truth's axes (default: the ones the input was read with)")
    e.add_argument("--border", type=_nonnegative_int, default=0, help="crop this many pixels at each image edge")
    e.add_argument("--json", action="store_true", help="print the figures as one JSON object")

    dv = sub.add_parser("devices", help="list OpenCL platforms and devices")
    dv.add_argument("--check", action="store_true",
                    help="build and run a test kernel on each device and say which one lfcl picks by default")

    v = sub.add_parser("preview", help="an animated sweep through an output's views and an EPI picture")
    v.add_argument("output", help="folder written by 'lfcl reconstruct'")
    v.add_argument("--truth", help="the full row of views: adds the truth and the error to the EPI picture")

    c = sub.add_parser("cache", help="show (or --clear) lfcl's disk cache of frames")
    c.add_argument("--clear", action="store_true", help="delete every cached file")

    d = sub.add_parser("demo", help="make a synthetic row of views, reconstruct it, evaluate it")
    d.add_argument("folder", nargs="?", default="lfcl-demo", help="where to write (default ./lfcl-demo)")
    d.add_argument("--rate", type=_positive_int, default=4)
    d.add_argument("--backend", choices=list(BACKENDS))
    d.add_argument("--device")
    return parser


def _one_line_warning(message, category, filename, lineno, line=None) -> str:
    return f"lfcl: warning: {message}\n"


def main(argv: Sequence[str] | None = None) -> int:
    import warnings

    warnings.formatwarning = _one_line_warning  # the command line's warnings read like its other messages
    args = build_parser().parse_args(argv)
    from .epi import DisparityRangeError
    from .io import InputError

    try:
        if args.command == "reconstruct":
            return cmd_reconstruct(args)
        if args.command == "evaluate":
            return cmd_evaluate(args)
        if args.command == "check":
            return cmd_check(args)
        if args.command == "devices":
            return cmd_devices(args)
        if args.command == "cache":
            return cmd_cache(args)
        if args.command == "preview":
            return cmd_preview(args)
        if args.command == "demo":
            return cmd_demo(args)
    except (UserError, InputError, DisparityRangeError) as exc:
        return _fail(str(exc))
    except KeyboardInterrupt:
        print("lfcl: interrupted; no partial image was left under a final name; run the same command with --resume "
              "to finish it", file=sys.stderr)
        return 130
    except ValueError as exc:  # parameter validation in the library
        return _fail(str(exc))
    except OSError as exc:  # a full disk, an unreadable or unwritable file
        return _fail(_os_error_message(exc, args))
    except RuntimeError as exc:
        if "OpenCL" in str(exc) or "device" in str(exc).lower():
            return _fail(str(exc))
        raise
    return 1


def _os_error_message(exc: OSError, args) -> str:
    import errno

    where = exc.filename or getattr(args, "output", "") or ""
    if exc.errno == errno.ENOSPC:
        return (f"{where}: no space left on the device; no partial image was left under a final name. Free some "
                "space and run the same command with --resume (finished bands are kept)")
    if exc.errno in (errno.EACCES, errno.EROFS, errno.EPERM):
        return f"{where}: cannot write here ({exc.strerror}); choose another output folder"
    return f"{where}: {exc.strerror or exc}" if exc.strerror else str(exc)


def _check_output_folder(out: Path, input_dir: Path, resume: bool = False) -> None:
    from .stream import WORK_DIR

    if out.resolve() == input_dir.resolve():
        raise UserError(f"{out}: the output folder is the input folder; choose another -o")
    if out.exists() and not out.is_dir():
        raise UserError(f"{out}: exists and is not a folder")
    if out.is_dir():
        entries = [e for e in out.iterdir() if not e.name.startswith(".")]
        interrupted = (out / WORK_DIR).is_dir()
        if interrupted and not resume and not (out / MANIFEST).is_file():
            raise UserError(f"{out}: holds an interrupted run; add --resume to finish it, or choose another folder")
        if entries and not (out / MANIFEST).is_file() and not interrupted:
            raise UserError(
                f"{out}: the folder holds other files ({len(entries)} entries) and is not an lfcl output;"
                " choose an empty or new folder"
            )


def _parse_rows(text: str | None, height: int, flag: str = "--rows") -> slice:
    if not text:
        return slice(0, height)
    try:
        a, b = text.split(":")
        y0, y1 = int(a or 0), int(b or height)
    except ValueError:
        raise UserError(f"{flag} {text!r}: expected A:B, e.g. 200:216") from None
    if not 0 <= y0 < y1 <= height:
        what = "image rows" if flag == "--rows" else "image columns"
        raise UserError(f"{flag} {text!r}: outside the {what} 0..{height}")
    return slice(y0, y1)


def solver_settings(args) -> dict:
    """The reconstruction options (lfcl.options.Options fields) given on the command line."""
    return dict(quality=args.quality, guide=args.guide, method=args.method, iterations=args.iterations,
                precision=args.precision, lambda_max=args.lambda_max, lambda_min=args.lambda_min,
                schedule=args.schedule, tolerance=args.tolerance, init=args.init, shear=args.shear, frame=args.frame,
                frame_fit=args.frame_fit, frame_window=args.frame_window,
                window_max_work=args.window_max_work, fft_size=args.fft_size, scales=args.scales,
                luma_only=args.luma_only,
                lenslet=args.lenslet, guide_options=GuideOptions(interpolation=args.render_interpolation,
                                                                     unshifted=args.unshifted,
                                                                     outer=args.outer_views,
                                                                     matcher=args.matcher,
                                                                     small_change=args.small_change))


def _frame_line(result, source: str) -> str:
    plan = result.plan
    return (f"disparity {result.disparity[0]:+.2f} .. {result.disparity[1]:+.2f} px between input views ({source}); "
            f"frame J={plan.scales} (K={result.details.get('frame_channels', '-')}, "
            f"{plan.kernel_size}x{plan.kernel_size}), {plan.dense_step} dense rows per gap, "
            f"EPI {plan.epi_height}x{plan.epi_width}; {'guided' if result.details.get('guided') else 'unguided'}, "
            f"{result.options.iterations} {result.options.method.upper()} iterations"
            f"{f' (quality {result.quality})' if result.quality else ''}")


def _write_views(out_dir: Path, items, progress: bool) -> None:
    """Write (name, pixels) pairs, each under a temporary name first (io.write_image)."""
    from tqdm import tqdm

    from .io import write_image

    for name, pixels in tqdm(items, desc="writing", unit="view", file=sys.stderr, disable=not progress, leave=False):
        write_image(out_dir / name, pixels)


def _write_manifest(out_dir: Path, manifest: dict) -> None:
    tmp = out_dir / f".{MANIFEST}.partial"
    tmp.write_text(json.dumps(manifest, indent=2, default=float))
    os.replace(tmp, out_dir / MANIFEST)


def _start_output(out_dir: Path) -> None:
    out_dir.mkdir(parents=True, exist_ok=True)
    stale = out_dir / MANIFEST
    if stale.exists():
        stale.unlink()  # the folder is being rewritten: an old manifest would lie about it


def cmd_reconstruct(args) -> int:
    from .io import grid_shape

    if grid_shape(Path(args.input), args.grid, args.h5_axes) is not None:
        return cmd_reconstruct_grid(args)
    if args.every[0] != args.every[1] or args.rate[0] != args.rate[1]:
        raise UserError(f"{args.input}: a row of views takes one --rate and one --every (RVxRH is for grids)")
    args.every, args.rate = args.every[1], args.rate[1]
    if args.disparity_v is not None:
        raise UserError("--disparity-v is for a grid of views; this folder holds one row")
    return cmd_reconstruct_row(args)


def cmd_reconstruct_row(args) -> int:
    from .io import hci_disparity_range, output_names, read_folder, read_image
    from .jobs import run_row

    in_dir, out_dir = Path(args.input), Path(args.output)
    folder = read_folder(in_dir, every=args.every, load=False, axes=args.h5_axes)
    _check_output_folder(out_dir, in_dir, args.resume)
    first = read_image(folder.files[0])
    rows = _parse_rows(args.rows, first.shape[0])
    cols = _parse_rows(args.cols, first.shape[1], "--cols")
    disparity, source = args.disparity, "given (--disparity)"
    if disparity is None and folder.scheme in ("hci", "numbered"):
        cfg = hci_disparity_range(in_dir)
        if cfg is not None:
            disparity = (cfg[0] * args.every, cfg[1] * args.every)
            source = f"parameters.cfg (disp_min, disp_max) x {args.every}"
    progress = not args.quiet and sys.stderr.isatty()
    rectification = _check_row(folder.files) if args.check_rectified and args.rate > 1 else None
    names = output_names(folder, args.rate)
    out_dir.mkdir(parents=True, exist_ok=True)
    if (out_dir / MANIFEST).exists():
        (out_dir / MANIFEST).unlink()  # the folder is being rewritten: an old manifest would lie about it
    memory = parse_memory(args.memory) if args.memory else None  # None: lfcl.jobs resolves the default
    client = _client(args)
    settings = dict(solver_settings(args), rows_per_block=args.band_rows)
    key = {"input": [str(f.resolve()) for f in folder.files], "rate": args.rate, "window": [rows.start, rows.stop,
           cols.start, cols.stop], "names": names}
    try:
        job = run_row(folder.files, out_dir, names, args.rate, disparity=disparity, disparity_source=source,
                      backend=args.backend, device=args.device, memory=memory, resume=args.resume, progress=progress,
                      client=client, options=settings, key=key, window=(rows, cols))
    finally:
        if client is not None:
            client.close()
    plan = job.plan
    print(f"lfcl: disparity {job.disparity[0]:+.2f} .. {job.disparity[1]:+.2f} px between input views "
          f"({job.disparity_source}); frame J={plan.scales}, {plan.dense_step} dense rows per gap, EPI "
          f"{plan.epi_height}x{plan.epi_width}; {'guided' if job.settings.guided else 'unguided'}, "
          f"{job.settings.iterations} {job.settings.method.upper()} iterations"
          f"{f' (quality {job.quality})' if job.quality else ''}; {job.bands} bands of {job.rows_per_band} rows"
          f"{f', {job.bands_resumed} done before (--resume)' if job.bands_resumed else ''}", file=sys.stderr)
    records = []
    for k, name in enumerate(names):
        captured = k % args.rate == 0
        rec = {"file": name, "position": k / args.rate, "captured": captured}
        if captured:
            rec["source_file"] = folder.files[k // args.rate].name
        records.append(rec)
    manifest = {
        "lfcl_version": __version__,
        "input": str(in_dir.resolve()),
        "h5_axes": _h5_axes(folder),
        "every": args.every,
        "rows": [rows.start, rows.stop],
        "cols": [cols.start, cols.stop],
        "rate": args.rate,
        "views": records,
        "disparity": {"min": job.disparity[0], "max": job.disparity[1], "source": job.disparity_source,
                      "unit": "px between consecutive input views, positive = content moves toward smaller x"},
        "frame": {"scales": plan.scales, "channels": job.details.get("frame_channels"),
                  "kernel_size": plan.kernel_size, "dense_step": plan.dense_step,
                  "epi_size": [plan.epi_height, plan.epi_width]},
        "parameters": dict(job.settings.describe(), quality=job.quality),
        "backend": job.backend,
        "device": job.device,
        "seconds": round(job.seconds, 3),
        "memory": {"budget_bytes": job.memory_budget, "peak_rss_bytes": job.peak_rss,
                   "rows_per_band": job.rows_per_band, "bands": job.bands, "bands_resumed": job.bands_resumed},
        "rectification": rectification,
        "details": job.details,
    }
    _write_manifest(out_dir, manifest)
    if args.preview:
        from .preview import write_previews

        write_previews(out_dir)
    new = sum(not r["captured"] for r in records)
    print(f"lfcl: wrote {len(records)} views ({new} new) to {out_dir} in {job.seconds:.1f} s on {job.device}; "
          f"peak memory {job.peak_rss / 1e6:.0f} MB (budget {job.memory_budget / 1e6:.0f} MB)", file=sys.stderr)
    return 0


def _h5_axes(folder) -> str | None:
    """The axes an HDF5 input was read with (for 'evaluate' against the same file), else None."""
    from .hdf5 import H5View

    first = folder.files[0][0] if isinstance(folder.files[0], list) else folder.files[0]
    return first.axes if isinstance(first, H5View) else None


def _check_row(files, across: str = "vertical") -> dict:
    """The rectification check of one line of input files (:mod:`lfcl.rectification`, on the
    whole images whatever --rows / --cols: it measures the rig), a warning line where they are
    not rectified; what it found, for the manifest."""
    from .rectification import check_files

    found = check_files(files, across=across)
    if found.rectified is False:
        print(f"lfcl: warning: {found.message([f.name for f in files])}", file=sys.stderr)
    return found.describe()


def _line_range(files, across: str) -> tuple[tuple[float, float], int, int]:
    """The estimated disparity range of one line of views (px between neighbours, as
    'reconstruct' estimates it), the views' count and their width along the line."""
    from .disparity import estimate_disparity
    from .stream import BandReader, sample_columns, sample_rows

    sample = (sample_rows if across == "vertical" else sample_columns)(BandReader(files))
    return estimate_disparity(sample), len(files), sample.shape[2]


def cmd_check(args) -> int:
    """Rectification, the disparity range and (with --rate) the frame it needs, per line of views."""
    from .epi import DisparityRangeError, plan_epis
    from .io import grid_shape, hci_disparity_range, read_folder, read_grid
    from .rectification import check_files

    path = Path(args.input)
    if grid_shape(path, args.grid, args.h5_axes) is not None:
        folder = read_grid(path, every=args.every, grid=args.grid, load=False, axes=args.h5_axes)
        r, c = folder.shape
        lines = []
        if c > 1:
            lines.append(("central row", folder.files[r // 2], "vertical", args.every[1]))
        if r > 1:
            lines.append(("central column", [folder.files[i][c // 2] for i in range(r)], "horizontal", args.every[0]))
    else:
        if args.every[0] != args.every[1]:
            raise UserError(f"{path}: a row of views takes one --every (KVxKH is for grids)")
        row = read_folder(path, every=args.every[1], load=False, axes=args.h5_axes)
        lines = [("row", row.files, "vertical", args.every[1])]
    cfg = hci_disparity_range(path) if path.is_dir() else None
    report, ok = {}, True
    for label, files, across, every in lines:
        found = check_files(files, across=across, pairs=args.pairs)
        drange, n, width = _line_range(files, across)
        entry: dict = {"rectification": found.describe(),
                       "disparity": {"estimated": list(drange), "unit": "px between neighbouring views of the line"}}
        if cfg is not None:
            entry["disparity"]["parameters_cfg"] = [cfg[0] * every, cfg[1] * every]
        if args.rate:
            try:
                plan = plan_epis(n, width, args.rate, drange[0], drange[1], shear="lanczos6")
                entry["frame"] = {"rate": args.rate, "scales": plan.scales, "dense_step": plan.dense_step,
                                  "epi_size": [plan.epi_height, plan.epi_width]}
            except DisparityRangeError as exc:
                entry["frame"] = {"rate": args.rate, "error": str(exc)}
        report[label] = entry
        ok = ok and found.rectified is not False
        if not args.json:
            names = [f.name for f in files]
            verdict = {True: "rectified", False: "NOT rectified", None: "not measured (no textured tiles)"}
            print(f"{label} ({n} views): {verdict[found.rectified]} (limit {found.limit:g} px {across}ly at the "
                  "corners)")
            for p in found.pairs:
                print(f"  {names[p.first]} -> {names[p.second]}: up to {p.edge:.2f} px, median {p.median:+.2f} px "
                      f"({p.tiles} tiles)")
            if found.rectified is False:
                print(f"  {found.message(names)}")
            given = f"; parameters.cfg: {cfg[0] * every:+.2f} .. {cfg[1] * every:+.2f}" if cfg is not None else ""
            print(f"  disparity: {drange[0]:+.2f} .. {drange[1]:+.2f} px between neighbouring views (estimated as "
                  f"'reconstruct' does{given})")
            frame = entry.get("frame")
            if frame and "error" in frame:
                print(f"  at --rate {args.rate}: {frame['error']}")
            elif frame:
                print(f"  at --rate {args.rate}: frame J={frame['scales']}, {frame['dense_step']} dense rows per gap, "
                      f"EPI {frame['epi_size'][0]}x{frame['epi_size'][1]}")
    if args.json:
        print(json.dumps(report))
    return 0 if ok else 1


def _client(args):
    """A Dask client for --workers N (a LocalCluster) or --scheduler ADDRESS, else None."""
    if not (args.workers or args.scheduler):
        return None
    try:
        from .distributed import connect, local_cluster
    except ImportError as exc:  # pragma: no cover - depends on the install
        raise UserError(f"--workers / --scheduler need Dask: pip install 'lfcl[dask]' ({exc})") from None
    if args.scheduler:
        return connect(args.scheduler)
    return local_cluster(args.workers, device=args.device)


def cmd_reconstruct_grid(args) -> int:
    from .grid import parse_rates
    from .io import grid_output_names, hci_disparity_range, read_grid, read_image
    from .jobs import run_grid

    in_dir, out_dir = Path(args.input), Path(args.output)
    folder = read_grid(in_dir, every=args.every, grid=args.grid, load=False, axes=args.h5_axes)
    _check_output_folder(out_dir, in_dir, args.resume)
    first = read_image(folder.files[0][0])
    rows = _parse_rows(args.rows, first.shape[0])
    cols = _parse_rows(args.cols, first.shape[1], "--cols")
    ey, ex = args.every
    ry, rx = parse_rates(args.rate)
    r, c = folder.shape
    if (r < 2 and ry > 1) or (c < 2 and rx > 1):
        raise UserError(f"{in_dir}: a {r} x {c} grid (after --every) cannot be interpolated at rate {ry}x{rx}")
    dh, dv = args.disparity, args.disparity_v
    sources = ["given (--disparity)" if dh else "estimated", "given (--disparity-v)" if dv else "estimated"]
    cfg = hci_disparity_range(in_dir) if folder.scheme == "hci" else None
    if cfg is not None:  # HCI: one range both ways, px between neighbouring cameras
        if dh is None:
            dh, sources[0] = (cfg[0] * ex, cfg[1] * ex), f"parameters.cfg x {ex}"
        if dv is None:
            dv, sources[1] = (cfg[0] * ey, cfg[1] * ey), f"parameters.cfg x {ey}"
    if args.order == "mean":
        raise UserError("the streamed grid runs rows first or columns first (--order rows | columns); "
                        "lfcl.reconstruct_grid offers the mean of both in memory")
    progress = not args.quiet and sys.stderr.isatty()
    rectification = {}
    if args.check_rectified:
        central_row, central_column = folder.files[r // 2], [folder.files[i][c // 2] for i in range(r)]
        if rx > 1:
            rectification["rows"] = _check_row(central_row)
        if ry > 1:
            rectification["columns"] = _check_row(central_column, across="horizontal")
    names = grid_output_names(folder, (ry, rx))
    out_dir.mkdir(parents=True, exist_ok=True)
    if (out_dir / MANIFEST).exists():
        (out_dir / MANIFEST).unlink()
    memory = parse_memory(args.memory) if args.memory else None  # None: lfcl.jobs resolves the default
    client = _client(args)
    key = {"input": [str(f.resolve()) for row in folder.files for f in row], "rate": [ry, rx],
           "window": [rows.start, rows.stop, cols.start, cols.stop]}
    try:
        job = run_grid(folder.files, out_dir, names, (ry, rx), disparity=dh, disparity_v=dv, backend=args.backend,
                       device=args.device, memory=memory, resume=args.resume, progress=progress, client=client,
                       options=dict(solver_settings(args), rows_per_block=args.band_rows), key=key,
                       window=(rows, cols), order=args.order)
    finally:
        if client is not None:
            client.close()
    passes = job.rows + job.columns
    first_pass = passes[0]
    dh_used = job.rows[0].disparity if job.rows else (0.0, 0.0)
    dv_used = job.columns[0].disparity if job.columns else (0.0, 0.0)
    print(f"lfcl: grid {r}x{c} -> {len(names)}x{len(names[0])} (rate {ry}x{rx}, {args.order} first); horizontal "
          f"{dh_used[0]:+.2f} .. {dh_used[1]:+.2f} px ({sources[0]}), vertical {dv_used[0]:+.2f} .. "
          f"{dv_used[1]:+.2f} px ({sources[1]}); {len(passes)} passes", file=sys.stderr)
    records = []
    for i in range(len(names)):
        for j in range(len(names[0])):
            captured = i % ry == 0 and j % rx == 0
            rec = {"file": names[i][j], "position": [i / ry, j / rx], "captured": captured}
            if captured:
                rec["source_file"] = folder.files[i // ry][j // rx].name
            records.append(rec)
    manifest = {
        "lfcl_version": __version__,
        "input": str(in_dir.resolve()),
        "h5_axes": _h5_axes(folder),
        "grid": {"input_shape": [r, c], "output_shape": [len(names), len(names[0])],
                 "full_shape": list(folder.full_shape), "order": args.order},
        "every": [ey, ex],
        "rows": [rows.start, rows.stop],
        "cols": [cols.start, cols.stop],
        "rate": [ry, rx],
        "views": records,
        "disparity": {"min": dh_used[0], "max": dh_used[1], "source": sources[0],
                      "unit": "px between consecutive input columns, positive = content moves toward smaller x"},
        "disparity_v": {"min": dv_used[0], "max": dv_used[1], "source": sources[1],
                        "unit": "px between consecutive input rows, positive = content moves toward smaller y"},
        "parameters": dict(first_pass.settings.describe(), quality=first_pass.quality),
        "backend": first_pass.backend,
        "device": first_pass.device,
        "passes": len(passes),
        "seconds": round(job.seconds, 3),
        "memory": {"budget_bytes": job.memory_budget, "peak_rss_bytes": job.peak_rss,
                   "rows_per_band": [p.rows_per_band for p in passes], "bands": sum(p.bands for p in passes),
                   "bands_resumed": sum(p.bands_resumed for p in passes)},
        "rectification": rectification,
    }
    _write_manifest(out_dir, manifest)
    if args.preview:
        from .preview import write_previews

        write_previews(out_dir)
    new = sum(not rec["captured"] for rec in records)
    print(f"lfcl: wrote {len(records)} views ({new} new) to {out_dir} in {job.seconds:.1f} s on "
          f"{first_pass.device}; peak memory {job.peak_rss / 1e6:.0f} MB (budget {job.memory_budget / 1e6:.0f} MB)",
          file=sys.stderr)
    return 0


def evaluate_folder(out_dir: Path, truth_dir: Path, border: int = 0, axes: str | None = None) -> dict:
    """Per-view PSNR/SSIM/MAE of the synthesised views of an lfcl output against the truth."""
    from .io import InputError, read_folder, read_image
    from .metrics import mae, peak_value, psnr, ssim

    mpath = out_dir / MANIFEST
    if not mpath.is_file():
        raise UserError(f"{out_dir}: no {MANIFEST}; give a folder written by 'lfcl reconstruct'")
    try:
        manifest = json.loads(mpath.read_text())
    except json.JSONDecodeError as exc:
        raise UserError(f"{mpath}: not valid JSON ({exc})") from None
    y0, y1 = manifest.get("rows", [0, None])
    x0, x1 = manifest.get("cols", [0, None])
    axes = axes or manifest.get("h5_axes")  # an HDF5 truth read as the HDF5 input was
    is_grid = "grid" in manifest
    by_order = False  # output view k against truth view k (below)
    if is_grid:
        from .io import grid_shape, read_grid

        # numbered files do not say their grid: the output's manifest does
        shape = grid_shape(truth_dir, axes=axes) or tuple(manifest["grid"]["full_shape"])
        grid_truth = read_grid(truth_dir, grid=shape, load=False, axes=axes)
        ey, ex = manifest.get("every", [1, 1])
    else:
        truth = read_folder(truth_dir, load=False, axes=axes)
        every = int(manifest.get("every", 1))
        # inputs given as their own folder (no --every): a truth folder with one view per output
        # view is the dense row itself, matched in order
        by_order = every == 1 and len(truth.files) == len(manifest["views"])

    def truth_file(position) -> ViewSource | None:
        """The ground-truth view at an output position (input-view units), if there is one."""
        if is_grid:
            iy, ix = position[0] * ey, position[1] * ex
            if abs(iy - round(iy)) > 1e-9 or abs(ix - round(ix)) > 1e-9:
                return None
            iy, ix = int(round(iy)), int(round(ix))
            rows_, cols_ = grid_truth.shape
            if iy >= rows_ or ix >= cols_:
                raise UserError(f"{truth_dir}: a {rows_} x {cols_} grid, the output needs view ({iy}, {ix})")
            return grid_truth.files[iy][ix]
        index = position * every
        if abs(index - round(index)) > 1e-9:
            return None
        index = int(round(index))
        if index >= len(truth.files):
            raise UserError(f"{truth_dir}: has {len(truth.files)} views, the output needs view {index}")
        return truth.files[index]

    views = []
    for k, rec in enumerate(manifest["views"]):
        if rec["captured"]:
            continue
        gt_file = truth.files[k] if by_order else truth_file(rec["position"])
        if gt_file is None:
            continue  # no ground truth at this position
        est = read_image(out_dir / rec["file"])
        gt = read_image(gt_file)[y0:y1, x0:x1]
        if est.shape != gt.shape:
            raise InputError(f"{rec['file']}: size {est.shape} differs from ground truth {gt_file.name} {gt.shape}")
        peak = peak_value(gt.dtype)
        views.append({"file": rec["file"], "truth": gt_file.name, "position": rec["position"],
                      "psnr": psnr(est, gt, peak, border), "ssim": ssim(est, gt, peak, border),
                      "mae": mae(est, gt, border)})
    if not views:
        raise UserError(f"{out_dir}: no synthesised view has ground truth in {truth_dir}; give the full row the inputs "
                        "were taken from ('lfcl reconstruct --every N'), or a folder with one view per output view")
    p = [v["psnr"] for v in views]
    if is_grid:
        _psnr_map(out_dir / "psnr_map.png", manifest, views)
    return {"views": views, "psnr_mean": float(np.mean(p)), "psnr_min": float(np.min(p)),
            "ssim_mean": float(np.mean([v["ssim"] for v in views])),
            "mae_mean": float(np.mean([v["mae"] for v in views])),
            "peak": peak, "channels": "all colour channels", "border": border}


def _psnr_map(path: Path, manifest: dict, views: list[dict]) -> None:
    """The grid's PSNR as a picture: a cell per output view, dark (the worst) to bright (the
    best) in a blue-yellow ramp, captured views grey, views without ground truth black."""
    from .io import write_image

    rows, cols = manifest["grid"]["output_shape"]
    ry, rx = manifest["rate"]
    cell = 24
    image = np.zeros((rows * cell, cols * cell, 3), np.uint8)
    scores = {(round(v["position"][0] * ry), round(v["position"][1] * rx)): v["psnr"] for v in views}
    lo, hi = min(scores.values()), max(scores.values())
    for i in range(rows):
        for j in range(cols):
            if i % ry == 0 and j % rx == 0:
                colour = np.array([128, 128, 128])
            elif (i, j) in scores:
                t = (scores[(i, j)] - lo) / (hi - lo) if hi > lo else 1.0
                colour = np.array([255 * t, 64 + 191 * t, 255 * (1 - t)])
            else:
                continue
            image[i * cell + 1 : (i + 1) * cell - 1, j * cell + 1 : (j + 1) * cell - 1] = colour.astype(np.uint8)
    write_image(path, image)


def cmd_evaluate(args) -> int:
    report = evaluate_folder(Path(args.output), Path(args.truth), args.border, args.h5_axes)
    if args.json:
        print(json.dumps(report))
        return 0
    print(f"{'view':<40} {'truth':<40} {'PSNR dB':>8} {'SSIM':>7} {'MAE':>8}")
    for v in report["views"]:
        print(f"{v['file']:<40} {v['truth']:<40} {v['psnr']:8.2f} {v['ssim']:7.4f} {v['mae']:8.3f}")
    print(
        f"PSNR mean {report['psnr_mean']:.2f} dB, min {report['psnr_min']:.2f} dB over {len(report['views'])} views "
        f"(RGB, peak {report['peak']:g}, border {report['border']} px); SSIM mean {report['ssim_mean']:.4f}; "
        f"MAE mean {report['mae_mean']:.3f}"
    )
    return 0


def cmd_devices(args) -> int:
    from .device import NoOpenCLError, get_queue, list_devices

    print(list_devices(check=args.check))
    if args.check:
        try:
            print(f"default: {get_queue().device.name.strip()}")
        except NoOpenCLError as exc:
            print(f"default: none ({exc})")
    return 0


def cmd_preview(args) -> int:
    from .preview import write_previews

    out_dir = Path(args.output)
    if not (out_dir / MANIFEST).is_file():
        raise UserError(f"{out_dir}: no {MANIFEST}; give a folder written by 'lfcl reconstruct'")
    written = write_previews(out_dir, Path(args.truth) if args.truth else None)
    print(f"lfcl: wrote {out_dir / written['sweep']} and {out_dir / written['epi']}", file=sys.stderr)
    return 0


def cmd_cache(args) -> int:
    from .cache import disk_cache

    files = disk_cache.files()
    total = sum(f.stat().st_size for f in files)
    print(f"{disk_cache.root}: {len(files)} files, {total / 1e6:.1f} MB (cap {disk_cache.cap / 1e6:.0f} MB; "
          "LFCL_CACHE_DIR, LFCL_CACHE_MB)")
    for f in reversed(files):  # most recently used first
        print(f"  {f.stat().st_size / 1e6:8.1f} MB  {f.name}")
    if args.clear:
        print(f"cleared {disk_cache.clear() / 1e6:.1f} MB")
    return 0


def cmd_demo(args) -> int:
    from .io import write_image
    from .synthetic import make_scene

    root = Path(args.folder)
    full, out = root / "full", root / "dense"
    if root.is_dir() and any(e.name not in ("full", "dense") for e in root.iterdir()):
        raise UserError(f"{root}: holds other files; give a new folder for the demo")
    full.mkdir(parents=True, exist_ok=True)
    rate = args.rate
    scene = make_scene(height=96, width=192, disparities=(0.0, 2.0, 4.0), seed=1)
    n_inputs = 5
    positions = np.arange((n_inputs - 1) * rate + 1) / rate
    for k, p in enumerate(positions):
        write_image(full / f"{k + 1:04d}.png", np.rint(scene.render(p) * 255).astype(np.uint8))
    print(f"lfcl demo: wrote {len(positions)} synthetic views to {full} "
          "(layers at 0, 2, 4 px between the input views)", file=sys.stderr)
    # the scene's disparity range is known exactly: 0 .. 4 px between input views
    argv = ["reconstruct", str(full), "-o", str(out), "--rate", str(rate), "--every", str(rate),
            "--disparity", "0", "4"]
    if args.backend:
        argv += ["--backend", args.backend]
    if args.device:
        argv += ["--device", args.device]
    start = time.perf_counter()
    status = main(argv)
    if status:
        return status
    report = evaluate_folder(out, full)
    from .baselines import blend
    from .io import read_folder
    from .metrics import psnr

    truth = read_folder(full).loaded()
    blended = blend(truth[::rate], rate)
    left = [k for k in range(len(truth)) if k % rate]
    blend_psnr = float(np.mean([psnr(blended[k], truth[k]) for k in left]))
    print(f"lfcl demo: PSNR mean {report['psnr_mean']:.2f} dB (min {report['psnr_min']:.2f}) over {len(left)} "
          f"synthesised views; linear blending {blend_psnr:.2f} dB; {time.perf_counter() - start:.1f} s")
    print(f"lfcl demo: views in {out}, manifest {out / MANIFEST}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
