"""``facevalue baselines``: a leaderboard of agents on the same simulated users."""

from __future__ import annotations

import argparse
import json

from . import COMMANDS
from ..console import (COUNT_RANGES, CommandError, add_executor_options, add_fields, console, field_help, listed,
                       open_executor, variant_help, writable_folder, write_results)

#: ``BaselinesConfig``'s fields that are options of their own.
OPTIONS = ("population", "users", "episodes", "seed", "grips", "variant", "max_steps")


def add(sub: argparse._SubParsersAction) -> None:
    from ...engine.experiments.baselines import AGENT_HELP, INSTALL, BaselinesConfig
    from ...engine.world.populations import ALL, POPULATIONS

    baselines = sub.add_parser(
        "baselines",
        help=COMMANDS["baselines"].help,
        description="A leaderboard on the same users: face-sarsa, task-sarsa and the oracle (a calibration) and, "
        f"with the [baselines] extra ({INSTALL}), MaskablePPO, PPO, DQN and A2C, each with the same simulated "
        "users of each population and the same task seeds as the pilot's infinite experiment (a new object every "
        "episode). Every agent learns online, a fresh one for each user, for as many episodes as the user sits "
        "through; one table per population (steps, presses, truncated episodes, and each agent's paired "
        "two-tailed t-test against face-sarsa over the users) and, with --out, the tables, CSVs, JSON and a PNG "
        "of the learning curves. Without the extra, the SB3 agents are skipped, and the command says so.",
    )
    add_fields(baselines, BaselinesConfig, OPTIONS,
               population=dict(metavar="NAME[,NAME]", help=f"simulated users: {listed(POPULATIONS)}; several "
                               f"separated by commas, or {ALL}: a table each (default default)"),
               variant=dict(help=variant_help(BaselinesConfig.variant)),
               grips=dict(type=int, metavar="N", help=f"grips, {COUNT_RANGES['grips'][0]} to {COUNT_RANGES['grips'][1]} "
                          f"(default {BaselinesConfig.grips})"),
               max_steps=dict(metavar="N"),
               **{name: dict(type=int, metavar="N", help=f"{field_help(BaselinesConfig)[name]}, "
                             f"{COUNT_RANGES[name][0]} to {COUNT_RANGES[name][1]} (default {getattr(BaselinesConfig, name)})")
                  for name in ("users", "episodes")})
    baselines.add_argument("--agents", default="all", metavar="NAME[,NAME]",
                           help=f"the agents (default all; face-sarsa always runs: every row is paired with it): "
                           f"{listed(AGENT_HELP, about=str)}")
    baselines.add_argument("--workers", type=int, default=None, metavar="N",
                           help="processes, 1 to 512 (default: every core; 1: serial)")
    add_executor_options(baselines)
    baselines.add_argument("--out", metavar="DIR", help="write baselines.json, a table (.md) and a CSV per population "
                           "and baselines.png (the learning curves) here")
    baselines.add_argument("--force", action="store_true",
                           help="with --out: replace an earlier leaderboard there (without it, refused)")
    baselines.add_argument("--json", action="store_true", help="print the results as JSON on stdout (and nothing else)")
    baselines.set_defaults(handler=_baselines)


def _baselines(args: argparse.Namespace) -> int:
    from contextlib import ExitStack

    from rich.console import Console

    from ...engine.errors import ConfigError
    from ...engine.experiments.baselines import (INSTALL, BaselinesConfig, parse_agents, run_baselines,
                                                  without_extra, write_outputs)
    from ..pilot_view import progress_bar

    try:
        agents = parse_agents(args.agents)
        config = BaselinesConfig(**{name: getattr(args, name) for name in OPTIONS}, agents=agents)
    except ConfigError as error:  # the engine's field is this command's option
        raise CommandError(error.naming(f"--{error.field.replace('_', '-')}")) from None
    config, skipped = without_extra(config)
    if skipped and args.agents != "all":  # named, not just the default's: refused, not left out
        raise CommandError(f"--agents {args.agents}: {', '.join(skipped)} need{'s' if len(skipped) == 1 else ''} the [baselines] extra "
                           f"(stable-baselines3, sb3-contrib, torch), not installed: {INSTALL}")
    err = Console(stderr=True)
    if skipped:
        err.print(f"skipped {', '.join(skipped)}: the [baselines] extra is not installed ({INSTALL})",
                  highlight=False, markup=False, soft_wrap=True)
    with ExitStack() as held:
        replaced = _hold_out(args, held) if args.out else False  # before the run, not after minutes of it
        with ExitStack() as stack:
            executor = open_executor(args, stack)
            with progress_bar(err, "baselines", enabled=True) as progress:
                results = run_baselines(config, executor, progress=progress, skipped=skipped)
        written = write_results(write_outputs, results, args.out) if args.out else []
    if args.json:
        print(json.dumps(results.to_json()))
        return 0
    out = console()
    print_baselines(out, results)
    sessions = len(results.agents) * results.users * len(results.populations)
    out.print(f"{sessions} sessions in {results.elapsed_seconds:.1f} s on {results.workers} "
              f"worker{'s' if results.workers != 1 else ''} ({results.cpu_seconds:.1f} s of CPU)")
    if written:
        out.print(f"wrote {len(written)} files in {args.out}: baselines.json, baselines.png, "
                  f"a table (.md) and a CSV per population" + (" (replacing the earlier leaderboard: --force)"
                                                               if replaced else ""))
    return 0


def _hold_out(args: argparse.Namespace, held) -> bool:
    """Holds ``--out`` for the run; refused if another process writes there,
    or an earlier leaderboard is there and not ``--force``. Returns whether one is replaced."""
    from ...engine.experiments.outputs import FolderInUse, hold_folder

    out = writable_folder(args.out, "--out")
    try:
        held.enter_context(hold_folder(out, "facevalue baselines"))
    except FolderInUse as error:
        raise CommandError(f"--out {args.out}: {error}") from None
    if not (out / "baselines.json").exists():
        return False
    if not args.force:
        raise CommandError(f"--out {args.out}: holds an earlier leaderboard (baselines.json); expected a new "
                           "folder, or --force to replace it")
    return True


def print_baselines(out, results) -> None:
    """One table per population, fewest steps first."""
    from rich.table import Table

    from ...engine.experiments.baselines import caption, table_rows

    for board in results.boards:
        rows = table_rows(results, board)
        table = Table(title=f"baselines: {board.population}", caption=caption(results, board), title_justify="left",
                      caption_justify="left")
        for i, name in enumerate(rows[0]):
            table.add_column(name, justify="left" if i == 0 else "right")
        for row in rows:
            table.add_row(*row.values())
        out.print(table)
