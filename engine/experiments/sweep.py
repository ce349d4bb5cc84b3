"""``facevalue sweep``: the face agents' ``--set`` keys chosen by an Optuna
search, scored as the selection rule chooses settings: by the worst population.

A spec (``sweep_spec``: TOML, ``read_spec``) names the pilot each trial runs
(experiment, populations, users, seeds, grips) and the keys searched with
their ranges or choices. A trial runs that pilot once per seed on the sweep's executor,
keeps each ``results.json`` under ``trials/NNNN/seed-S/``, and is scored by
``score``: per population (and grip setting), the face agent's paired
difference from the task agent over every seed's users, relative to the
task agent's mean; the objective is the worst of them in steps, and presses
are held by a constraint (no population worse) or are a second objective.

``score`` is a ``Score`` and ``summarise`` a ``SweepSummary``, frozen and
read by attribute; their ``to_json`` (``json_form.json_ready``) is what the
trials keep in the study and what ``sweep report --json`` prints.

The study is an Optuna RDB storage: ``sweep.sqlite`` in the output folder
by default, any SQLAlchemy URL otherwise, so that sweeps on several machines
can share one study. Trials finished before a sweep was killed stay in it;
run again, the sweep goes on until the spec's number of trials is complete.
"""

from __future__ import annotations

import json
import math
import os
import socket
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

from .json_form import json_ready
from .pilot import plan, run_pilot
from .results import POOLED, PilotResults
from .sweep_spec import Param, SweepSpec

#: What the output folder's ``sweep.json`` holds: the storage and the study.
FORMAT = "facevalue-sweep/1"
#: Seconds between a running trial's heartbeats, and without one before it
#: is failed (a sweep killed with it running): Optuna's RDB heartbeat.
HEARTBEAT_SECONDS = 30
GRACE_SECONDS = 120


# --- the score --------------------------------------------------------------


@dataclass(frozen=True)
class Cell:
    """One population and grip setting: the face agent's paired difference
    from the task agent, relative to the task agent's mean."""

    steps: float
    presses: float


@dataclass(frozen=True)
class Score:
    """A trial's score: each cell (``"POPULATION SETTING"``), and the worst
    of them in steps and in presses (the largest: the face agent's worst showing)."""

    cells: dict[str, Cell]
    worst_steps: float
    worst_steps_at: str
    worst_presses: float
    worst_presses_at: str

    def to_json(self) -> dict:
        return json_ready(self)


def score(results: list[PilotResults]) -> Score:
    """Over the pilots of one trial (one a seed): per population and grip
    setting, the pair's (face − task) paired difference in total steps and
    in presses over every seed's users, relative to the task agent's mean;
    and the worst of each."""
    sums: dict[str, dict[str, float]] = {}
    for r in results:
        a, b = r.pair
        for s in r.settings:
            if s.population == POOLED:
                continue
            cell = sums.setdefault(f"{s.population} {s.name}", dict.fromkeys(("steps", "task_steps", "presses",
                                                                               "task_presses"), 0.0))
            face, task = s.agents[a], s.agents[b]
            cell["steps"] += sum(face.total_steps) - sum(task.total_steps)
            cell["task_steps"] += sum(task.total_steps)
            cell["presses"] += sum(face.presses) - sum(task.presses)
            cell["task_presses"] += sum(task.presses)
    cells = {name: Cell(steps=c["steps"] / c["task_steps"], presses=c["presses"] / max(c["task_presses"], 1.0))
             for name, c in sums.items()}
    worst = max(cells, key=lambda name: cells[name].steps)
    worst_presses = max(cells, key=lambda name: cells[name].presses)
    return Score(cells=cells, worst_steps=cells[worst].steps, worst_steps_at=worst,
                 worst_presses=cells[worst_presses].presses, worst_presses_at=worst_presses)


@dataclass(frozen=True)
class TrialRow:
    """A complete trial as the summary lists it (``worst_*``: NaN and
    ``None`` for a trial that kept no score)."""

    number: int
    values: tuple[float, ...]
    changes: tuple[str, ...]
    #: No population's presses worse than the task agent's.
    feasible: bool
    worst_steps: float
    worst_steps_at: str | None
    worst_presses: float
    worst_presses_at: str | None
    cells: dict[str, Cell]
    folder: str | None
    params: dict


