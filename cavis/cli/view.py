"""``cavis view RUN --step N --slice y=8 --iso 0.3 --out view.png``: slice, voxel and isosurface views of a run."""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path

from .. import interrupt
from ..analysis._plotter import PICTURE_SUFFIXES
from ..analysis.files import write_vti
from ..analysis.panels import build_view, view
from ..analysis.series import ANIMATION_SUFFIXES, animate, montage, page_paths
from ..analysis.slices import parse_slice
from ..atomic import atomic_set, check_output_file
from ..errors import CavisError
from ..run import open_run, scene_of
from ..run.reader import describe_steps
from ..scene import scene_to_toml
from . import VERBS
from ._options import shown

DESCRIPTION = """\
Slice, voxel and isosurface views of a run, one step or all its saved steps.

  cavis view RUN [--step N | --index I] [--slice AXIS=X | AXIS[I] ...] [--threshold]
             [--iso LEVEL ...] [--exaggeration E] [--vti PATH.vti] --out VIEW.png
      one saved step (default the last): a panel per slice, one of the cld
      voxels (--threshold) and one of density isosurfaces (--iso)
  cavis view RUN --series [--steps A:B] (--slice AXIS=X | --threshold | --iso LEVEL ...)
             [--per-page N] --out MONTAGE.png|ANIMATION.gif|ANIMATION.mp4
      every saved step (from A to B): a montage, one panel per step, on pages
      of at most N panels (MONTAGE-001.png, -002.png, ... when more than one),
      or an animation, one frame per step, of one kind of panel

A slice is --slice z=12.5 (the lattice plane nearest world z 12.5; the title
says which plane and its index) or --slice z[3] (lattice index 3). A side
slice (x or y) gets a panel of its own aspect ratio, so it fills it.
The picture is .png; a one-step view may be .pdf or .svg (PyVista's
save_graphic: texts as vector text, the 3-D content as an embedded image).

RUN is a run file (cavis simulate --out RUN.nc; an old .npz state or series
is converted first, with cavis convert). Spacing, origin, metaball radius,
steps and times come from the scene the run carries.

Panels have world-unit axes over the lattice's bounds and titles with the
step and time; the isosurface panel has a legend of its levels. Without
--slice, --threshold or --iso a middle z slice is shown. Options that the
view cannot use (--exaggeration without a side slice, --fps without an
animation, two kinds of panel in a series, ...) are refused, never ignored.
An isosurface level must be > 0: the density is 0 outside every metaball and
> 0 inside (it is a sum over the metaballs, so overlapping ones exceed 1).
Bad input is reported in one line with exit code 2, before anything is
written. The picture and the --vti files of a view are written together: a
failed or interrupted view leaves all of them as they were.
"""


def _panel_size(text):
    width, sep, height = text.lower().partition("x")
    try:
        return int(width), int(height)
    except ValueError:
        raise CavisError(f"--panel-size must look like 400x300, got {text!r}") from None


def _step_range(text):
    """``A:B`` (either side may be left out) -> (A or None, B or None)."""
    first, sep, last = text.partition(":")
    try:
        if not sep:
            raise ValueError
        return tuple(int(v) if v.strip() else None for v in (first, last))
    except ValueError:
        raise CavisError(f"--steps must look like A:B (saved steps A to B, either may be left out), "
                         f"got {text!r}") from None


