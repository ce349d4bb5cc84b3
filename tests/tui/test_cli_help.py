"""The options' help is built from the registries: every population, sensor,
variant and agent is offered without an edit to the command line."""

from __future__ import annotations

import argparse

import pytest

from facevalue.engine.learning.variants import VARIANTS
from facevalue.engine.names import AGENTS
from facevalue.engine.sensor.sensors import SENSORS
from facevalue.engine.world.populations import POPULATIONS
from facevalue.tui.cli import build_parser
from facevalue.tui.console import listed


def option_help(command: str, option: str) -> str:
    (commands,) = [a.choices for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    (action,) = [a for a in commands[command]._actions if option in a.option_strings]
    return " ".join((action.help % {}).split())  # as argparse shows it: %% is %


@pytest.mark.parametrize("command", ["run", "pilot"])
def test_every_population_and_variant_is_in_the_help_with_its_line(command):
    populations, variants = option_help(command, "--population"), option_help(command, "--variant")
    for name, population in POPULATIONS.items():
        assert f"{name} ({population.help})" in populations
    for name, spec in VARIANTS.items():
        assert f"{name} ({spec.summary})" in variants


def test_all_says_which_populations_it_leaves_out():
    left_out = [name for name, p in POPULATIONS.items() if not p.in_all]
    assert left_out, "the test needs a population that all leaves out"
    assert f"all (every one but {' and '.join(left_out)})" in option_help("pilot", "--population")


def test_run_offers_the_apps_sensors_and_pilot_every_sensor():
    run, pilot = option_help("run", "--sensor"), option_help("pilot", "--sensor")
    for name, sensor in SENSORS.items():
        assert f"{name} ({sensor.help})" in pilot
        assert (f"{name} ({sensor.help})" in run) == sensor.in_app


def test_every_agent_and_blind_is_in_runs_help():
    help = option_help("run", "--agent")
    for name, kind in AGENTS.items():
        assert f"{name} ({kind.help})" in help
    assert ", or blind (" in help


def test_a_percent_sign_in_a_registry_line_cannot_break_help():
    text = listed({"a": "50% slower", "b": "as is"}, about=str)
    assert text % {} == "a (50% slower) or b (as is)"
    assert listed({"x": "y"}, about=str) == "x (y)"


def test_options_made_from_a_configs_fields_take_their_default_and_comment():
    from facevalue.engine.experiments.pilot import PilotConfig
    from facevalue.engine.run.live_config import RunConfig
    from facevalue.tui.commands import pilot, run

    assert option_help("pilot", "--max-steps") == "steps after which an episode is cut off, counted as truncated " \
                                                  f"(default {PilotConfig.max_steps})"
    assert option_help("run", "--step-seconds").endswith(f"(default {RunConfig.step_seconds})")
    args = build_parser().parse_args(["pilot", "infinite"])
    assert PilotConfig("infinite", **{name: getattr(args, name) for name in pilot.OPTIONS}) == PilotConfig("infinite")
    args = build_parser().parse_args(["run"])
    assert RunConfig(**{name: getattr(args, name) for name in run.OPTIONS}) == RunConfig()
    for command, options in (("pilot", pilot.OPTIONS), ("run", run.OPTIONS)):
        for name in options:  # every one says what it is, not only its default
            assert not option_help(command, f"--{name.replace('_', '-')}").startswith("(default"), name


def test_field_help_reads_each_fields_comment_as_a_line_of_help():
    from dataclasses import dataclass

    from facevalue.tui.console import field_help

    @dataclass
    class Spec:
        #: How many ``things``, 50% of
        #: them blue.
        count: int = 2
        plain: int = 0

        #: Not a field's.
        def method(self) -> None: ...

    assert field_help(Spec) == {"count": "how many things, 50%% of them blue"}


def after_help(argvs: list[list[str]], shown: str) -> list[str]:
    """``--help`` of each ``argv`` in turn, in one fresh interpreter: whether
    each printed a usage, and the value of ``shown`` (an expression over
    ``sys.modules``) after each."""
    import subprocess
    import sys

    code = ("import contextlib, io, sys\nfrom facevalue.tui.cli import main\n"
            f"for argv in {[[*a, '--help'] for a in argvs]!r}:\n"
            "    out = io.StringIO()\n"
            "    with contextlib.redirect_stdout(out), contextlib.suppress(SystemExit):\n"
            "        main(argv)\n"
            f"    print('usage: facevalue' in out.getvalue(), {shown})\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return result.stdout.splitlines()


HELPS = [[], ["run"], ["pilot"], ["baselines"], ["report"], ["replay"], ["study"], ["study", "run"], ["sessions"], ["sweep"],
         ["landmarks"], ["models"], ["bench"], ["bench", "sensor"]]


def test_no_commands_help_loads_numpy_gymnasium_or_textual():
    """Every command's --help in one interpreter: had one loaded them, they would be there after."""
    shown = after_help(HELPS, "sorted({m.split('.')[0] for m in sys.modules} & {'numpy', 'gymnasium', 'textual'})")
    assert shown == ["True []"] * len(HELPS)


def test_a_command_reads_its_own_module_of_options_alone():
    shown = after_help([[], ["pilot"]], "sorted(m for m in sys.modules if m.startswith('facevalue.tui.commands.'))")
    assert shown == ["True []", "True ['facevalue.tui.commands.pilot']"]


def test_the_top_level_help_lists_every_command_with_the_line_its_module_gives():
    from facevalue.tui.commands import COMMANDS

    for parser in (build_parser([]), build_parser()):  # listed by name alone, and built in full
        (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
        assert [(a.dest, a.help) for a in sub._choices_actions] == [(n, c.help) for n, c in COMMANDS.items()]


def every_parser(parser: argparse.ArgumentParser):
    """``parser`` and every parser under it (``study report``, ``bench sensor``...)."""
    yield parser
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in dict.fromkeys(action.choices.values()):
                yield from every_parser(sub)


def test_no_help_shows_a_doubled_percent_sign():
    """study report --help said "95%% confidence interval": argparse formats an
    option's help with %, but a description only when it names %(prog)."""
    helps = {p.prog: p.format_help() for p in every_parser(build_parser())}
    assert "facevalue study report" in helps
    assert not [prog for prog, text in helps.items() if "%%" in text]
    assert "95% confidence interval" in " ".join(helps["facevalue study report"].split())


def test_the_readmes_command_table_names_every_command_and_subcommand():
    """The README's table of commands left out bench pilot (and study unseal)."""
    from pathlib import Path

    readme = (Path(__file__).parents[2] / "README.md").read_text(encoding="utf-8")
    section = readme.split("\n## Commands\n", 1)[1].split("\n## ", 1)[0]
    # a row's first cell, as `facevalue bench learner\|tracker\|...`
    cells = [row.split(" | ")[0].strip("| `").replace("\\|", "|") for row in section.splitlines()
             if row.startswith("| `facevalue ")]
    named = {}
    for cell in cells:
        words = cell.split()
        named[words[1]] = {alternative.split()[0] for alternative in " ".join(words[2:]).split("|") if alternative}
    (commands,) = [a.choices for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction)]
    for name, parser in commands.items():
        assert name in named, f"facevalue {name} is not in the README's table of commands"
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                assert set(action.choices) <= named[name], (name, set(action.choices) - named[name])
