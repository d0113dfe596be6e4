"""Command lines that argparse rejects follow cavis's one convention: one line, exit code 2, no usage block.

argparse's own way is a usage block on stderr and then the error; every other
bad input of cavis is the single line ``cavis: error: ...``. Each verb is
tried in a subprocess with an unknown option, and the ways an option value is
rejected (``choices``, ``type=int``, ``type=float``, a missing value, a missing
verb) on the verbs that have them.
"""

import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

import pytest

from cavis.cli import VERBS, build_parser

from faults import one_line

#: (arguments, words the error line must contain)
#: what each verb needs before argparse looks at the options it does not know
REQUIRED = {"render": ("s.toml", "--out", "o"), "view": ("r.nc",), "stats": ("--out", "o"), "explore": ("r.nc",),
            "check": ("r.nc",), "convert": ("s.npz", "r.nc")}

REJECTED = [
    *[((verb, *REQUIRED.get(verb, ()), "--no-such-option"),
       ("unrecognized arguments: --no-such-option", f"'cavis {verb} --help'")) for verb in VERBS if verb != "bench"],
    (("render", "--no-such-option"), ("the following arguments are required: SCENE.toml, --out",)),
    (("bench", "ca", "--no-such-option"), ("--no-such-option", "'cavis bench ca --help'")),
    (("bench", "no-such-bench"), ("invalid choice: 'no-such-bench'", "'cavis bench --help'")),
    (("render", "s.toml", "--renderer", "nope"), ("argument --renderer: invalid choice: 'nope'",)),
    (("render", "s.toml", "--frames", "x"), ("argument --frames: invalid int value: 'x'", "'cavis render --help'")),
    (("view", "r.nc", "--iso", "abc"), ("argument --iso: invalid float value: 'abc'",)),
    (("view", "r.nc", "--layout", "sideways"), ("argument --layout: invalid choice: 'sideways'",)),
    (("stats", "--every", "1.5"), ("argument --every: invalid int value: '1.5'", "'cavis stats --help'")),
    (("simulate", "--steps"), ("argument --steps: expected one argument",)),
    ((), ("the following arguments are required: VERB", "'cavis --help'")),
    (("no-such-verb",), ("invalid choice: 'no-such-verb'",)),
    (("--debug",), ("the following arguments are required: VERB",)),
]


def _run(args):
    return subprocess.run([sys.executable, "-m", "cavis", *args], capture_output=True, text=True, timeout=120)


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Every rejected command line, run two at a time (each in a fresh interpreter)."""
    with ThreadPoolExecutor(2) as pool:
        return dict(zip([args for args, _ in REJECTED], pool.map(_run, [args for args, _ in REJECTED])))


@pytest.mark.parametrize("args, words", REJECTED, ids=[" ".join(a) or "(nothing)" for a, _ in REJECTED])
def test_a_rejected_command_line_is_one_line_and_exit_2(runs, args, words, tmp_path):
    run = runs[args]
    one_line(run, 2, *words)
    assert "usage:" not in run.stderr and not run.stdout


def test_every_verb_is_tried():
    tried = {args[0] for args, _ in REJECTED if args and not args[0].startswith("-")}
    assert set(VERBS) <= tried


def test_help_still_prints_the_usage_and_exits_0():
    run = _run(("simulate", "--help"))
    assert run.returncode == 0 and run.stdout.startswith("usage: cavis simulate") and not run.stderr


def test_subparsers_share_the_one_line_convention():
    parser = build_parser()
    subs = [a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction"][0]
    assert {type(p) for p in subs.choices.values()} == {type(parser)}