@dataclass(frozen=True)
class HistoryPoint:
    number: int
    #: The first objective: the worst population's relative steps.
    value: float
    feasible: bool


@dataclass(frozen=True)
class SweepSummary:
    """``summarise``: the study's trials by state, the best ones, and each key's importance."""

    format: str
    study: str
    storage: str
    spec: SweepSpec
    #: Trials by state (``complete``, ``running``, ``fail``, ``pruned``, ``waiting``).
    trials: dict[str, int]
    #: The spec's number of trials.
    target: int
    best: tuple[TrialRow, ...]
    #: PED-ANOVA's importance of each key (``None``: not computed, ``importances_note`` says why).
    importances: dict[str, float] | None
    importances_note: str | None
    history: tuple[HistoryPoint, ...]

    def to_json(self) -> dict:
        """What ``sweep report --json`` prints."""
        return json_ready(self)


# --- the sweep --------------------------------------------------------------


class SweepProgress(Protocol):
    """What a front end is told as the sweep goes."""

    def started(self, complete: int, total: int) -> None: ...
    def trial(self, number: int, changes: list[str]) -> None: ...
    def sessions(self, done: int, total: int) -> None: ...
    def finished(self, number: int, values: list[float], feasible: bool, best: TrialRow | None) -> None: ...


def default_storage(out: Path) -> str:
    return f"sqlite:///{(out / 'sweep.sqlite').resolve()}"


def _storage(url: str):
    import warnings

    import optuna
    from sqlalchemy.exc import ArgumentError, DBAPIError

    kwargs = {"connect_args": {"timeout": 60}} if url.startswith("sqlite") else {}  # machines writing at once wait
    import time

    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)  # the heartbeat's: it is what resumes
        for attempt in range(5):
            try:
                return optuna.storages.RDBStorage(url, heartbeat_interval=HEARTBEAT_SECONDS,
                                                  grace_period=GRACE_SECONDS, engine_kwargs=kwargs)
            except DBAPIError as error:
                # two sweeps starting at once on a new storage both make its tables and version row: one of
                # them is told they exist (or the file is locked), and finds them made a moment later
                if attempt == 4:
                    failed = error
                else:
                    time.sleep(0.2 * (attempt + 1))
            except (ImportError, ArgumentError) as error:
                failed = error
                break
        raise ValueError(f"--storage {url}: SQLAlchemy cannot open it ({failed}); expected a URL such as "
                         "sqlite:///PATH or postgresql://USER@HOST/DB") from None


def _quiet_optuna() -> None:
    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)  # the front end says what each trial did
    # on its handler: a logger's own filters do not see what its children (optuna.study._optimize) log
    for handler in optuna.logging.get_logger("optuna").handlers:
        if not any(isinstance(f, _StoppedTrials) for f in handler.filters):
            handler.addFilter(_StoppedTrials())


class _StoppedTrials:
    """Leaves out Optuna's warnings about a trial that Ctrl-C (or a signal
    that ends the command) stopped: "Trial 13 failed with parameters: … because
    of the following error: KeyboardInterrupt()" with its traceback, and
    "Trial 13 failed with value None". The trial is still failed in the
    storage; the command line says it was interrupted, in one line."""

    def __init__(self) -> None:
        self.stopped: set[str] = set()

    def filter(self, record) -> bool:
        words = record.getMessage().split(" ", 2)
        number = words[1] if len(words) > 2 and words[0] == "Trial" and words[2].startswith("failed") else None
        if number is None:
            return True
        if record.exc_info and isinstance(record.exc_info[1], (KeyboardInterrupt, SystemExit)):
            self.stopped.add(number)
            return False
        return number not in self.stopped


