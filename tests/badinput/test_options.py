"""Every numeric option of every command, with values outside its stated range.

The cases are generated from the commands themselves (click's parameter list) and from
:data:`intelligent_lead.cli.validate.RULES`, so a new option with a known name is covered
without adding a line here.
"""

from __future__ import annotations

import math
from pathlib import Path

import pytest
import typer

from intelligent_lead.cli.validate import RULES, Bound
from tests.badinput.conftest import COMMAND_ARGV, app, command_argv, expect_bad_input


def _bad_values(rule: Bound) -> list[str]:
    values = ["nan", "inf", "-inf", "abc", "1e999"]
    if rule.low is not None:
        values.append(repr(rule.low if rule.low_open else rule.low - 1))
        values.append(repr(-abs(rule.low) - 1e6))
    if rule.high is not None:
        values.append(repr(rule.high * 10 + 1))
    if rule.integer:
        values += ["1.5", "9" * 30]
    out = []
    for v in values:
        try:
            number = float(v)
        except ValueError:
            out.append(v)
            continue
        if (
            rule.integer and (not math.isfinite(number) or number != int(number))
        ) or not rule.holds(number):
            out.append(v)
    return sorted(set(out))


def _cases() -> list[tuple[str, str, str]]:
    group = typer.main.get_command(app())
    cases = []
    for name in COMMAND_ARGV:
        command = group.commands[name]  # type: ignore[attr-defined]
        for param in command.params:
            rule = RULES.get(param.name or "")
            if rule is None or not param.opts:
                continue
            label = max(param.opts, key=len)
            cases += [(name, label, value) for value in _bad_values(rule)]
    return cases


CASES = _cases()


def test_the_corpus_covers_every_command() -> None:
    # kinematics has no option with a range rule; every other command has some
    assert {c[0] for c in CASES} == set(COMMAND_ARGV) - {"kinematics"}
    assert len(CASES) >= 200


@pytest.mark.parametrize(("command", "option", "value"), CASES)
def test_out_of_range_option(command: str, option: str, value: str, tmp_path: Path) -> None:
    argv = command_argv(command, tmp_path)
    line = expect_bad_input([*argv, option, value], names=[option.lstrip("-").split("-")[0]])
    assert "error:" in line