def add_parser(sub, words=None):
    p = sub.add_parser(
        "view", help=VERBS["view"],
        description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("run", metavar="RUN", help="run file (.nc) from cavis simulate")
    p.add_argument("--step", type=int, default=None, metavar="N",
                   help="the saved step N to show (default: the last saved step)")
    p.add_argument("--index", type=int, default=None, metavar="I",
                   help="or the I-th saved step (0 the first, -1 the last)")
    p.add_argument("--slice", action="append", default=[], metavar="AXIS=X|AXIS[I]",
                   help="orthogonal slice: z=12.5 the plane nearest world z 12.5, z[3] lattice index 3 "
                        "(repeatable)")
    p.add_argument("--layout", choices=("combined", "variables"), default="combined",
                   help="one panel per slice with the four variables combined, or one per variable "
                        "(default: combined; one step only)")
    p.add_argument("--threshold", action="store_true", help="add a panel of the cld voxels")
    p.add_argument("--iso", action="append", type=float, default=[], metavar="LEVEL",
                   help="density isosurface level (repeatable)")
    p.add_argument("--iso-method", choices=("flying-edges", "marching-cubes"), default=None,
                   help="VTK flying edges (default) or scikit-image marching cubes (with --iso)")
    p.add_argument("--samples-per-cell", type=int, default=None, metavar="N",
                   help="density samples per lattice cell and axis (with --iso; default: 2)")
    p.add_argument("--exaggeration", type=float, default=None, metavar="E",
                   help="vertical exaggeration of the side (x and y) slices: z drawn E times taller, "
                        "the axes still in world units")
    p.add_argument("--radius", type=float, default=None, metavar="D",
                   help="metaball radius D in world units (with --iso; overrides the run's)")
    p.add_argument("--panel-size", default="400x300", metavar="WxH", help="pixels per panel (default: 400x300)")
    p.add_argument("--columns", type=int, default=None, metavar="N", help="panels per row (not in an animation)")
    p.add_argument("--no-legend", action="store_true", help="no legends on the slice and isosurface panels")
    p.add_argument("--series", action="store_true",
                   help="every saved step: a montage (--out .png) or an animation (.gif, .mp4) of one "
                        "--slice, the --threshold voxels or the --iso surfaces")
    p.add_argument("--steps", default=None, metavar="A:B",
                   help="with --series: only the saved steps from A to B (inclusive)")
    p.add_argument("--fps", type=float, default=None, help="frames per second of an animation (default: 4)")
    p.add_argument("--per-page", type=int, default=None, metavar="N",
                   help="most panels on one page of a --series montage (default: 12; 0: all on one page)")
    p.add_argument("--vti", metavar="PATH.vti",
                   help="also save the step's lattice for ParaView, in world coordinates (one step only); "
                        "with --iso the density goes to PATH_density.vti")
    p.add_argument("--out", metavar="FILE",
                   help="picture to write; without it a window opens (needs a display; one step only)")
    p.set_defaults(func=run)


# --------------------------------------------------------------------------
# checks of the options alone (before any file is read)
# --------------------------------------------------------------------------
def _check_options(args):
    """Refuse, in one line, options that the view asked for cannot use."""
    slices = [parse_slice(s) for s in args.slice]
    if args.step is not None and args.index is not None:
        raise CavisError("give --step N or --index I, not both")
    animation = args.out is not None and Path(args.out).suffix.lower() in ANIMATION_SUFFIXES
    for level in args.iso:
        if not (math.isfinite(level) and level > 0):
            raise CavisError(f"--iso {level:g}: a level must be a finite number > 0 (the density is 0 outside "
                             "the metaballs and > 0 inside)")
    if args.radius is not None and not args.radius > 0:
        raise CavisError(f"--radius must be > 0, got {args.radius}")
    if not args.iso:
        for flag, value in (("--iso-method", args.iso_method), ("--samples-per-cell", args.samples_per_cell),
                            ("--radius", args.radius)):
            if value is not None:
                raise CavisError(f"{flag} applies to isosurfaces: give --iso LEVEL too")
    if args.exaggeration is not None and not (math.isfinite(args.exaggeration) and args.exaggeration > 0):
        raise CavisError(f"--exaggeration must be a finite number > 0, got {args.exaggeration:g}")
    if args.exaggeration is not None and not any(spec.axis != "z" for spec in slices):
        raise CavisError(f"--exaggeration {args.exaggeration:g} stretches z in side slices (--slice x=X or "
                         f"y=Y); {'a z slice does not show z' if slices else 'this view has no slice'}")
    if args.series:
        if args.step is not None or args.index is not None:
            which = "--step" if args.step is not None else "--index"
            raise CavisError(f"{which} picks one step, --series shows them all: give one of them "
                             "(--steps A:B picks a range of a series)")
        kinds = [f"--slice {spec}" for spec in slices] + ["--threshold"] * args.threshold
        kinds += ["--iso " + " --iso ".join(f"{v:g}" for v in args.iso)] if args.iso else []
        if len(kinds) > 1:
            raise CavisError(f"--series shows one panel per step: give one --slice, --threshold or --iso "
                             f"(levels may repeat), not {' and '.join(kinds)}")
        if args.layout != "combined":
            raise CavisError("--layout variables shows four panels of one step; --series shows one panel "
                             "per step: leave --layout out")
        if args.out is None:
            raise CavisError("--series needs --out FILE (.png montage, .gif or .mp4 animation)")
        if args.vti:
            raise CavisError("--vti saves one step: give it without --series (--step N picks the step)")
        if animation and args.columns is not None:
            raise CavisError("--columns lays out a montage; an animation has one panel: leave it out")
    else:
        if args.steps is not None:
            raise CavisError("--steps A:B picks steps of a --series; one step is --step N or --index I")
    if args.fps is not None:
        if not animation or not args.series:
            raise CavisError("--fps applies to an animation: --series --out FILE.gif or FILE.mp4")
        if not args.fps > 0:
            raise CavisError(f"--fps must be > 0, got {args.fps:g}")
    if args.columns is not None and args.columns < 1:
        raise CavisError(f"--columns must be >= 1, got {args.columns}")
    if args.per_page is not None:
        if not args.series or animation:
            raise CavisError("--per-page pages a montage: --series --out FILE.png")
        if args.per_page < 0:
            raise CavisError(f"--per-page must be >= 0 (0: one page), got {args.per_page}")
    return slices


def run(args):
    slices = _check_options(args)
    panel_size = _panel_size(args.panel_size)
    if args.out is None and not os.environ.get("DISPLAY"):
        raise CavisError("no display for a window: give --out FILE")
    if args.out is not None:
        check_output_file(args.out, suffixes=(".png", *ANIMATION_SUFFIXES) if args.series else PICTURE_SUFFIXES,
                          what="--out")
    for path in _vti_paths(args):
        check_output_file(path, suffixes=(".vti",), what="--vti")
    steps = _step_range(args.steps) if args.steps is not None else None
    with open_run(args.run) as opened:
        ds = _with_radius(opened, args.radius)
        if args.series:
            return _run_series(args, _series_part(args, ds, steps), slices, panel_size)
        return _run_one(args, ds, slices, panel_size)


def _with_radius(ds, radius):
    """The run with ``--radius`` as its scene's metaball radius (the views take the radius from the scene)."""
    if radius is None:
        return ds
    out = ds.copy()
    scene = scene_of(ds).replace(**{"metaball.radius": float(radius)})
    out.attrs.update(scene=scene_to_toml(scene), metaball_radius=float(radius))
    return out


def _saved(ds):
    return describe_steps(ds["step"].values)


def _pick(args, ds):
    """The saved step that ``--step`` or ``--index`` names (default the last)."""
    steps = ds["step"].values
    if args.step is not None:
        if args.step not in steps:
            raise CavisError(f"--step {args.step}: that step was not saved (saved: {_saved(ds)})")
        return int(args.step)
    index = -1 if args.index is None else args.index
    if not -len(steps) <= index < len(steps):
        raise CavisError(f"--index {index} is out of range: {len(steps)} steps saved ({_saved(ds)}), "
                         f"give -{len(steps)} to {len(steps) - 1}")
    return int(steps[index])


def _series_part(args, ds, steps):
    """The saved steps of ``--steps A:B`` (all without it)."""
    if steps is None:
        return ds
    first, last = steps
    part = ds.sel(step=slice(first, last))
    if not part.sizes["step"]:
        raise CavisError(f"--steps {args.steps}: no saved step in that range (saved: {_saved(ds)})")
    return part


def _run_one(args, ds, slices, panel_size):
    step = _pick(args, ds)
    if not (slices or args.threshold or args.iso):
        slices = [f"z[{ds.sizes['z'] // 2}]"]
    options = dict(
        slices=slices, layout=args.layout, threshold=args.threshold, iso=args.iso,
        iso_method=(args.iso_method or "flying-edges").replace("-", "_"),
        samples_per_cell=_samples(args), legend=not args.no_legend, panel_size=panel_size,
        columns=args.columns, exaggeration=args.exaggeration or 1.0,
    )
    picked = ds.sel(step=step)
    if args.out is None:
        plotter = build_view(picked, off_screen=False, **options)
        if args.vti:
            with atomic_set():
                _save_vti(picked, args)
            _report_vti(args)
        plotter.show()
        return 0

    with atomic_set():  # the picture and the .vti files, or none of them
        # VTK calls back into Python while the view is drawn (PyVista's algorithms): a stop signal raised
        # in there is a VTK error or a crash, so it waits for the drawing (seconds), then abandons the set
        with interrupt.deferred():
            image = view(picked, out=args.out, **options)
        if args.vti:
            _save_vti(picked, args)
    print(f"wrote {shown(args.out)} (step {step}, {image.shape[1]} x {image.shape[0]})")
    _report_vti(args)
    return 0


def _run_series(args, ds, slices, panel_size):
    common = dict(panel_size=panel_size, legend=not args.no_legend, exaggeration=args.exaggeration or 1.0)
    if args.iso:
        common.update(kind="isosurface", levels=args.iso, method=(args.iso_method or "flying-edges").replace("-", "_"),
                      samples_per_cell=_samples(args))
    elif args.threshold:
        common.update(kind="voxels")
    else:
        spec = slices[0] if slices else parse_slice(f"z[{ds.sizes['z'] // 2}]")
        common.update(kind="slice", axis=spec.axis, index=spec.index, position=spec.position)
    n = ds.sizes["step"] if "step" in ds.dims else 1
    if Path(args.out).suffix.lower() in ANIMATION_SUFFIXES:
        frames = animate(ds, args.out, fps=args.fps or 4.0, **common)
        print(f"wrote {shown(args.out)} ({frames} frames)")
    else:
        per_page = 12 if args.per_page is None else args.per_page or None
        pages = montage(ds, out=args.out, columns=args.columns or 4, per_page=per_page, **common)
        names = page_paths(args.out, len(pages))
        where = shown(names[0]) if len(names) == 1 else f"{shown(names[0])} ... {shown(names[-1])}"
        print(f"wrote {where} ({n} panels on {len(pages)} page{'s' * (len(pages) > 1)}, "
              f"{pages[0].shape[1]} x {pages[0].shape[0]})")
    return 0


def _samples(args):
    return 2 if args.samples_per_cell is None else args.samples_per_cell


def _vti_paths(args):
    """The files ``--vti`` writes: the lattice, and with ``--iso`` the density beside it."""
    if not args.vti:
        return []
    path = Path(args.vti)
    return [path] + ([path.with_name(f"{path.stem}_density.vti")] if args.iso else [])


def _save_vti(picked, args):
    """Write the ``--vti`` files of the step ``picked`` (inside an :func:`~cavis.atomic.atomic_set`)."""
    from ..analysis.convert import to_pyvista  # pyvista/VTK: convert imports pyvista (0.2 s), for --vti alone

    paths = _vti_paths(args)
    data = to_pyvista(picked, metaballs=bool(args.iso), samples_per_cell=_samples(args))
    blocks = [data["lattice"], data["density"]] if args.iso else [data]
    for block, path in zip(blocks, paths):
        write_vti(block, path)


def _report_vti(args):
    for path in _vti_paths(args):
        print(f"wrote {shown(path)}")