def run_sweep(spec: SweepSpec, out: Path | str, executor=None, storage: str | None = None,
              progress: SweepProgress | None = None) -> SweepSummary:
    """Runs trials until the study has ``spec.trials`` complete ones; returns
    ``summarise`` of it. ``out`` gets ``sweep.json`` and ``trials/``."""
    import optuna
    from optuna.study import MaxTrialsCallback
    from optuna.trial import TrialState

    _quiet_optuna()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    url = storage or default_storage(out)
    info = {"format": FORMAT, "storage": url, "study": spec.study, "spec": spec.to_json()}
    two = spec.presses == "objective"
    study = optuna.create_study(study_name=spec.study, storage=_storage(url), load_if_exists=True,
                                directions=["minimize", "minimize"] if two else ["minimize"])
    kept = study.user_attrs.get("spec")
    if kept is None:
        study.set_user_attr("spec", spec.to_json())
    elif {k: v for k, v in kept.items() if k != "trials"} != {k: v for k, v in spec.to_json().items()
                                                              if k != "trials"}:
        raise ValueError(f"the study {spec.study!r} in {url} was started from another spec; expected the same spec "
                         "(only trials may change), or another study name or --out")
    (out / "sweep.json").write_text(json.dumps(info, indent=1) + "\n", encoding="utf-8")
    # each trial's draws are seeded by its number, which the storage hands out once: two sweeps on one
    # study draw different trials (seeded alike at their start, they drew the same ones)
    study.sampler = _SeededByTrial(spec.sampler_seed)

    def complete() -> int:
        return len(study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)))

    if progress:
        progress.started(complete(), spec.trials)

    def objective(trial) -> float | tuple[float, float]:
        trial.set_user_attr("process", f"{socket.gethostname()}:{os.getpid()}")
        # the trials ahead of this one (complete, or running in a live process) may be all the study needs:
        # another sweep on this storage took them, and this one would be a trial too many
        ahead = [t for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE, TrialState.RUNNING))
                 if t.number < trial.number and (t.state == TrialState.COMPLETE or _alive(_claimed(study, t)))]
        if len(ahead) >= spec.trials:
            study.stop()
            raise optuna.TrialPruned(f"the study has its {spec.trials} trials, complete or running")
        changes = [f"{p.key}={Param.text(p.suggest(trial))}" for p in spec.params]
        if progress:
            progress.trial(trial.number, changes)
        folder = out / "trials" / f"{trial.number:04d}"
        configs = [spec.pilot_config(seed, tuple(changes)) for seed in spec.seeds]
        total, done = sum(len(plan(c)) for c in configs), 0
        results = []
        for seed, config in zip(spec.seeds, configs):
            r = run_pilot(config, executor,
                          progress=(lambda n, _, before=done: progress.sessions(before + n, total)) if progress else None)
            done += len(plan(config))
            (folder / f"seed-{seed}").mkdir(parents=True, exist_ok=True)
            (folder / f"seed-{seed}" / "results.json").write_text(json.dumps(r.to_json(), indent=1) + "\n",
                                                                  encoding="utf-8")
            results.append(r)
        s = score(results)
        trial.set_user_attr("changes", changes)
        trial.set_user_attr("score", s.to_json())
        trial.set_user_attr("folder", str(folder))
        trial.set_user_attr("sessions", total)
        trial.set_user_attr("constraint", s.worst_presses)  # feasible: ≤ 0, no population presses more
        if not two:
            trial.set_constraint("presses", s.worst_presses)
        return (s.worst_steps, s.worst_presses) if two else s.worst_steps

    def told(study, trial) -> None:
        if progress and trial.state == TrialState.COMPLETE:
            progress.finished(trial.number, list(trial.values), trial.user_attrs["constraint"] <= 0,
                              (best_trials(study, spec) or [None])[0])

    if complete() < spec.trials:
        try:
            study.optimize(objective, callbacks=[MaxTrialsCallback(spec.trials, states=(TrialState.COMPLETE,)), told],
                           gc_after_trial=False)
        except SystemExit:  # a signal that ends the command (SIGTERM, SIGHUP): Optuna leaves its trial running
            me = f"{socket.gethostname()}:{os.getpid()}"
            for trial in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
                if trial.user_attrs.get("process") == me:  # failed, as Ctrl-C's trial is
                    study.tell(trial.number, state=TrialState.FAIL)
            raise
    return summarise(out)


