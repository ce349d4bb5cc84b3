"""The named agents the app and the pilot runner share.

An agent is a learner plus what it perceives: ``face-*`` agents see the
user's face (the thesis' face valuing), ``task-*`` agents see the object and
their grip (the reward-only baseline). ``AgentConfig`` holds everything that
varies; ``VARIANTS`` names the settings the pilot runs compare (``thesis`` is
the thesis' agent, exactly; the others add measured options to it).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from engine.learning.agents.actor_critic import ActorCriticAgent, ActorCriticConfig
from engine.learning.agents.base import StepValues
from engine.learning.agents.sarsa import SarsaAgent, SarsaConfig, SarsaWithCritic
from engine.learning.features import ConcatFeatures, FaceFeatureConfig, FaceFeatures, TaskFeatures
from engine.world.task import TaskConfig

AGENT_NAMES = ("face-sarsa", "task-sarsa", "face-ac", "task-ac")
#: Calibration only: tabular Sarsa told whether its grip is the user's, and
#: seeing whether it is at the station and which grip it holds (so that
#: re-selecting it can be learned to be a no-op): one feature of 4 × grips,
#: no bias, nothing shared between states. It shows what the user's press
#: policy makes learnable.
ORACLE = "oracle"


@dataclass(frozen=True)
class AgentConfig:
    sarsa: SarsaConfig = field(default_factory=SarsaConfig)
    actor_critic: ActorCriticConfig = field(default_factory=ActorCriticConfig)
    face: FaceFeatureConfig = field(default_factory=FaceFeatureConfig)
    #: Grip actions relative to the grip held (keep, next, the one after…)
    #: instead of absolute: "keep" is then an action the agent can learn to
    #: take to wait for the user's face, and "next" a search that carries
    #: from object to object. The task still receives grip_k.
    relative_grips: bool = False
    #: Add to the state a one-hot of (at the station or not) × (steps since
    #: the grip last changed, capped here; 0 = no such features): the agent
    #: can learn how long this user's face takes to react.
    history: int = 0
    #: A waiting rule: at the station, after every grip change (and at the
    #: start of an episode), only re-selecting the held grip is allowed for
    #: this many steps, so the user's face has time to react to the grip
    #: before the agent acts on it (§5.2.3: the agent may repeat an action so
    #: the user can respond). 0: no rule.
    wait_steps: int = 0
    #: Face agents only: also see what the task agent sees (object and grip
    #: one-hots), so the face adds to the task features instead of replacing
    #: them. The thesis' face agent sees the face alone.
    task_features: bool = False
    #: Sarsa only (``SarsaWithCritic``): "beside", also learn a state-value
    #: critic (with the actor-critic's critic settings); "shaping", and learn
    #: from the reward shaped by it. How the tuned transfer learns a critic
    #: and hands it over. "none": no critic.
    sarsa_critic: str = "none"

    def __post_init__(self) -> None:
        if self.sarsa_critic not in ("none", "beside", "shaping"):
            raise ValueError(f"sarsa_critic must be 'none', 'beside' or 'shaping', got {self.sarsa_critic!r}")
        for name in ("wait_steps", "history"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be 0 or more, got {getattr(self, name)}")


class HistoryFeatures:
    """(at the station?) × (steps since the grip changed, 0..cap) × (pressed
    since then?): one-hot. The last is the memory the task agent gets from
    its object feature ("this grip was pressed"), but it carries to the next
    object."""

    def __init__(self, cap: int) -> None:
        self.cap = cap
        self.size = 4 * (cap + 1)

    def __call__(self, at_station: bool, since_change: int, pressed: bool) -> np.ndarray:
        return np.array([(2 * int(pressed) + int(at_station)) * (self.cap + 1) + min(since_change, self.cap)],
                        dtype=np.int64)


class Agent:
    """A named learner with its perception and its action mapping.

    ``features(obs, landmarks)`` turns what the step loop has into the
    learner's active indices (and tracks the agent's own recent history);
    ``start``/``step`` take the task's mask and return a task action.
    """

    def __init__(self, name: str, learner, perceive, grips: int, relative_grips: bool = False,
                 wait_steps: int = 0) -> None:
        self.name = name
        self.learner = learner
        self._perceive = perceive
        self.grips = grips
        self.relative_grips = relative_grips
        self.wait_steps = wait_steps
        self.face_present = True
        #: The face features (``None`` for an agent without a face): their
        #: per-user state is saved and handed over with the weights.
        self.face: FaceFeatures | None = None
        self.grip = 0
        self.since_change = 0
        self.pressed_since_change = False
        self._new_episode = True

    def features(self, obs: np.ndarray, landmarks, reward: float = 0.0) -> np.ndarray:
        """``reward``: what this tick brought (a press), known before the
        features are, so the agent's history can include it."""
        grip = int(obs[1])
        if self._new_episode or grip != self.grip:
            self.since_change = 0
            self.pressed_since_change = False
        else:
            self.since_change += 1
        self.pressed_since_change |= reward < 0
        self._new_episode = False
        self.grip = grip
        return self._perceive(self, obs, landmarks)

    def _to_learner(self, mask) -> np.ndarray:
        mask = np.asarray(mask)
        if self.since_change < self.wait_steps and mask[self.grip]:
            waiting = np.zeros_like(mask)
            waiting[self.grip] = 1
            mask = waiting
        if not self.relative_grips:
            return mask
        order = (self.grip + np.arange(self.grips)) % self.grips
        return np.concatenate([mask[order], mask[self.grips:]])

    def _to_task(self, action: int) -> int:
        if self.relative_grips and action < self.grips:
            return (self.grip + action) % self.grips
        return action

    def start(self, x, mask) -> int:
        return self._to_task(self.learner.start(x, self._to_learner(mask)))

    def step(self, reward: float, x, mask) -> int:
        return self._to_task(self.learner.step(reward, x, self._to_learner(mask)))

    def end(self, reward: float) -> None:
        self.learner.end(reward)
        self._new_episode = True

    def truncate(self, reward: float, x, mask) -> None:
        """The step limit ended the episode in the state ``x``, not the task."""
        self.learner.truncate(reward, x, self._to_learner(mask))
        self._new_episode = True

    @property
    def last(self) -> StepValues:
        return self.learner.last


