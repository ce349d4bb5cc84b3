"""How soon this user's face tells the right grip from a wrong one
(``adapt_to_face=wait``, the ``tuned`` agent's).

Learned per user from the agent's own episodes, with no press needed: an
episode is won with the right grip held, so afterwards every grip the agent
tried at the station is labelled (was it the right one?). For each k, a
logistic regression reads that label from the face k steps after the grip
was taken, and a second one, with no face, from nothing (the base rate).
Each episode first scores both on its trials, with what they learned
before it, then they learn from it. The face tells the grip k steps after
a change when its average log-loss there beats the base rate's by a
margin; the agent then waits ``SETTLE`` steps more than the smallest such
k, never longer than the wait it started with. The evidence only shortens
the wait: the face is always used, and a face that has not told the grip
is waited for as before (not waiting for it, once the evidence was in,
lost: docs/results/presses.md), but for one: with ``finger``
(``wait_finger``) it also counts, on each trip away from the station, the
steps to the trip's first press, and a face that tells at no k is not
waited for once this user's presses come on the first step away (a wrong
trip then costs a step out, a step back and a press: less than the wait).

With ``press_limit`` (``wait_presses``), it also counts the presses this
user gives on the tick after a step the agent was made to wait: a user who
presses at an agent dwelling at the station more often than that is not
waited for at all, whatever the face tells. (Using the same evidence to
switch the face off, ``adapt_to_face=trust`` or ``earn``, lost and was
retired: docs/results/retired-options.md.) With ``face_say=told``, the same
scores, on recent episodes, decide whether the face has a say at all
(``say``): none once it has told the grip at no k; with ``regain_margin``
(``say_regain``), a face that has lost its say gets it back only by beating
the base rate by that larger margin, so that a verdict near the margin does
not flip the agent between its two learners from episode to episode.
"""

from __future__ import annotations

import numpy as np


