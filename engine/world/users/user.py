"""A simulated user: watches the agent, makes faces, sometimes presses.

Each step the user sees what a person at the screen sees (``View``) and,
on the next tick, answers with a 68-point face in image pixels (exactly what
the webcam tracker returns) and whether they pressed the button. Its face
and finger react to what it saw a few steps earlier (its reaction delay),
and a camera's nuisances are on top: head motion, landmark noise, blinks,
idle expressions, and cues that fade as the user habituates.

Nothing here knows which agent is running.
"""

from __future__ import annotations

import zlib
from collections import deque
from dataclasses import dataclass, field

import numpy as np

from engine.world.users.face import ACTION_UNITS, BLINK, head_pose, neutral_face


@dataclass(frozen=True)
class View:
    """What a person watching the screen sees after a step."""

    object: int
    grip: int
    position: int
    #: "grip", "up", "down", or None at the start of an episode.
    last_move: str | None
    #: The grip held before the last action (to see a grip being thrown away).
    previous_grip: int
    locked: bool
    grasped: bool
    grips: int
    track_length: int
    #: "grip" (the grip-selection task) or "count" (Clever Hans: ``grip`` is
    #: the count so far, ``grips`` the largest number the user may think of).
    task: str = "grip"


@dataclass(frozen=True)
class UserConfig:
    """Every knob of a simulated user. Defaults are a clear, cooperative user."""

    # --- the face and its cues --------------------------------------------
    #: Action units (``engine.world.users.face.ACTION_UNITS``) and weights shown when
    #: pleased and when annoyed: the user's own meaning, never the agent's.
    pleased: dict[str, float] = field(default_factory=lambda: {"smile": 1.0})
    annoyed: dict[str, float] = field(default_factory=lambda: {"brow_lower": 1.0, "frown_mouth": 0.5})
    #: Size of a full cue: how far its main point moves, in inter-ocular distances.
    amplitude: float = 0.06
    #: Fraction of the way the face moves to its new expression each step.
    onset: float = 0.7
    #: Steps over which cues fade to ``habituation_floor`` of their size (0: never).
    habituation_steps: float = 0.0
    habituation_floor: float = 0.5
    #: Proportions: how far this user's neutral face is from the template.
    face_variation: float = 0.04

    # --- timing -------------------------------------------------------------
    #: Steps between seeing something and the face showing it (0.3 s a step).
    face_delay: int = 1
    #: Steps between seeing a mistake and pressing.
    press_delay: int = 1

    # --- the camera's nuisances ---------------------------------------------
    face_px: float = 60.0  # inter-ocular distance in pixels (a 640×480 webcam)
    centre: tuple[float, float] = (320.0, 240.0)
    landmark_noise_px: float = 0.0
    head_shift_px: float = 0.0  # per-step random walk, pulled back to centre
    head_scale: float = 0.0  # per-step relative scale jitter
    head_roll: float = 0.0  # per-step roll jitter, radians
    blink_rate: float = 0.0  # per step
    idle_rate: float = 0.0  # per step: start of an expression unrelated to the task
    idle_amplitude: float = 0.6  # relative to ``amplitude``

    # --- the finger ----------------------------------------------------------
    #: Chance of pressing at each step a mistake is in view (1 − a miss).
    press_chance: float = 0.9
    #: Chance of holding back a press already decided when the agent corrects itself.
    cancel_on_correction: float = 0.9
    #: How many corrected mistakes a user lets go unpressed between presses:
    #: an agent that turns back once is forgiven, one that keeps stepping
    #: back and forth (each step "corrected" by the next) is not.
    pardons: int = 1
    #: Steps at the station a user tolerates before pressing (grip trials
    #: included: a person who wants the task done wants the agent gone).
    station_patience: int = 6
    #: Steps away from the station a user tolerates the agent wasting (going
    #: back and forth rather than on), and with the wrong grip any steps at all.
    track_patience: int = 4
    #: How much less often the user presses once the agent does well: press
    #: chance × (1 − drift × share of the last 3 episodes done near-perfectly).
    vigilance_drift: float = 0.0


