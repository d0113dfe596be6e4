"""Every kind of user-visible output, made by the code in this checkout, and a digest of each file.

Usage (from the checkout's root; about 4 minutes on 2 cores)::

    python benchmarks/outputs.py --out DIR                  # makes DIR/... and DIR/digests.json
    python benchmarks/outputs.py --compare OLD/digests.json NEW/digests.json

A refactor that must change no output (issue 29's "the same frames, byte for
byte, and the same tables") is checked by making the outputs before and after
it, each into a folder of its own, and comparing the digests: ``--compare``
lists every file that differs, is missing or is new, and exits 1 if any does.

What is made, with ``python -m cavis`` in the folder itself (relative paths,
so the run file's history and the printed lines name no folder): the paper
scene at 160 x 120 and its first three frames, and five variants of it
(multiple scattering, sky light, a thick forward-scattering cloud, the sun
behind the clouds, the filmic tone map with metered exposure), each rendered
by ``auto``, ``vtk``, ``vtk-march``, ``numpy`` and ``numpy-march``; one
ground-truth frame; a 30-step run file and state; ``cavis stats`` (tables and
plots); a ``cavis view`` of slices, voxels and an isosurface; a montage of the
series; and what ``cavis simulate``, ``stats`` and ``check`` print. The digest
is the SHA-256 of each file's bytes; the lock files, which hold a process id,
are left out.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import re
import subprocess
import sys
from pathlib import Path

PAPER = Path(__file__).resolve().parents[1] / "cavis" / "data" / "paper.toml"
#: the scene variants: name -> (table, key, TOML value) laid over the small paper scene
VARIANTS = {
    "base": (),
    "multi": (("optics", "scattering", '"multiple"'),),
    "sky": (("optics", "sky_light", "true"),),
    "thick": (("optics", "kappa", "3.0"), ("optics", "g", "0.8")),
    "backlit": (("sun", "azimuth", "120.0"), ("sun", "elevation", "15.0")),
    "filmic": (("render", "tone_map", '"filmic"'), ("render", "exposure", '"auto"')),
}
RENDERERS = ("auto", "vtk", "vtk-march", "numpy", "numpy-march")
#: files whose contents name a process, not an output
SKIPPED = (".cavis-lock",)


def small_scene(changes):
    """The paper scene's TOML at 160 x 120 with three frames, with ``changes`` laid over it."""
    text = PAPER.read_text(encoding="utf-8")
    text = text.replace("width = 400", "width = 160").replace("height = 300", "height = 120")
    text = text.replace("duration = 15.0", "duration = 0.125")  # 3 frames at 24 fps
    for table, key, value in changes:
        section = re.compile(rf"(\[{re.escape(table)}\][^\[]*?)\n{re.escape(key)} = [^\n]*", re.S)
        if section.search(text):
            text = section.sub(lambda m: f"{m.group(1)}\n{key} = {value}", text, count=1)
        else:
            text = text.replace(f"[{table}]\n", f"[{table}]\n{key} = {value}\n", 1)
    return text


def make(folder):
    """Make every output in ``folder`` (created; it must not exist) and return the digests."""
    folder.mkdir(parents=True)

    def cavis(*args, log=None):
        run = subprocess.run([sys.executable, "-m", "cavis", *args], cwd=folder, capture_output=True, text=True)
        if run.returncode != 0:
            raise SystemExit(f"outputs: cavis {' '.join(args)} failed:\n{run.stderr}")
        if log:
            (folder / log).write_text(run.stdout + run.stderr, encoding="utf-8")

    for name, changes in VARIANTS.items():
        (folder / f"{name}.toml").write_text(small_scene(changes), encoding="utf-8")
        for renderer in RENDERERS:
            print(f"outputs: {name} with {renderer}", flush=True)
            cavis("render", f"{name}.toml", "--out", f"r_{name}_{renderer}", "--renderer", renderer,
                  "--video", "none", "--no-progress")
    cavis("render", "base.toml", "--out", "r_base_groundtruth", "--renderer", "groundtruth", "--frames", "1",
          "--video", "none", "--no-progress")
    cavis("simulate", "--scene", "base.toml", "--steps", "30", "--out", "run.nc", log="simulate.txt")
    cavis("simulate", "--scene", "base.toml", "--steps", "30", "--out", "state.npz")
    cavis("stats", "run.nc", "--out", "stats", "--no-progress", log="stats.txt")
    cavis("view", "run.nc", "--slice", "z[3]", "--threshold", "--iso", "0.5", "--out", "view.png")
    cavis("view", "run.nc", "--series", "--slice", "z[2]", "--out", "montage.png")
    cavis("check", "run.nc", log="check.txt")
    return digests(folder)


def digests(folder):
    """Relative path -> SHA-256 of every file under ``folder`` but the lock files."""
    return {path.relative_to(folder).as_posix(): hashlib.sha256(path.read_bytes()).hexdigest()
            for path in sorted(folder.rglob("*")) if path.is_file() and path.name not in SKIPPED}


def compare(old, new):
    """The lines saying what differs between two digest tables (none: the same outputs)."""
    lines = [f"differs: {k}" for k in sorted(old.keys() & new.keys()) if old[k] != new[k]]
    lines += [f"missing: {k}" for k in sorted(old.keys() - new.keys())]
    lines += [f"new: {k}" for k in sorted(new.keys() - old.keys())]
    return lines


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    group = parser.add_mutually_exclusive_group(required=True)
    group.add_argument("--out", metavar="DIR", help="folder to make (must not exist)")
    group.add_argument("--compare", nargs=2, metavar=("OLD.json", "NEW.json"), help="two digests.json to compare")
    args = parser.parse_args(argv)
    if args.compare:
        old, new = (json.loads(Path(p).read_text(encoding="utf-8")) for p in args.compare)
        lines = compare(old, new)
        print("\n".join(lines) if lines else f"the same {len(old)} outputs, byte for byte")
        return 1 if lines else 0
    folder = Path(args.out)
    if folder.exists():
        parser.error(f"{folder} exists: give a new folder")
    table = make(folder)
    (folder / "digests.json").write_text(json.dumps(table, indent=1) + "\n", encoding="utf-8")
    print(f"outputs: {len(table)} files, digests in {folder / 'digests.json'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