#: Seconds a running trial may go without saying which process runs it (its
#: first act) before it is taken to have been cut off before it could.
UNCLAIMED_SECONDS = 2.0


def _claimed(study, trial):
    """``trial`` as soon as it names its process, or as it is after
    ``UNCLAIMED_SECONDS``: a sweep killed between starting a trial and naming
    its process left one that would otherwise count as running elsewhere, and
    a resumed sweep then ended a trial short."""
    deadline = time.monotonic() + UNCLAIMED_SECONDS
    while "process" not in trial.user_attrs and time.monotonic() < deadline:
        time.sleep(0.05)
        trial = next(t for t in study.get_trials(deepcopy=False) if t.number == trial.number)
    return trial


def _alive(trial) -> bool:
    """Whether a running trial's process is alive: one on this machine that is
    not (killed before it could say so) is not, nor one that never named its
    process; one elsewhere is taken to be."""
    if "process" not in trial.user_attrs:
        return False
    host, _, pid = str(trial.user_attrs["process"]).rpartition(":")
    if host != socket.gethostname() or not pid.isdigit():
        return True
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def _seeded_by_trial_class():
    from optuna.samplers import BaseSampler, TPESampler

    class SeededByTrial(BaseSampler):
        """Multivariate TPE whose draws for a trial are seeded by
        ``seed + trial.number``. The RDB storage gives each trial its number
        once, whichever process asks (Optuna's own coordination of the
        processes sharing a study), so sweeps sharing a storage never draw
        alike, and one sweep draws the same however it was stopped and resumed."""

        def __init__(self, seed: int) -> None:
            self.seed = seed
            self._tpe = TPESampler(seed=seed, multivariate=True)

        def before_trial(self, study, trial) -> None:
            self._tpe = TPESampler(seed=self.seed + trial.number, multivariate=True)
            self._tpe.before_trial(study, trial)

        def infer_relative_search_space(self, study, trial):
            return self._tpe.infer_relative_search_space(study, trial)

        def sample_relative(self, study, trial, search_space):
            return self._tpe.sample_relative(study, trial, search_space)

        def sample_independent(self, study, trial, param_name, param_distribution):
            return self._tpe.sample_independent(study, trial, param_name, param_distribution)

        def after_trial(self, study, trial, state, values) -> None:
            self._tpe.after_trial(study, trial, state, values)

        def reseed_rng(self) -> None:
            self._tpe.reseed_rng()

    return SeededByTrial


def _SeededByTrial(seed: int):  # noqa: N802 - a class, made when optuna is imported
    return _seeded_by_trial_class()(seed)


def _trial_row(trial) -> TrialRow:
    """The trial's row, from what it kept in the study (its score's JSON form)."""
    s = trial.user_attrs.get("score", {})

    def number(key: str) -> float:
        value = s.get(key)
        return math.nan if value is None else value

    return TrialRow(number=trial.number, values=tuple(trial.values), changes=tuple(trial.user_attrs.get("changes", [])),
                    feasible=trial.user_attrs.get("constraint", 1.0) <= 0, worst_steps=number("worst_steps"),
                    worst_steps_at=s.get("worst_steps_at"), worst_presses=number("worst_presses"),
                    worst_presses_at=s.get("worst_presses_at"),
                    cells={name: Cell(**c) for name, c in s.get("cells", {}).items()},
                    folder=trial.user_attrs.get("folder"), params=dict(trial.params))


def best_trials(study, spec: SweepSpec, n: int = 5) -> list[TrialRow]:
    """Constraint: the feasible trials by the worst population's steps, then
    the infeasible ones the same way (when none is feasible, the least bad
    still says something). Two objectives: the Pareto front, by steps."""
    from optuna.trial import TrialState

    two = spec.presses == "objective"
    if two:
        front = study.best_trials
        return [_trial_row(t) for t in sorted(front, key=lambda t: t.values[0])][:n]
    done = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    ranked = sorted(done, key=lambda t: (t.user_attrs.get("constraint", 1.0) > 0, t.values[0]))
    return [_trial_row(t) for t in ranked[:n]]