def make_agent(name: str, task: TaskConfig, rng: np.random.Generator,
               config: AgentConfig | None = None, grip_is_right=None) -> Agent:
    """``grip_is_right(obs)`` is the oracle's privileged sight, needed by it alone."""
    config = config or AgentConfig()
    if name == ORACLE:
        if grip_is_right is None:
            raise ValueError("the oracle agent needs grip_is_right")
        learner = SarsaAgent(4 * task.grips, task.n_actions, config.sarsa, rng)

        def oracle_sight(agent: Agent, obs, landmarks):
            return np.array([(2 * bool(grip_is_right(obs)) + (obs[2] == 0)) * task.grips + obs[1]])
        return Agent(name, learner, oracle_sight, task.grips)
    if name not in AGENT_NAMES:
        raise ValueError(f"unknown agent {name!r}: expected one of {', '.join(AGENT_NAMES + (ORACLE,))}")
    perception, algorithm = name.split("-")
    parts = []  # (feature set, how to compute it from (agent, obs, landmarks))
    if perception == "face":
        face = FaceFeatures(config.face)

        def see_face(agent: Agent, obs, landmarks):
            x = face(landmarks)
            agent.face_present = face.last_face_present
            return x
        parts.append((face, see_face))
    if perception == "task" or config.task_features:
        task_part = TaskFeatures(task.grips, task.objects)
        parts.append((task_part, lambda agent, obs, landmarks: task_part(int(obs[0]), int(obs[1]))))
    if config.history:
        history = HistoryFeatures(config.history)
        parts.append((history, lambda agent, obs, landmarks:
                      history(obs[2] == 0, agent.since_change, agent.pressed_since_change)))
    dense = getattr(parts[0][0], "dense", False)
    if len(parts) == 1:
        features, perceive = parts[0]
    else:
        features = ConcatFeatures(*(p for p, _ in parts))
        if dense:  # the sparse parts become one-hot blocks after the dense face
            offsets = np.cumsum([0] + [p.size for p, _ in parts[:-1]])

            def perceive(agent: Agent, obs, landmarks):
                x = np.zeros(features.size)
                x[: parts[0][0].size] = parts[0][1](agent, obs, landmarks)
                for (part, compute), offset in zip(parts[1:], offsets[1:]):
                    x[compute(agent, obs, landmarks) + offset] = 1.0
                return x
        else:
            def perceive(agent: Agent, obs, landmarks):
                return features.combine(*(compute(agent, obs, landmarks) for _, compute in parts))

    if algorithm == "sarsa" and config.sarsa_critic != "none":
        if dense:
            raise ValueError(f"{name}: sarsa_critic={config.sarsa_critic} needs sparse face features, not "
                             "face.tiling=linear (set sarsa_critic=none)")
        # the critic leaves out the task's one-hots, so that it carries to other tasks
        skip = (parts[0][0].size, task_part.size) if perception == "face" and config.task_features else None
        learner = SarsaWithCritic(features.size, task.n_actions, config.sarsa, config.actor_critic, rng,
                                  shaping=config.sarsa_critic == "shaping", skip=skip)
    elif algorithm == "sarsa":
        learner = SarsaAgent(features.size, task.n_actions, config.sarsa, rng, dense=dense)
    elif dense:
        raise ValueError(f"{name}: linear (dense) face features work with Sarsa only; "
                         "use face.tiling=points, coordinates or pca")
    else:
        learner = ActorCriticAgent(features.size, task.n_actions, config.actor_critic, rng)
    agent = Agent(name, learner, perceive, task.grips, config.relative_grips, config.wait_steps)
    agent.face = face if perception == "face" else None
    return agent


