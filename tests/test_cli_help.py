"""Every ``--help`` text is plain text: no reStructuredText markup from the docstrings it is made of."""

import re

from cavis.cli import build_parser


def _parsers(parser):
    yield parser
    for action in parser._actions:
        if isinstance(getattr(action, "choices", None), dict):
            for sub in action.choices.values():
                yield from _parsers(sub)


def test_help_texts_show_no_markup():
    parsers = list(_parsers(build_parser()))
    assert len(parsers) > 10  # the verbs and the benchmarks
    for parser in parsers:
        text = parser.format_help()
        assert "``" not in text and not re.search(r":\w+:`", text), parser.prog


def test_importing_the_main_module_does_not_run_the_command_line():
    """Tools that import every module (autodoc, test collectors) must not start ``cavis``."""
    import importlib
    import subprocess
    import sys

    importlib.import_module("cavis.__main__")  # would raise SystemExit from argparse
    done = subprocess.run([sys.executable, "-m", "cavis", "--help"], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and "explore" in done.stdout


def _help_of(parser, words):
    for word in words:
        parser = next(a.choices for a in parser._actions if isinstance(getattr(a, "choices", None), dict))[word]
    return parser.format_help()


def test_the_parser_of_the_verb_run_alone_has_every_help_text_of_the_full_parser():
    from cavis.cli import VERBS
    from cavis.cli.bench import BENCHMARKS

    full = build_parser()
    commands = [[]] + [[verb] for verb in VERBS] + [["bench", name] for name in BENCHMARKS]
    for words in commands:
        assert _help_of(build_parser(words), words) == _help_of(full, words), words


def _imported_by(*args):
    """The modules that ``cavis ARGS`` had imported when it exited (a fresh process)."""
    import subprocess
    import sys

    code = ("import atexit, sys\n"
            "atexit.register(lambda: sys.__stderr__.write('MODULES ' + ' '.join(sorted(sys.modules)) + '\\n'))\n"
            "from cavis.cli import main\n"
            f"sys.exit(main({list(args)!r}))")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    line = next(line for line in run.stderr.splitlines() if line.startswith("MODULES "))
    return run, set(line.split()[1:])


def test_the_command_imports_the_module_of_its_verb_and_no_other():
    from cavis.cli import VERBS

    run, modules = _imported_by("--help")
    assert run.returncode == 0 and "simulate" in run.stdout
    assert not {f"cavis.cli.{verb}" for verb in VERBS} & modules
    assert not {"vtk", "matplotlib", "xarray", "scipy", "cavis.render", "cavis.pipeline"} & modules

    run, modules = _imported_by("simulate", "--help")
    assert run.returncode == 0 and "--steps" in run.stdout
    assert {f"cavis.cli.{verb}" for verb in VERBS} & modules == {"cavis.cli.simulate"}
    assert not {"vtk", "matplotlib", "cavis.render", "cavis.pipeline"} & modules

    run, modules = _imported_by("bench", "ca", "--help")
    assert run.returncode == 0 and "--sizes" in run.stdout
    assert {m for m in modules if m.startswith("cavis.bench.") and m != "cavis.bench.machine"} == {"cavis.bench.ca"}
