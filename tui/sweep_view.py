"""Terminal output of ``facevalue sweep``: the progress display (trials,
the current trial's sessions, the best so far) and the report's tables,
from a ``SweepSummary`` and its ``TrialRow``s (``engine.experiments.sweep``),
read by attribute. Plain rich, no Textual."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

if TYPE_CHECKING:
    from ..engine.experiments.sweep import SweepSummary, TrialRow


def percent(x: float) -> str:
    """``+12.3%``; ``-`` for NaN (no score)."""
    return "-" if math.isnan(x) else f"{100 * x:+.1f}%"


def trial_line(row: TrialRow) -> str:
    """One trial: its worst population in steps and presses, and its ``--set``s."""
    return (f"#{row.number}: steps {percent(row.worst_steps)} ({row.worst_steps_at}), presses "
            f"{percent(row.worst_presses)} ({row.worst_presses_at}){'' if row.feasible else ' ✗'}  "
            + " ".join(f"--set {c}" for c in row.changes))


class SweepDisplay:
    """A ``SweepProgress``: a bar of trials with the best so far beside it,
    a bar of the current trial's sessions, and a line per finished trial."""

    def __init__(self, console: Console) -> None:
        self.console = console
        self.progress = Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                 TextColumn("{task.fields[unit]}"), TimeElapsedColumn(), TextColumn("{task.fields[best]}"),
                                 console=console)
        self._trials = self.progress.add_task("trials", total=None, unit="complete", best="")
        self._sessions = self.progress.add_task("trial", total=None, unit="sessions", best="", visible=False)
        self._complete = 0

    def __enter__(self) -> SweepDisplay:
        return self  # drawn from started(): once the study is open, so that a bad storage leaves no bar

    def __exit__(self, *exc) -> None:
        self.progress.stop()

    def started(self, complete: int, total: int) -> None:
        self.progress.start()
        self._complete = complete
        self.progress.update(self._trials, completed=complete, total=total)
        if complete:
            self.console.print(f"resuming: {complete} of {total} trials complete in the study")

    def trial(self, number: int, changes: list[str]) -> None:
        self.progress.update(self._sessions, description=f"trial #{number}", completed=0, total=None, visible=True)

    def sessions(self, done: int, total: int) -> None:
        self.progress.update(self._sessions, completed=done, total=total)

    def finished(self, number: int, values: list[float], feasible: bool, best: TrialRow | None) -> None:
        self._complete += 1
        self.progress.update(self._trials, completed=self._complete,
                             best="" if best is None else f"best so far #{best.number}: "
                             f"{percent(best.worst_steps)} steps{'' if best.feasible else ' (presses worse)'}")
        self.progress.update(self._sessions, visible=False)
        self.console.print(f"trial #{number}: worst population {percent(values[0])} steps"
                           + (f", {percent(values[1])} presses" if len(values) > 1 else "")
                           + ("" if feasible else " (presses worse somewhere)"), highlight=False)


def best_table(summary: SweepSummary) -> Table:
    constraint = summary.spec.presses == "constraint"
    table = Table(title=f"{summary.study}: best trials"
                  + (" (presses no worse in any population first)" if constraint else " (Pareto front)"),
                  caption="steps, presses: the face agent's paired difference from the task agent in the worst "
                  "population (and grip setting), relative to the task agent's mean over every seed's users; "
                  "✗: presses worse in some population", header_style="bold")
    for column, justify in (("trial", "right"), ("steps", "right"), ("worst at", "left"), ("presses", "right"),
                            ("worst at", "left"), ("", "left"), ("--set", "left")):
        table.add_column(column, justify=justify)
    for row in summary.best:
        table.add_row(f"#{row.number}", percent(row.worst_steps), row.worst_steps_at or "",
                      percent(row.worst_presses), row.worst_presses_at or "", "" if row.feasible else "✗",
                      " ".join(row.changes))
    return table


def importance_table(summary: SweepSummary) -> Table | str:
    if summary.importances is None:
        return f"importances: not computed ({summary.importances_note})"
    table = Table(title="importances (PED-ANOVA)", caption="of each key to the worst population's steps",
                  header_style="bold")
    table.add_column("key")
    table.add_column("importance", justify="right")
    for key, value in summary.importances.items():
        table.add_row(key, f"{value:.2f}")
    return table