#: Named settings, compared side by side in the pilot runs, per kind of
#: agent: ``thesis`` is the thesis' agent as written (the same for both
#: kinds); ``tuned`` is each kind's best measured settings on the default
#: population (infinite objects, 4 grips), so neither side of a comparison is
#: handicapped: both get relative grips and their own history; the face
#: agents get face features that survive landmark noise (the user's own
#: expression basis, lightly smoothed) and the waiting rule (which only slows
#: an agent that cannot see a face).
_TUNED_SARSA = SarsaConfig(epsilon=0.01, traces="replacing")
#: The textbook actor, linear in the state: its softmax over the value alone
#: (the thesis') could not tell a frown from being far from the station.
_TUNED_AC = ActorCriticConfig(traces="replacing", actor_input="state", alpha_pi=0.3)
VARIANTS: dict[str, dict[str, AgentConfig]] = {
    "thesis": {"face": AgentConfig(), "task": AgentConfig()},
    "tuned": {
        "face": AgentConfig(
            sarsa=replace(_TUNED_SARSA, epsilon=0.02),
            face=FaceFeatureConfig(align_eyes=True, tiling="pca", tiles=3, tilings=8, smoothing=0.6),
            actor_critic=_TUNED_AC, relative_grips=True, history=6, wait_steps=4, task_features=True,
            # a critic learned beside Sarsa, which 's' saves and --load-critic carries to
            # another session (it does not change what Sarsa learns)
            sarsa_critic="beside",
        ),
        "task": AgentConfig(sarsa=_TUNED_SARSA, actor_critic=_TUNED_AC, relative_grips=True, history=6),
    },
}


def variant(name: str, agent: str = "face-sarsa", **changes) -> AgentConfig:
    """The settings of variant ``name`` for the agent called ``agent``."""
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}: expected one of {', '.join(VARIANTS)}")
    kind = "face" if agent.startswith("face") else "task"
    return replace(VARIANTS[name][kind], **changes)


def set_option(config: AgentConfig, key: str, text: str) -> AgentConfig:
    """``config`` with one setting changed from text: ``wait_steps=0``,
    ``sarsa.lam=0.9``, ``face.tiling=points`` (for measured ablations)."""
    import dataclasses

    path = key.split(".")
    if len(path) > 2:
        raise ValueError(f"--set {key}: expected FIELD or PART.FIELD (part: sarsa, actor_critic, face)")
    outer = config
    inner = getattr(config, path[0], None) if len(path) == 2 else None
    target = inner if len(path) == 2 else outer
    if target is None or not dataclasses.is_dataclass(target):
        raise ValueError(f"--set {key}: no part {path[0]!r}; expected sarsa, actor_critic or face")
    names = {f.name for f in dataclasses.fields(target)}
    if path[-1] not in names:
        raise ValueError(f"--set {key}: no setting {path[-1]!r}; expected one of {', '.join(sorted(names))}")
    current = getattr(target, path[-1])
    try:
        if isinstance(current, bool):
            if text.lower() not in ("true", "false", "1", "0"):
                raise ValueError
            value = text.lower() in ("true", "1")
        elif isinstance(current, (int, float, str)):
            value = type(current)(text)
        else:
            raise ValueError
    except ValueError:
        name = type(current).__name__
        kind = {"int": "an integer", "float": "a number", "str": "a word", "bool": "true or false"}.get(name, f"a {name}")
        raise ValueError(f"--set {key}={text}: expected {kind} like {current!r}") from None
    try:
        changed = replace(target, **{path[-1]: value})
    except ValueError as error:  # the settings' own checks
        raise ValueError(f"--set {key}={text}: {error}") from None
    return replace(outer, **{path[0]: changed}) if len(path) == 2 else changed
