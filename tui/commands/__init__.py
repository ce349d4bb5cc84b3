"""The ``facevalue`` commands, one module each: each ``add(sub)`` adds its
parser(s), whose handlers import what they need only when they run (so
``--help`` loads neither numpy nor the engine's models).

``COMMANDS`` names each command, the module that adds it and its line in
``facevalue --help``: the command line imports only the module of the
command given (the others are listed by name and line), so starting a
command reads one module of options, not all of them.
"""

from __future__ import annotations

from typing import NamedTuple


class Command(NamedTuple):
    #: The module of tui/commands/ whose ``add`` builds its parser.
    module: str
    #: Its line in ``facevalue --help``.
    help: str


#: In the order ``facevalue --help`` lists them.
COMMANDS = {
    "run": Command("run", "a live session in the terminal (simulated user without a camera)"),
    "pilot": Command("pilot", "scripted experiments with simulated users"),
    "report": Command("report", "summarise recorded sessions"),
    "replay": Command("replay", "a recorded session, shown again in the terminal"),
    "export": Command("export", "session records as datasets: typed Parquet or CSV tables"),
    "study": Command("study", "a blind, counterbalanced study with people"),
    "sessions": Command("study", "manage session records"),
    "baselines": Command("baselines", "a leaderboard of agents (SB3's too, with the extra) on the same simulated users"),
    "sweep": Command("sweep", "choose the face agents' settings by an Optuna search"),
    "landmarks": Command("face", "68 face landmarks from an image or video"),
    "models": Command("face", "install or inspect the face-landmark model"),
    "bench": Command("bench", "measure speed (JSON on stdout; sensor: a table, or --json)"),
}
