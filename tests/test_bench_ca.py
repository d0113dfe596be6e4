"""``cavis bench ca`` times cavis's own step: it works from a pip install, with no file of the checkout."""

import inspect

from cavis.bench import ca


def test_the_bench_times_the_bit_plane_step_only_and_judges_nothing(capsys):
    from cavis.cli import main

    assert main(["bench", "ca", "--sizes", "16x16x8", "--repeats", "1"]) == 0
    out = capsys.readouterr().out
    assert "bit-plane" in out and "seeding p = 1e-3" in out
    assert not any(word in out for word in ("reference", "target", " met", "missed"))


def test_the_bench_loads_nothing_of_the_checkout_by_path():
    source = inspect.getsource(ca)
    assert "tests" not in source.replace("benchmarks/ca_reference.py", "") and "spec_from_file_location" not in source
