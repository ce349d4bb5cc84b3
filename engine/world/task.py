"""The grip-selection task of the thesis (§5.2) as a Gymnasium environment.

An object lies ``track_length`` (10) steps from the grip-changing station.
The agent spawns at the station holding a random grip, facing a random
object. At the station it may pick any grip or move ``up``; away from it only
``up`` and ``down``. Arriving at the object with the grip the user prefers
for it is a successful grasp and ends the episode; a perfect agent takes 11
steps (one grip change, ten moves).

The task itself never rewards anything. The only reward is the user's button,
``press()``: −1, and from then on only ``down`` until the agent is back at
the station. The step loop adds that −1 to the transition the user just saw
(a press between two steps is the feedback for the next step, as in the
thesis).

Observation: ``[object, grip, position, locked]``. The user's preferred grip
is hidden from it; the environment alone knows it, to decide a grasp.

Each task comes with its judge (``judges.py``): what a simulated user who
wants that task done thinks of what it sees, so that the user itself knows
no task.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
import gymnasium as gym
import numpy as np

from .judges import GRIP_JUDGE, CountingJudge

#: Object ids in the infinite setting (and Clever Hans' questions) are
#: episode counters, never repeated. The observation carries ``id % 1024``:
#: a bound small enough for ``FlattenObservation`` to one-hot (2**31 − 1 made
#: it raise ``MemoryError``), and the slot the agents' task features give an
#: object anyway (``TaskFeatures``), so no session shorter than that reuses one.
OBJECT_SLOTS = 1024

#: The app's seconds between steps (the thesis' 0.3 s): what ``render_fps`` says.
STEP_SECONDS = 0.3


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}{'' if n == 1 else 's'}"


@dataclass(frozen=True)
class TaskConfig:
    grips: int = 4
    #: Number of objects; ``None`` is the infinite setting (a new object
    #: every episode, never repeated).
    objects: int | None = 4
    track_length: int = 10
    #: Steps after which an episode is truncated. Generous: a learner that
    #: needs it has failed, and the results must show it.
    max_steps: int = 500

    #: There are trips to the object, and a wrong one to turn back from.
    has_trips = True
    #: What a simulated user makes of each step (the user knows no task).
    judge = GRIP_JUDGE

    def __post_init__(self) -> None:
        if self.grips < 1:
            raise ValueError(f"grips must be at least 1, got {self.grips}")
        if self.objects is not None and self.objects < 1:
            raise ValueError(f"objects must be at least 1 or None (infinite), got {self.objects}")
        if self.track_length < 1:
            raise ValueError(f"track_length must be at least 1, got {self.track_length}")
        if self.max_steps < 1:
            raise ValueError(f"max_steps must be at least 1, got {self.max_steps}")

    @property
    def infinite(self) -> bool:
        return self.objects is None

    @property
    def label(self) -> str:
        """The setting, for people: "4 grips, a new object each episode"."""
        objects = "a new object each episode" if self.infinite else _count(self.objects, "object")
        return f"{_count(self.grips, 'grip')}, {objects}"

    @property
    def choices(self) -> int:
        """How many answers a user can prefer: here, a grip for each object."""
        return self.grips

    @property
    def n_actions(self) -> int:
        return self.grips + 2

    @property
    def up(self) -> int:
        return self.grips

    @property
    def down(self) -> int:
        return self.grips + 1

    @property
    def perfect_steps(self) -> int:
        return self.track_length + 1

    def action_name(self, action: int) -> str:
        if 0 <= action < self.grips:
            return f"grip_{action + 1}"
        if action == self.up:
            return "up"
        if action == self.down:
            return "down"
        raise ValueError(f"unknown action {action!r}: expected 0..{self.n_actions - 1}")

    def move_name(self, action: int) -> str:
        """What a watching user calls the action: "grip", "up" or "down"."""
        return "grip" if action < self.grips else self.action_name(action)

    def make_env(self, preference: Preference | None = None, strict: bool = True) -> GripSelectionEnv:
        return GripSelectionEnv(self, preference=preference, strict=strict)


#: Maps an object id to the grip the user prefers for it.
Preference = Callable[[int], int]


def supported_render_mode(env: gym.Env, render_mode: str | None) -> str | None:
    """``render_mode`` if ``env`` renders it; else ``None``, with a warning, as
    Gymnasium's own envs do: a client that asks every env for ``rgb_array``
    (stable-baselines3's ``make_vec_env``) gets an env that renders nothing."""
    modes = env.metadata["render_modes"]
    if render_mode is None or render_mode in modes:
        return render_mode
    gym.logger.warn(f"{type(env).__name__} has no render_mode {render_mode!r} (only {', '.join(modes)}): "
                    "it renders nothing")
    return None


def render_text(env: gym.Env, text: Callable[[], str]) -> str | None:
    """``render()``: the ``ansi`` picture, ``text()``; nothing (``None``, with
    a warning) without that render mode, as Gymnasium's own envs do."""
    if env.render_mode == "ansi":
        return text()
    gym.logger.warn(f"{type(env).__name__}.render() renders nothing without render_mode='ansi'")
    return None


class _TaskEnv(gym.Env):
    """The state both tasks share, under the names the step loop reads."""

    metadata = {"render_modes": ["ansi"], "render_fps": 1 / STEP_SECONDS}

    def _set_render_mode(self, render_mode: str | None) -> None:
        self.render_mode = supported_render_mode(self, render_mode)

    def render(self):
        return render_text(self, self.text)

    def observation(self) -> np.ndarray:
        """The observation now (after a press too: it locks the agent)."""
        return self._obs()

    def _init_state(self) -> None:
        self.episode = -1
        self.object = 0
        self.grip = 0
        self.position = 0
        self.locked = False
        self.steps = 0
        self.presses = 0


class GripSelectionEnv(_TaskEnv):
    """The grip-selection task. ``info["action_mask"]`` says what is available."""

    def __init__(
        self,
        config: TaskConfig | None = None,
        preference: Preference | None = None,
        render_mode: str | None = None,
        strict: bool = False,
    ) -> None:
        self.config = config or TaskConfig()
        #: An action the mask excludes raises when strict; otherwise it is a
        #: step in which nothing moves (what Gymnasium's checker expects of
        #: any action in the action space), flagged in ``info``.
        self.strict = strict
        self._preference = preference
        self._own_preferences: dict[int, int] = {}
        self._set_render_mode(render_mode)
        c = self.config
        n_objects = OBJECT_SLOTS if c.infinite else c.objects
        self.observation_space = gym.spaces.MultiDiscrete([n_objects, c.grips, c.track_length + 1, 2])
        self.action_space = gym.spaces.Discrete(c.n_actions)
        self._masks = self._all_masks()
        self._init_state()

    # --- state -----------------------------------------------------------

    def preferred_grip(self, obj: int | None = None) -> int:
        """The user's grip for ``obj`` (default: the current object)."""
        obj = self.object if obj is None else obj
        if self._preference is not None:
            return int(self._preference(obj))
        if obj not in self._own_preferences:
            self._own_preferences[obj] = int(self.np_random.integers(self.config.grips))
        return self._own_preferences[obj]

    def _all_masks(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The three masks there are (at the station, locked on the track,
        free on it), made once: a step reads the mask three times."""
        c = self.config
        masks = np.zeros((3, c.n_actions), dtype=np.int8)
        masks[0, : c.grips] = masks[0, c.up] = 1
        masks[1, c.down] = 1
        masks[2, c.up] = masks[2, c.down] = 1
        masks.flags.writeable = False
        return masks[0], masks[1], masks[2]

    def _mask(self) -> np.ndarray:
        """The mask now, shared and read-only."""
        return self._masks[0 if self.position == 0 else 1 if self.locked else 2]

    def action_mask(self) -> np.ndarray:
        return self._mask().copy()

    def _obs(self) -> np.ndarray:
        obj = self.object % OBJECT_SLOTS if self.config.infinite else self.object
        return np.array([obj, self.grip, self.position, int(self.locked)], dtype=np.int64)

    def _info(self, grasped: bool = False) -> dict:
        return {
            "action_mask": self.action_mask(),
            # not "episode": RecordEpisodeStatistics and stable-baselines3 own that key
            "episode_index": self.episode,
            "steps": self.steps,
            "presses": self.presses,
            "grasped": grasped,
            "unavailable_action": False,
            # privileged: what the oracle agent is told (the observation hides the user's grip)
            "grip_is_right": self.grip == self.preferred_grip(),
        }

    # --- Gymnasium API ----------------------------------------------------

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        options = options or {}
        if seed is not None:  # a seeded reset starts the session afresh
            self.episode = -1
            self._own_preferences.clear()
        self.episode += 1
        c = self.config
        if "object" in options:
            self.object = int(options["object"])
        elif c.infinite:
            self.object = self.episode
        else:
            self.object = int(self.np_random.integers(c.objects))
        self.grip = int(options.get("grip", self.np_random.integers(c.grips)))
        self.position = 0
        self.locked = False
        self.steps = 0
        self.presses = 0
        return self._obs(), self._info()

    def step(self, action):
        c = self.config
        try:
            action = int(action)
        except (TypeError, ValueError):
            raise ValueError(f"unknown action {action!r}: expected an integer 0..{c.n_actions - 1}") from None
        if not 0 <= action < c.n_actions:
            raise ValueError(f"unknown action {action}: expected 0..{c.n_actions - 1}")
        available = bool(self._mask()[action])
        if not available and self.strict:
            names = [c.action_name(a) for a in np.flatnonzero(self._mask())]
            raise ValueError(
                f"action {c.action_name(action)} is not available at position {self.position}"
                f"{' (locked after feedback)' if self.locked else ''}: available are {names}"
            )
        self.steps += 1
        if not available:
            pass
        elif action < c.grips:
            self.grip = action
        elif action == c.up:
            self.position = min(self.position + 1, c.track_length)
        else:
            self.position -= 1
        if self.position == 0:
            self.locked = False
        grasped = self.position == c.track_length and self.grip == self.preferred_grip()
        truncated = not grasped and self.steps >= c.max_steps
        info = self._info(grasped)
        info["unavailable_action"] = not available
        return self._obs(), 0.0, grasped, truncated, info

    def press(self) -> float:
        """The user's feedback button: returns its reward (−1) and, away from
        the station, leaves the agent only ``down`` until it gets back."""
        self.presses += 1
        if self.position > 0:
            self.locked = True
        return -1.0

    def text(self) -> str:
        """The task now, in a line: what ``render()`` shows."""
        c = self.config
        track = ["."] * (c.track_length + 1)
        track[c.track_length] = "O"
        track[self.position] = "A" if self.position < c.track_length else "@"
        return f"grip {self.grip + 1}/{c.grips} |{''.join(track)}| object {self.object}" + (
            " (locked)" if self.locked else ""
        )


@dataclass(frozen=True)
class CountingConfig:
    """The Clever Hans task (chapter 1): the user has a number from 1 to
    ``answers`` in mind for each question; the agent taps, and must stop at
    that number. A horse did this by watching its questioner's face relax."""

    answers: int = 5
    max_steps: int = 500
    #: No objects to carry between questions: each question is new.
    objects: None = None
    #: The step loop and the agents' history read these names.
    grips: int = 0
    track_length: int = 0

    def __post_init__(self) -> None:
        if self.answers < 1:
            raise ValueError(f"answers must be at least 1, got {self.answers}")

    n_actions = 3
    tap, wait, stop = 0, 1, 2
    #: The agent never leaves its place: nothing to turn back from.
    has_trips = False
    judge = CountingJudge()

    @property
    def label(self) -> str:
        """The setting, for people: "Clever Hans, 5 answers"."""
        return f"Clever Hans, {_count(self.answers, 'answer')}"

    @property
    def choices(self) -> int:
        """How many answers a user can prefer: a number for each question."""
        return self.answers

    @property
    def max_count(self) -> int:
        return self.answers + 3

    @property
    def perfect_steps(self) -> float:
        """Mean steps of a perfect agent: n taps and a stop, n uniform."""
        return (self.answers + 1) / 2 + 1

    def action_name(self, action: int) -> str:
        if action in (0, 1, 2):
            return ("tap", "wait", "stop")[action]
        raise ValueError(f"unknown action {action!r}: expected 0..2")

    def move_name(self, action: int) -> str:
        return self.action_name(action)

    def make_env(self, preference: Preference, strict: bool = True) -> CleverHansEnv:
        return CleverHansEnv(self, preference, strict=strict)


class CleverHansEnv(_TaskEnv):
    """Counting to the user's number. A press (−1) wipes the count: start
    again. Stopping at the wrong count wipes it too; stopping at the user's
    number ends the episode.

    It exposes the state under the grip task's names (``grip`` is the count,
    ``position`` is always 0, ``preferred_grip()`` the user's number) so that
    the one step loop and the agents' history serve both tasks.
    """

    def __init__(self, config: CountingConfig | None = None, preference: Preference | None = None,
                 strict: bool = False, render_mode: str | None = None) -> None:
        self.config = config or CountingConfig()
        self._preference = preference
        self._own_numbers: dict[int, int] = {}
        self.strict = strict
        self._set_render_mode(render_mode)
        c = self.config
        self.observation_space = gym.spaces.MultiDiscrete([OBJECT_SLOTS, c.max_count + 1, 1, 1])
        self.action_space = gym.spaces.Discrete(3)
        self._init_state()

    def preferred_grip(self, obj: int | None = None) -> int:
        """The user's number for question ``obj`` (1..answers); without a
        user's preference, one drawn from the reset's seed."""
        obj = self.object if obj is None else obj
        if self._preference is not None:
            return 1 + int(self._preference(obj))
        if obj not in self._own_numbers:
            self._own_numbers[obj] = int(self.np_random.integers(self.config.answers))
        return 1 + self._own_numbers[obj]

    def action_mask(self) -> np.ndarray:
        mask = np.ones(3, dtype=np.int8)
        if self.grip >= self.config.max_count:
            mask[CountingConfig.tap] = 0
        return mask

    def _obs(self) -> np.ndarray:
        return np.array([self.object % OBJECT_SLOTS, self.grip, 0, 0], dtype=np.int64)

    def _info(self, grasped: bool = False, available: bool = True) -> dict:
        return {"action_mask": self.action_mask(), "episode_index": self.episode, "steps": self.steps,
                "presses": self.presses, "grasped": grasped, "unavailable_action": not available}

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:  # a seeded reset starts the session afresh
            self.episode = -1
            self._own_numbers.clear()
        self.episode += 1
        self.object = self.episode
        self.grip = 0
        self.steps = 0
        self.presses = 0
        if self._preference is None:
            self.preferred_grip()  # this question's number, drawn now: the draws follow the seed in order
        return self._obs(), self._info()

    def step(self, action):
        c = self.config
        action = int(action)
        if not 0 <= action < 3:
            raise ValueError(f"unknown action {action}: expected 0..2 (tap, wait, stop)")
        available = bool(self.action_mask()[action])
        if not available and self.strict:
            raise ValueError(f"cannot tap past {c.max_count}")
        self.steps += 1
        success = False
        if available and action == c.tap:
            self.grip += 1
        elif action == c.stop:
            success = self.grip == self.preferred_grip()
            if not success:
                self.grip = 0
        truncated = not success and self.steps >= c.max_steps
        return self._obs(), 0.0, success, truncated, self._info(success, available)

    def press(self) -> float:
        self.presses += 1
        self.grip = 0
        return -1.0

    def text(self) -> str:
        """The task now, in a line: what ``render()`` shows."""
        return f"count {self.grip} of at most {self.config.max_count} | question {self.object}"
