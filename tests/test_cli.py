"""The dispatcher: every command module exists, and its one-line help is the one ``clare --help``
shows (cli.SUMMARIES is kept apart only so that ``--help`` imports no command module)."""

from __future__ import annotations

import importlib

import pytest

from clare import cli


@pytest.mark.parametrize("name", sorted(cli.COMMANDS))
def test_summary_is_the_command_modules_help(name):
    module = importlib.import_module(f"clare.commands.{cli.COMMANDS[name]}")
    assert cli.SUMMARIES[name] == module.HELP
    assert callable(module.add_arguments) and callable(module.run)


def test_every_command_has_a_summary():
    assert set(cli.SUMMARIES) == set(cli.COMMANDS)
