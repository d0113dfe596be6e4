"""``benchmarks/goals.py``: this project's goals judged on a ``cavis bench render`` report (results.json)."""

import json

import pytest
from benchmark_scripts import BENCHMARKS, load_script


@pytest.fixture(scope="module")
def goals():
    return load_script("goals", BENCHMARKS)


def report(rows, scenes, scattering="single", scaling=None):
    return {"machine": "made up", "quick": False, "scattering": scattering, "default": "auto",
            "billboards": "vtk exact/-/64/float32", "scenes": scenes, "rows": rows, "scaling": scaling}


def row(scene, config, time_ms, rel_rmse):
    return {"scene": scene, "config": config, "time_ms": time_ms, "rel_rmse": rel_rmse}


def test_one_goal_met_and_one_missed(goals):
    made = report([row("paper", "auto", 50.0, 0.04), row("back-lit", "auto", 120.0, 0.3)],
                  {"paper": {"width": 400, "height": 300, "noise": 0.0},
                   "back-lit": {"width": 400, "height": 300, "noise": 0.0}})
    assert [(scene, met) for scene, _, _, met in goals.verdicts(made)] == [("paper", True), ("back-lit", False)]
    assert goals.lines(made) == ["paper: relative RMSE <= 0.05: 0.04 met",
                                 "back-lit: relative RMSE <= 0.1: 0.3 missed"]


def test_thin_scenes_against_the_billboards_thick_ones_in_ms_at_full_size_only(goals):
    made = report([row("paper", "auto", 60.0, 0.04), row("paper", "vtk exact/-/64/float32", 50.0, 0.04),
                   row("dense", "auto", 1200.0, 0.05), row("solid", "auto", 1200.0, 0.05)],
                  {"paper": {"width": 400, "height": 300}, "dense": {"width": 400, "height": 300},
                   "solid": {"width": 160, "height": 120}},
                  scaling={"fractions": [0.01, 0.1, 0.5], "fraction_ms": {"vtk": [5.0, 20.0, 100.0]}})
    got = {(scene, goal): met for scene, goal, _, met in goals.verdicts(made)}
    assert got == {("paper", "relative RMSE <= 0.05"): True, ("paper", "time <= 1.1x the billboards'"): False,
                   ("dense", "relative RMSE <= 0.1"): True, ("dense", "time <= 1000 ms"): False,
                   ("solid", "relative RMSE <= 0.1"): True,  # the quick size: no time goal
                   ("scaling, vtk", "1 % cloud / 50 % cloud <= 0.1"): True}


def test_multiple_scattering_is_judged_without_the_reference_noise(goals):
    made = report([row("paper", "auto", 30.0, 0.2), row("paper", "auto (single)", 20.0, 0.8)],
                  {"paper": {"width": 400, "height": 300, "noise": 0.16}}, scattering="multiple")
    (_, _, error, met), (_, _, ratio, fast) = goals.verdicts(made)
    assert error == pytest.approx(0.12) and met and ratio == pytest.approx(1.5) and fast


def test_the_script_reads_the_report_folder_and_fails_on_a_missed_goal(goals, tmp_path, capsys):
    made = report([row("paper", "auto", 50.0, 0.04)], {"paper": {"width": 400, "height": 300}})
    (tmp_path / "results.json").write_text(json.dumps(made))
    assert goals.main([str(tmp_path)]) == 0
    assert "paper: relative RMSE <= 0.05: 0.04 met" in capsys.readouterr().out
    made["rows"][0]["rel_rmse"] = 0.06
    (tmp_path / "results.json").write_text(json.dumps(made))
    assert goals.main([str(tmp_path)]) == 1
    assert "0.06 missed" in capsys.readouterr().out


def test_the_automaton_goal_against_the_boolean_reference(tmp_path):
    module = load_script("ca_reference", BENCHMARKS)
    judged = module.verdicts({((256, 256, 64), 5): 20.0, ((256, 256, 64), 0): 3.0, ((80, 80, 10), 5): 1.0})
    assert judged == [((256, 256, 64), 5, 20.0, 15.0, True)]
    assert module.verdicts({((256, 256, 64), 5): 14.0})[0][-1] is False
    # the reference is the checkout's test oracle, stepped from the bench's own states
    reference = module.load_reference()
    assert module.reference_updates_per_second(reference, (8, 8, 4), 5, 1) > 0
