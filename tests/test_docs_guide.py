"""The user guide's Python blocks run as written, in order, and what they print holds."""

import re
from pathlib import Path

import numpy as np

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "guide"


def _run_page(name, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    namespace = {}
    blocks = re.findall(r"```python\n(.*?)```", (GUIDE / name).read_text(), flags=re.S)
    assert blocks, f"{name} has no Python blocks"
    for block in blocks:
        exec(compile(block, str(GUIDE / name), "exec"), namespace)
    return namespace


def test_the_automaton_page_runs_and_its_claims_hold(tmp_path, monkeypatch):
    ns = _run_page("automaton.md", tmp_path, monkeypatch)
    assert ns["ca"].t == 100 and 0.0 < ns["cover"] < 1.0
    assert ns["p"].shape == (80, 80, 10, 3) and ns["p"][..., 0].max() > 0
    run = ns["run"]
    assert list(run["step"].values) == [0, 10, 20, 30, 40, 50, 60]
    run.close()


def test_the_metaballs_page_runs_and_its_claims_hold(tmp_path, monkeypatch):
    ns = _run_page("metaballs.md", tmp_path, monkeypatch)
    balls = ns["balls"]
    density = balls.density(ns["points"])
    assert density[0] >= balls.q[0] and density[1] == 0.0
    assert ns["image"].dimensions == ns["grid"].shape
    assert ns["surface"].n_points > 0
    mean = 0.5 * (ns["before"].total_mass() + ns["after"].total_mass())
    np.testing.assert_allclose(ns["halfway"].total_mass(), mean, rtol=1e-12)
    assert ns["before"].total_mass() != ns["after"].total_mass()  # the blend is not a trivial one
