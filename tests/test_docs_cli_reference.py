"""The command-line page shows, for every verb, exactly what ``cavis VERB --help`` prints."""

import os
import re
import subprocess
import sys

import pytest

from docs_modules import docs_module


@pytest.mark.slow
def test_every_verb_has_its_help_as_the_terminal_prints_it():
    _cli_reference = docs_module("_cli_reference")
    text = _cli_reference.markdown()
    sections = dict(re.findall(r"^#+ `([^`]+)`\n\n```text\n(.*?)\n```", text, flags=re.M | re.S))
    env = dict(os.environ, COLUMNS=str(_cli_reference.COLUMNS))
    top = subprocess.run([sys.executable, "-m", "cavis", "--help"], capture_output=True, text=True, env=env)
    verbs = re.findall(r"^    (\w+)  ", top.stdout, flags=re.M)
    assert {"simulate", "render", "demo", "stats", "bench"} <= set(verbs)
    for command in ["cavis", *(f"cavis {v}" for v in verbs), "cavis bench render"]:
        shown = subprocess.run([sys.executable, "-m", *command.split(), "--help"],
                               capture_output=True, text=True, env=env, check=True).stdout.rstrip()
        assert sections[command] == shown, command
