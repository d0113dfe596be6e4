"""``cavis view STATE --slice z=5 --iso 0.3 --out view.png``: slice, voxel and isosurface views."""

from __future__ import annotations

import os
from pathlib import Path

from ..atomic import check_output_file
from ..errors import CavisError


def _panel_size(text):
    width, sep, height = text.lower().partition("x")
    try:
        return int(width), int(height)
    except ValueError:
        raise CavisError(f"--panel-size must look like 400x300, got {text!r}") from None


def add_parser(sub):
    """Register ``cavis view``."""
    p = sub.add_parser(
        "view", help="slice, voxel and isosurface views of a saved state",
        description=__doc__.splitlines()[0],
        epilog="Without --slice, --threshold or --iso a middle z slice is shown. Geometry (spacing, "
               "origin) and the metaball radius come from --scene; without it spacing 1, origin 0, "
               "radius 2.",
    )
    p.add_argument("state", metavar="STATE", help=".npz state from cavis simulate (a series with --series)")
    p.add_argument("--slice", action="append", default=[], metavar="AXIS=INDEX",
                   help="orthogonal slice, e.g. z=5 (repeatable)")
    p.add_argument("--layout", choices=("combined", "variables"), default="combined",
                   help="one panel per slice with all states, or one per variable (default: combined)")
    p.add_argument("--threshold", action="store_true", help="add a panel of the cld voxels")
    p.add_argument("--iso", action="append", type=float, default=[], metavar="LEVEL",
                   help="density isosurface level (repeatable)")
    p.add_argument("--iso-method", choices=("flying-edges", "marching-cubes"), default="flying-edges",
                   help="VTK flying edges (default) or scikit-image marching cubes")
    p.add_argument("--samples-per-cell", type=int, default=2, metavar="N",
                   help="density samples per lattice cell and axis (default: 2)")
    p.add_argument("--scene", metavar="SCENE.toml", help="scene giving spacing, origin, radius and boundary")
    p.add_argument("--radius", type=float, default=None, metavar="D",
                   help="metaball radius D in world units (overrides the scene)")
    p.add_argument("--panel-size", default="400x300", metavar="WxH", help="pixels per panel (default: 400x300)")
    p.add_argument("--columns", type=int, default=None, metavar="N", help="panels per row")
    p.add_argument("--no-legend", action="store_true", help="no legends on the slice panels")
    p.add_argument("--series", action="store_true",
                   help="STATE is a series (simulate --save-every): a montage (.png) or an animation "
                        "(.gif, .mp4) of the first --slice (all states combined; with --layout "
                        "variables, cld alone)")
    p.add_argument("--fps", type=float, default=4.0, help="frames per second of an animation (default: 4)")
    p.add_argument("--vti", metavar="PATH.vti",
                   help="also save the lattice for ParaView; with --iso the density goes to PATH_density.vti")
    p.add_argument("--out", metavar="FILE",
                   help="picture to write; without it a window opens (needs a display)")
    p.set_defaults(func=run)


def _geometry(args):
    from ..scene import Metaball, load_scene

    if args.scene:
        scene = load_scene(args.scene)
        spacing, origin, radius = scene.lattice.spacing, scene.lattice.origin, scene.metaball.radius
    else:  # a state file carries no geometry: the plain defaults, not the paper scene's
        spacing, origin, radius = 1.0, (0.0, 0.0, 0.0), Metaball().radius
    if args.radius is not None:
        if not args.radius > 0:
            raise CavisError(f"--radius must be > 0, got {args.radius}")
        radius = args.radius
    return spacing, origin, radius


def run(args):
    """Run ``cavis view``."""
    from ..automaton.io import load_series, load_state

    from ..analysis.series import ANIMATION_SUFFIXES

    spacing, origin, radius = _geometry(args)
    panel_size = _panel_size(args.panel_size)
    if args.out is None and not os.environ.get("DISPLAY"):
        raise CavisError("no display for a window: give --out FILE")
    if args.out is not None:
        check_output_file(args.out, suffixes=(".png", *ANIMATION_SUFFIXES) if args.series else (".png",),
                          what="--out")
    for path in _vti_paths(args):
        check_output_file(path, suffixes=(".vti",), what="--vti")
    if args.series:
        return _run_series(args, load_series(args.state), spacing, origin, panel_size)
    state = load_state(args.state)
    slices = list(args.slice)
    if not (slices or args.threshold or args.iso):
        slices = [f"z={state['cld'].shape[2] // 2}"]
    options = dict(
        slices=slices, layout=args.layout, threshold=args.threshold, iso=args.iso, radius=radius,
        spacing=spacing, origin=origin, iso_method=args.iso_method.replace("-", "_"),
        samples_per_cell=args.samples_per_cell, legend=not args.no_legend, panel_size=panel_size,
        columns=args.columns,
    )
    if args.vti:
        _save_vti(state, args, radius, spacing, origin)
    if args.out is None:
        from ..analysis.panels import build_view

        build_view(state, off_screen=False, **options).show()
        return 0
    from ..analysis.panels import view

    image = view(state, out=args.out, **options)
    print(f"wrote {args.out} ({image.shape[1]} x {image.shape[0]})")
    return 0


def _run_series(args, series, spacing, origin, panel_size):
    from ..analysis.series import ANIMATION_SUFFIXES, animate, montage
    from ..analysis.slices import parse_slice

    steps, states = series
    if not states:
        raise CavisError(f"series {args.state!r} holds no states")
    axis, index = parse_slice(args.slice[0]) if args.slice else ("z", states[0]["cld"].shape[2] // 2)
    variable = "combined" if args.layout == "combined" else "cld"
    common = dict(axis=axis, index=index, variable=variable, panel_size=panel_size, spacing=spacing, origin=origin)
    if args.out is None:
        raise CavisError("--series needs --out FILE (.png montage, .gif or .mp4 animation)")
    if Path(args.out).suffix.lower() in ANIMATION_SUFFIXES:
        n = animate(steps, states, args.out, fps=args.fps, **common)
        print(f"wrote {args.out} ({n} frames)")
    else:
        image = montage(steps, states, out=args.out, columns=args.columns or 4, **common)
        print(f"wrote {args.out} ({len(states)} panels, {image.shape[1]} x {image.shape[0]})")
    return 0


def _vti_paths(args):
    """The files ``--vti`` writes: the lattice, and with ``--iso`` the density beside it."""
    if not args.vti:
        return []
    path = Path(args.vti)
    return [path] + ([path.with_name(f"{path.stem}_density.vti")] if args.iso else [])


def _save_vti(state, args, radius, spacing, origin):
    from ..analysis.convert import density_image, lattice_grid
    from ..analysis.files import write_vti

    paths = _vti_paths(args)
    write_vti(lattice_grid(state, spacing=spacing, origin=origin), paths[0])
    print(f"wrote {paths[0]}")
    if args.iso:
        from ..metaball import MetaballSet

        metaballs = MetaballSet.from_lattice(state["cld"], radius, spacing=spacing, origin=origin)
        write_vti(density_image(metaballs, args.samples_per_cell), paths[1])
        print(f"wrote {paths[1]}")
