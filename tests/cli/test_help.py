"""The commands' ``--help``: what the options mean, printed as the user reads it.

The texts are rendered by the real parser (``pistones COMMAND --help``), so the checks see
argparse's own %-formatting: help strings are formatted, descriptions are not.
"""
from __future__ import annotations

import re

import pytest

from pistones.analysis.cli import COMMANDS, main


def _help(cmd: str, capsys) -> str:
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0
    return re.sub(r"\s+", " ", capsys.readouterr().out)        # argparse wraps lines: compare the words


@pytest.mark.parametrize("cmd", COMMANDS)
def test_no_doubled_percent_sign(cmd, capsys):
    """``%%`` in a description (not %-formatted by argparse) would print literally."""
    assert "%%" not in _help(cmd, capsys)


@pytest.mark.parametrize("cmd", COMMANDS)
def test_every_option_has_help(cmd, capsys):
    """No option is listed bare: each ``--option METAVAR`` line in the help carries a text."""
    from pistones.analysis.cli import build_parser

    parser = build_parser()
    sub = next(a for a in parser._actions if a.dest == "command").choices[cmd]
    bare = [a.option_strings[0] for a in sub._actions if a.option_strings and not a.help]
    assert bare == []


def test_reproduce_help_lists_the_stages(capsys):
    from pistones.analysis.cli.reproduce import STAGES

    text = _help("reproduce", capsys)
    assert ", ".join(STAGES) in text


def test_simulate_help_says_nes_options_imply_the_3dof_model(capsys):
    text = _help("simulate", capsys)
    assert text.count("giving it runs the 3-DOF NES model") == 4          # --mass-ratio, --kt, --ct, --absorber
    assert "~1 s per cycle" not in text


def test_friction_basis_help_says_it_needs_results(capsys):
    assert "with --results (only)" in _help("friction", capsys)