class FaceEvidence:
    #: Steps after a grip change tried: 0 (the face on the first step that shows the grip) to this.
    MAX_WAIT = 5
    #: Episodes scored before the evidence is used (until then: ``prior_wait``).
    MIN_EPISODES = 2
    #: Trials scored, at each k up to the prior wait, before it is used.
    MIN_TRIALS = 40
    #: Steps the agent waits beyond the first at which the face tells the
    #: grip: the face is still moving into its expression there, and a
    #: fuller one is read better (a 4-step wait beat waiting only as long as
    #: the face first tells, on every population but quick).
    SETTLE = 2
    #: Log-loss (nats a trial) by which the face must beat the base rate to
    #: shorten the wait, and (``face_say=told``) to keep its say.
    MARGIN = 0.03
    SAY_MARGIN = 0.01
    #: ``face_say=told`` scores the face on recent episodes: each episode's
    #: losses count this much less after every later one (the face's
    #: regression, with more weights than the base rate's, starts worse).
    SAY_DECAY = 0.7
    #: Step size of the logistic regressions, passes over each episode, and
    #: the pull of the face's weights towards 0 (against fitting noise).
    RATE = 0.1
    PASSES = 5
    SHRINK = 0.05

    #: ``press_rate``'s prior: as if this many waited steps had drawn a tenth as many presses.
    PRIOR_WAITED = 10.0
    PRIOR_PRESSES = 1.0

    #: ``finger``: trips with a press counted before their lags are read, and
    #: the longest lag told apart (longer ones count as this).
    FINGER_TRIPS = 3
    MAX_LAG = 10

    def __init__(self, dims: int, prior_wait: int, press_limit: float = 0.0, regain_margin: float = 0.0,
                 finger: bool = False) -> None:
        #: The wait until there is evidence, and the longest the evidence sets.
        self.prior_wait = prior_wait
        #: No wait for a face that tells at no k once this user's press comes
        #: on the first step away from the station (``wait_finger``).
        self.finger = finger
        #: Trips away from the station by the steps to their first press (1: on the first step away).
        self.finger_lags = np.zeros(self.MAX_LAG + 1, dtype=int)
        #: which step of the trip a press now would be (1 while at the station; 0: no trip, or it had its press)
        self._away = 0
        #: Presses a waited step may draw before waiting ends (0: no limit).
        self.press_limit = press_limit
        #: The margin a face without a say must beat the base rate by to get it back (0: ``SAY_MARGIN``).
        self.regain_margin = regain_margin or self.SAY_MARGIN
        #: The say as the last scored episode left it (``face_say=told``).
        self.said = 1.0
        #: Steps the agent was made to wait, and presses on the tick after one.
        self.waited = 0
        self.waited_presses = 0
        n = self.MAX_WAIT + 1
        self.weights = np.zeros((n, dims + 1))  # face coordinates, then a bias
        self.base = np.zeros(n)  # the bias alone
        #: Summed log-loss of the face's and the base rate's predictions, and the trials scored, per k.
        self.loss = np.zeros(n)
        self.base_loss = np.zeros(n)
        self.trials = np.zeros(n, dtype=int)
        #: The same, each episode's counted ``SAY_DECAY`` less after each later one.
        self.recent = np.zeros((3, n))  # face loss, base loss, trials
        self.episodes = 0
        #: ``wait_carry``: the agent has been free to act at every step since a
        #: grip change from this one on (below it, it was always made to wait).
        self.free_from = prior_wait
        self._seen: list[tuple[int, np.ndarray, int]] = []  # (k, face, grip) this episode
        #: (say, the wait the scores set): they change only when an episode
        #: is scored, and are read several times a step.
        self._verdict: tuple[float, int] | None = None

    def see(self, face: np.ndarray | None, grip: int, at_station: bool, since_change: int,
            pressed: bool = False) -> None:
        """One step: the face's coordinates (None: no face yet), the agent's
        grip, and whether this tick brought a press."""
        if at_station and since_change <= self.MAX_WAIT and face is not None:
            self._seen.append((since_change, np.append(np.clip(face, -4.0, 4.0), 1.0), grip))
        if at_station:
            self._away = 1
        elif self._away:
            if pressed:
                self.finger_lags[min(self._away, self.MAX_LAG)] += 1
                self._away = 0
            else:
                self._away += 1

    def waited_step(self, pressed: bool) -> None:
        """A step the agent was made to wait, and whether the next tick brought a press."""
        self.waited += 1
        self.waited_presses += pressed

    @property
    def press_rate(self) -> float:
        """Presses this user gives a waited step, by the counts and the prior."""
        return (self.waited_presses + self.PRIOR_PRESSES) / (self.waited + self.PRIOR_WAITED)

    def end_episode(self, right_grip: int | None) -> None:
        """``right_grip``: the grip the episode was won with (None: cut off, no labels)."""
        seen, self._seen = self._seen, []
        self._away = 0
        if right_grip is None:
            return
        self._verdict = None
        self.recent *= self.SAY_DECAY
        for k in range(self.MAX_WAIT + 1):
            rows = [(face, grip == right_grip) for j, face, grip in seen if j == k]
            if not rows:
                continue
            x = np.array([f for f, _ in rows])
            y = np.array([label for _, label in rows], dtype=float)
            w = self.weights[k]
            scored = _log_loss(x @ w, y), _log_loss(np.full(y.size, self.base[k]), y), y.size
            self.loss[k] += scored[0]
            self.base_loss[k] += scored[1]
            self.trials[k] += y.size
            self.recent[:, k] += scored
            for _ in range(self.PASSES):
                w += self.RATE * ((y - _sigmoid(x @ w)) @ x / y.size - self.SHRINK * np.append(w[:-1], 0.0))
                self.base[k] += self.RATE * np.mean(y - _sigmoid(self.base[k]))
        self.episodes += 1
        self.said = self._say()

    def state(self) -> dict[str, np.ndarray]:
        """What it has learned of this user, as arrays (saved with the agent)."""
        return {"weights": self.weights.copy(), "base": self.base.copy(), "loss": self.loss.copy(),
                "base_loss": self.base_loss.copy(), "trials": self.trials.copy(),
                "episodes": np.array(self.episodes),
                "waited": np.array([self.waited, self.waited_presses]),
                "free_from": np.array(self.free_from), "recent": self.recent.copy(),
                "said": np.array(self.said), "finger_lags": self.finger_lags.copy()}

    def set_state(self, state: dict[str, np.ndarray]) -> None:
        """``state()``'s arrays back; a missing or misshapen one raises a
        ``ValueError`` naming it, but for those that files saved before they
        were kept lack: ``waited`` (then none counted yet), ``free_from`` (the
        agent free from the wait it had then: nothing to carry), ``recent``
        (every episode's losses counted in full), ``said`` (the say its
        scores give at ``SAY_MARGIN``) and ``finger_lags`` (no trips counted).
        Others are ignored: ``told``, in files saved while the face could be
        switched off, mattered only then."""
        current = self.state()
        del current["said"]  # optional: checked below
        carried = "free_from" in state
        state = dict(state)
        state.setdefault("waited", np.zeros(2, dtype=int))
        state.setdefault("free_from", np.array(self.prior_wait))
        state.setdefault("finger_lags", np.zeros(self.MAX_LAG + 1, dtype=int))
        said = state.pop("said", None)
        if said is not None and (np.shape(said) != () or float(said) not in (0.0, 1.0)):
            raise ValueError(f"face evidence 'said' is {said!r}, expected 0 or 1")
        if "recent" not in state and {"loss", "base_loss", "trials"} <= state.keys():
            state["recent"] = np.array([state["loss"], state["base_loss"], state["trials"]], dtype=float)
        for key, like in current.items():
            if key not in state or np.shape(state[key]) != like.shape:
                got = "missing" if key not in state else f"of shape {np.shape(state[key])}"
                raise ValueError(f"face evidence {key!r} is {got}, expected shape {like.shape}")
            if not np.isfinite(np.asarray(state[key], dtype=float)).all():
                raise ValueError(f"face evidence {key!r} holds NaN or infinite values")
        if (np.asarray(state["finger_lags"]) < 0).any():
            raise ValueError(f"face evidence 'finger_lags' holds a negative count: {state['finger_lags']!r}")
        self.weights[:], self.base[:] = state["weights"], state["base"]
        self.loss[:], self.base_loss[:], self.trials[:] = state["loss"], state["base_loss"], state["trials"]
        self.episodes = int(state["episodes"])
        self.waited, self.waited_presses = (int(n) for n in state["waited"])
        self.recent[:] = state["recent"]
        self.finger_lags[:] = state["finger_lags"]
        self._seen = []
        self._away = 0
        self._verdict = None
        self.said = float(said) if said is not None else self._say(self.SAY_MARGIN)
        self.free_from = int(state["free_from"]) if carried else self.wait

    @property
    def ready(self) -> bool:
        """Enough trials at every k up to the prior wait (later, with a shorter
        wait, the longer ks would get no more: the evidence must be in first)."""
        enough = self.trials[: min(self.prior_wait, self.MAX_WAIT) + 1].min() >= self.MIN_TRIALS
        return self.episodes >= self.MIN_EPISODES and bool(enough)

    def _tells(self) -> np.ndarray:
        """Per k: does the face tell the grip k steps after a change?"""
        trials = np.maximum(self.trials, 1)
        return (self.trials > 0) & (self.loss / trials < self.base_loss / trials - self.MARGIN)

    @property
    def say(self) -> float:
        """``face_say=told``: 0 once the evidence is in and this user's face
        has told the grip at no k (the agent then acts as the task agent
        would, and does not wait), else 1."""
        return self._judged()[0]

    def _judged(self) -> tuple[float, int]:
        if self._verdict is None:
            self._verdict = (self.said, self._scored_wait())
        return self._verdict

    def _say(self, margin: float | None = None) -> float:
        if not self.ready:
            return 1.0
        if margin is None:  # kept by SAY_MARGIN, regained (after the say was lost) by regain_margin
            margin = self.SAY_MARGIN if self.said else self.regain_margin
        loss, base, trials = self.recent
        told = (trials > 0) & (loss < base - margin * trials)
        return 1.0 if told.any() else 0.0

    @property
    def wait(self) -> int:
        """Steps to wait after a grip change: the prior until there is evidence,
        or while the face has told the grip at no k; then ``SETTLE`` more than
        the first k at which it does, never more than the prior. None for a
        user who presses at waiting."""
        if self.press_limit and self.press_rate > self.press_limit:
            return 0
        return self._judged()[1]

    def _scored_wait(self) -> int:
        if not self.ready:
            return self.prior_wait
        tells = np.flatnonzero(self._tells())
        if not tells.size:
            return 0 if self.finger and self.finger_lag == 1 else self.prior_wait
        # shortened, never lengthened: a faint face that tells a little, late, is not worth the wait
        return min(int(tells[0]) + self.SETTLE, self.prior_wait)

    @property
    def finger_lag(self) -> int | None:
        """The median steps from leaving the station to a trip's first press
        (1: this user presses on the first step away), None before
        ``FINGER_TRIPS`` trips have had one."""
        trips = int(self.finger_lags.sum())
        if trips < self.FINGER_TRIPS:
            return None
        return int(np.searchsorted(np.cumsum(self.finger_lags), (trips + 1) / 2))


def _sigmoid(z):
    return 1.0 / (1.0 + np.exp(-np.clip(z, -30, 30)))


def _log_loss(z: np.ndarray, y: np.ndarray) -> float:
    """Summed log-loss of predictions with log-odds ``z`` for labels ``y``."""
    p = np.clip(_sigmoid(z), 1e-6, 1 - 1e-6)
    return float(-np.sum(y * np.log(p) + (1 - y) * np.log(1 - p)))
