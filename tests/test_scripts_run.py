"""``scripts/run cavis ...`` runs in the caller's folder, and ``cavis --version`` says the version."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import cavis
from cavis.scene import scene_to_toml

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "scripts" / "run"


def test_scripts_run_cavis_reads_and_writes_paths_from_the_callers_folder(tmp_path):
    venv = ROOT / os.environ.get("CAVIS_VENV", ".venv")
    if not venv.is_dir() or not venv.samefile(sys.prefix):  # it would make and fill one first: minutes, 2 GB
        pytest.skip(f"scripts/run uses {venv}, not this interpreter's environment: run the suite with scripts/run test")
    (tmp_path / "here.toml").write_text(scene_to_toml(cavis.default_scene()))
    run = subprocess.run(["bash", str(SCRIPT), "cavis", "simulate", "--scene", "here.toml", "--steps", "1",
                          "--out", "rel.nc"], cwd=tmp_path, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert (tmp_path / "rel.nc").is_file() and not (SCRIPT.parents[1] / "rel.nc").exists()


def test_the_version_is_the_packages():
    run = subprocess.run([sys.executable, "-m", "cavis", "--version"], capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and run.stdout.strip() == f"cavis {cavis.__version__}" and not run.stderr