def load_study(out: Path | str):
    """The study a sweep's output folder (its ``sweep.json``) names, and that file."""
    import optuna

    out = Path(out)
    try:
        info = json.loads((out / "sweep.json").read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ValueError(f"{out}: no sweep.json; expected a folder 'facevalue sweep' wrote (its --out)") from None
    except (OSError, ValueError) as error:
        raise ValueError(f"{out}/sweep.json: not a sweep's ({error})") from None
    if not isinstance(info, dict) or info.get("format") != FORMAT:
        raise ValueError(f"{out}/sweep.json: expected format {FORMAT!r}")
    _quiet_optuna()
    try:
        study = optuna.load_study(study_name=info["study"], storage=_storage(info["storage"]))
    except KeyError:
        raise ValueError(f"{out}: no study {info['study']!r} in {info['storage']}") from None
    return study, info


def summarise(out: Path | str) -> SweepSummary:
    """The sweep in ``out``: trials by state, the best ones, and each key's
    importance (Optuna's default evaluator, PED-ANOVA) when there are enough."""
    import warnings

    import optuna
    from optuna.trial import TrialState

    study, info = load_study(out)
    spec = SweepSpec.from_json(info["spec"], f"{out}/sweep.json: spec")
    trials = study.get_trials(deepcopy=False)
    states = {state.name.lower(): sum(t.state == state for t in trials) for state in TrialState}
    importances, why = None, None
    complete = [t for t in trials if t.state == TrialState.COMPLETE]
    if len(complete) >= 4:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", UserWarning)  # that it ranks low values, which are the good ones
                importances = {k: float(v) for k, v in optuna.importance.get_param_importances(
                    study, target=lambda t: t.values[0]).items()}
        except (ValueError, RuntimeError) as error:
            why = str(error)
    else:
        why = f"{len(complete)} complete trials; importances need at least 4"
    return SweepSummary(format=FORMAT, study=info["study"], storage=info["storage"], spec=spec, trials=states,
                        target=spec.trials, best=tuple(best_trials(study, spec)), importances=importances,
                        importances_note=why,
                        history=tuple(HistoryPoint(t.number, t.values[0], t.user_attrs.get("constraint", 1.0) <= 0)
                                      for t in complete))


def write_history(summary: SweepSummary, path: Path | str) -> Path:
    """A PNG of the worst population's relative steps per trial, with the
    best so far (of the feasible trials, when presses are a constraint)."""
    import matplotlib

    matplotlib.use("Agg", force=True)
    import matplotlib.pyplot as plt
    from matplotlib.ticker import MaxNLocator

    history = sorted(summary.history, key=lambda h: h.number)
    constraint = summary.spec.presses == "constraint"
    fig, ax = plt.subplots(figsize=(6, 3.6), dpi=110)
    groups = ([("presses no worse anywhere", "o", [h for h in history if h.feasible]),
               ("presses worse somewhere", "x", [h for h in history if not h.feasible])]
              if constraint else [("trial", "o", history)])
    for label, marker, points in groups:
        if points:
            ax.plot([h.number for h in points], [100 * h.value for h in points], marker, linestyle="none",
                    label=label, alpha=0.8)
    def best_so_far(counted) -> list[float]:
        best, line = float("nan"), []
        for h in history:
            if counted(h):
                best = 100 * h.value if best != best else min(best, 100 * h.value)
            line.append(best)
        return line

    numbers = [h.number for h in history]
    if constraint and any(h.feasible for h in history):
        ax.step(numbers, best_so_far(lambda h: h.feasible), where="post", color="black", label="best so far")
    ax.step(numbers, best_so_far(lambda h: True), where="post", color="gray", linestyle=":",
            label="best so far, presses aside" if constraint else "best so far")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.axhline(0, color="gray", linewidth=0.8, linestyle="--")
    ax.set_xlabel("trial")
    ax.set_ylabel("worst population: face − task steps (%)")
    ax.set_title(f"{summary.study}: {len(history)} complete trials", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = Path(path)
    fig.savefig(path)
    plt.close(fig)
    return path