class SimulatedUser:
    """One user: its face, its preferences and its finger, from its own seed."""

    def __init__(self, config: UserConfig, seed: int | np.random.SeedSequence, name: str = "user") -> None:
        self.config = c = config
        self.name = name
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        face_ss, pref_ss, self._run_ss = ss.spawn(3)
        self._pref_key = pref_ss.generate_state(2)
        self._preferences: dict[tuple[int, int], int] = {}
        self.neutral = neutral_face(np.random.default_rng(face_ss), c.face_variation)
        self._pleased = sum(w * ACTION_UNITS[k] for k, w in c.pleased.items()) if c.pleased else 0 * BLINK
        self._annoyed = sum(w * ACTION_UNITS[k] for k, w in c.annoyed.items()) if c.annoyed else 0 * BLINK
        self.rng = np.random.default_rng(self._run_ss)
        self._views: deque[View] = deque(maxlen=max(c.face_delay, c.press_delay) + 2)
        self._expression = 0.0
        self._idle = np.zeros((68, 2))
        self._idle_left = 0
        self._shift = np.zeros(2)
        self._scale = 1.0
        self._roll = 0.0
        self._steps = 0
        self._station_steps = 0
        self._track_steps = 0
        self._recent = deque(maxlen=3)
        self._episode_steps = 0
        self._observed = 0  # views seen this episode
        self._last_press_view = -1  # the view the last press was about
        self._pardoned = 0  # corrected mistakes let go since the last press

    # --- preferences ---------------------------------------------------------

    def preferred_grip(self, obj: int, grips: int) -> int:
        """The grip this user wants for ``obj``: fixed per (user, object),
        whatever order objects come in."""
        grip = self._preferences.get((obj, grips))
        if grip is None:
            key = np.random.SeedSequence([*self._pref_key, obj, grips])
            grip = self._preferences[(obj, grips)] = int(np.random.default_rng(key).integers(grips))
        return grip

    # --- what the user feels --------------------------------------------------

    def _number(self, v: View) -> int:
        return 1 + self.preferred_grip(v.object, v.grips)

    def satisfaction(self, v: View) -> float:
        """How the user feels about what it sees, in [−1, 1]."""
        if v.task == "count":
            # tense while the count climbs, relieved at the number, upset past it
            if v.grasped:
                return 1.0
            if v.last_move == "stop":
                return -0.8
            n = self._number(v)
            return -0.2 if v.grip < n else (0.8 if v.grip == n else -1.0)
        right = v.grip == self.preferred_grip(v.object, v.grips)
        if v.grasped:
            return 1.0
        if v.locked:
            return -0.3
        if v.position == 0:
            return 0.6 if right else -0.6
        if v.last_move == "up":
            return 1.0 if right else -1.0
        return -0.8 if right else 0.4  # moving away: bad with the right grip, good with a wrong one

    def _mistake(self, v: View) -> bool:
        """Would a person who wants the task done press at what it sees?"""
        if v.locked or v.grasped:
            return False
        if v.task == "count":
            # tapped past the number, stopped at the wrong one, or dawdling
            return v.grip > self._number(v) or v.last_move == "stop" or \
                self._station_steps > 4 * v.grips + self.config.station_patience
        right = v.grip == self.preferred_grip(v.object, v.grips)
        # heading for the object with the wrong grip, or away with the right one
        if (not right and v.last_move == "up") or (right and v.last_move == "down"):
            return True
        if v.position > 0:
            # shuffling on the track: more steps out than the position gained
            # (with the wrong grip, any time out there past patience)
            wasted = self._track_steps - (0 if not right else v.position)
            return wasted > self.config.track_patience
        # throwing away the right grip, or dithering at the station
        threw_away = v.last_move == "grip" and v.previous_grip != v.grip and \
            v.previous_grip == self.preferred_grip(v.object, v.grips)
        return threw_away or self._station_steps > self.config.station_patience

    def _corrected(self, seen: View, now: View) -> bool:
        """Has the agent, since ``seen``, undone the mistake it showed there?"""
        if now.task == "count":
            return now.last_move == "stop" and now.grasped
        right = self.preferred_grip(now.object, now.grips)
        if seen.position > 0 or seen.last_move in ("up", "down"):
            if seen.last_move == "down" and seen.grip == right:
                return now.last_move == "up"  # moving on again
            return now.last_move == "down" or now.position == 0  # turned back
        if seen.previous_grip == right and seen.grip != right:
            return now.grip == right  # took the right grip back
        return now.position > 0  # stopped dithering

    # --- the step interface ----------------------------------------------------

    def new_episode(self) -> None:
        if self._episode_steps:
            self._recent.append(self._episode_steps <= 16)
        self._episode_steps = 0
        self._station_steps = 0
        self._track_steps = 0
        self._views.clear()
        self._observed = 0
        self._last_press_view = -1
        self._pardoned = 0

    def observe(self, view: View) -> None:
        """The user sees the screen after a step."""
        self._views.append(view)
        self._observed += 1
        self._episode_steps += 1
        self._station_steps = self._station_steps + 1 if view.position == 0 else 0
        self._track_steps = self._track_steps + 1 if view.position > 0 else 0

    def _delayed(self, delay: int) -> View | None:
        """What the user saw ``delay`` steps ago (``None``: nothing yet)."""
        i = len(self._views) - 1 - delay
        return self._views[i] if i >= 0 else None

    def _delayed_index(self, delay: int) -> int:
        return self._observed - 1 - delay

    def react(self) -> tuple[np.ndarray, bool]:
        """The face now and whether the button was pressed since the last step."""
        self._steps += 1
        return self._face(), self._press()

    def _press(self) -> bool:
        c = self.config
        seen = self._delayed(c.press_delay)
        now = self._delayed(0)
        # one press per mistake: views from before the last press are spent
        if seen is None or self._delayed_index(c.press_delay) <= self._last_press_view or not self._mistake(seen):
            return False
        if now is not None and self._pardoned < c.pardons and self._corrected(seen, now) \
                and self.rng.random() < c.cancel_on_correction:
            self._pardoned += 1
            return False
        chance = c.press_chance * (1 - c.vigilance_drift * (np.mean(self._recent) if self._recent else 0.0))
        if self.rng.random() >= chance:
            return False
        self._last_press_view = self._observed - 1
        self._pardoned = 0
        self._station_steps = 0
        self._track_steps = 0
        return True

    def _face(self) -> np.ndarray:
        c, rng = self.config, self.rng
        seen = self._delayed(c.face_delay)
        # until the first thing seen this episode is due, the face stays as it was
        target = self.satisfaction(seen) if seen is not None else self._expression
        self._expression += c.onset * (target - self._expression)
        size = c.amplitude
        if c.habituation_steps > 0:
            fade = np.exp(-self._steps / c.habituation_steps)
            size *= c.habituation_floor + (1 - c.habituation_floor) * fade
        e = self._expression
        face = self.neutral + size * (e * self._pleased if e > 0 else -e * self._annoyed)
        if c.idle_rate:
            if self._idle_left == 0 and rng.random() < c.idle_rate:
                unit = ACTION_UNITS[list(ACTION_UNITS)[rng.integers(len(ACTION_UNITS))]]
                self._idle = unit * c.amplitude * c.idle_amplitude * rng.uniform(0.5, 1.5)
                self._idle_left = int(rng.integers(2, 8))
            if self._idle_left:
                face = face + self._idle
                self._idle_left -= 1
        if c.blink_rate and rng.random() < c.blink_rate:
            face = face + BLINK
        if c.head_shift_px:
            self._shift = 0.9 * self._shift + rng.normal(0, c.head_shift_px, 2)
        if c.head_scale:
            self._scale = 1 + 0.9 * (self._scale - 1) + rng.normal(0, c.head_scale)
        if c.head_roll:
            self._roll = 0.9 * self._roll + rng.normal(0, c.head_roll)
        pixels = head_pose(face, np.asarray(c.centre) + self._shift, c.face_px * self._scale, self._roll)
        if c.landmark_noise_px:
            pixels = pixels + rng.normal(0, c.landmark_noise_px, pixels.shape)
        return pixels


def user_seed(population: str, index: int, seed: int) -> np.random.SeedSequence:
    """Each user is reproducible from (population, index, seed)."""
    return np.random.SeedSequence([seed, index, zlib.crc32(population.encode())])
