"""A named agent: a learner, what it perceives, and its action wrappers.

``perceive(obs, landmarks, reward, info)`` turns what the step loop has into
a ``Percept`` (and updates the agent's memory of its own actions);
``start``/``step`` take the task's mask and return a task action, in the
RL-Glue shape of the learners underneath.
"""

from __future__ import annotations

import numpy as np

from .actions import RelativeGrips, WaitForFace
from .actor_critic import ActorCriticAgent, EarnedFaceActorCritic
from .base import StepValues
from .config import AgentConfig
from .face_evidence import FaceEvidence
from .face_say import FaceForecast
from .perception import (FacePart, GripMemory, HistoryPart, OraclePart, Percept, Perception,
                                               TaskPart)
from .sarsa import EarnedFaceSarsa, SarsaAgent, SarsaWithCritic
from ..features import FaceEncoder, FaceFeatures
from ..features.body_language import BodyLanguage, ChannelTiles
from ...sensor.modalities import MODALITIES
from ...names import AGENT_NAMES, AGENTS, ORACLE


class Agent:
    def __init__(self, name: str, learner, perception: Perception, memory: GripMemory, actions=(),
                 evidence: FaceEvidence | None = None, forecast: FaceForecast | None = None,
                 wait_carry: bool = False) -> None:
        self.name = name
        self.learner = learner
        self.perception = perception
        self.memory = memory
        #: Action wrappers (``engine.learning.agents.actions``), outermost first.
        self.actions = tuple(actions)
        #: What this user's face tells, learned from the episodes (``adapt_to_face``).
        self.evidence = evidence
        #: Whether the face forecasts this user's presses (``face_say=earned``): fed here,
        #: where the face's coordinates are, read by the learner.
        self.forecast = forecast
        #: ``wait_carry`` (relative grips, a learned wait): when the wait gets
        #: shorter, the steps newly free take the values the first free step
        #: has learned for every action but keep, the only one ever taken
        #: there. Left at 0, those actions would look better than any learned
        #: one (the rewards are presses: every learned value is below 0), and
        #: the agent would change its grip at every step.
        self.wait_carry = wait_carry

    @property
    def face(self) -> FaceEncoder | None:
        """The face features (``None`` for an agent without a face)."""
        return self.perception.face

    def perceive(self, obs: np.ndarray, landmarks, reward: float = 0.0, info: dict | None = None,
                 channels: dict | None = None) -> Percept:
        """``reward``: what this tick brought (a press), known before the
        features are, so the agent's memory can include it. ``channels``:
        the frame's other modalities (``{name: vector}``), for an agent
        that reads them."""
        self.memory.see(int(obs[1]), reward)
        percept = self.perception(obs, landmarks, info, self.memory, channels)
        if self.forecast is not None:
            face_size = self.perception.parts[0].size
            self.forecast.see(percept.x[percept.x >= face_size], self.face.last_projection, reward < 0)
        return percept

    def features(self, obs: np.ndarray, landmarks, reward: float = 0.0, info: dict | None = None,
                 channels: dict | None = None) -> np.ndarray:
        """``perceive``'s features alone (for loops that need no more)."""
        return self.perceive(obs, landmarks, reward, info, channels).x

    def _to_learner(self, mask) -> np.ndarray:
        mask = np.asarray(mask)
        for wrapper in self.actions:
            mask = wrapper.mask(mask)
        return mask

    def _to_task(self, action: int) -> int:
        for wrapper in reversed(self.actions):
            action = wrapper.action(action)
        return action

    def start(self, x, mask) -> int:
        return self._to_task(self.learner.start(x, self._to_learner(mask)))

    def step(self, reward: float, x, mask) -> int:
        return self._to_task(self.learner.step(reward, x, self._to_learner(mask)))

    def end(self, reward: float) -> None:
        self.learner.end(reward)
        if self.evidence is not None:  # won: the grip held is the one the user wanted
            self.evidence.end_episode(self.memory.grip)
        if self.forecast is not None:
            self.forecast.end(reward < 0)
        self._carry_wait()
        self.memory.end_episode()

    def truncate(self, reward: float, x, mask) -> None:
        """The step limit ended the episode in the state ``x``, not the task."""
        self.learner.truncate(reward, x, self._to_learner(mask))
        if self.evidence is not None:
            self.evidence.end_episode(None)
        if self.forecast is not None:
            self.forecast.end(reward < 0)
        self._carry_wait()
        self.memory.end_episode()

    def _carry_wait(self) -> None:
        """``wait_carry``: between episodes (the traces are clear), a wait
        shorter than any before frees steps the agent was never free at."""
        evidence = self.evidence
        wait = next((w.wait for w in self.actions if isinstance(w, WaitForFace)), None)
        if not self.wait_carry or evidence is None or wait is None or wait >= evidence.free_from \
                or not isinstance(self.learner, SarsaAgent):  # Sarsa's action values only
            return
        free = self.perception.station_rows(evidence.free_from)
        tables = [self.learner.w] + ([self.learner.task_view] if hasattr(self.learner, "task_view") else [])
        for table in tables:
            w = table.weights
            for since in range(wait, evidence.free_from):
                for source, target in zip(free, self.perception.station_rows(since)):
                    if source is not None and not np.array_equal(source, target):
                        w[target, 1:] = w[source, 1:]  # action 0 is keep (relative grips)
            table.set_weights(w)
        evidence.free_from = wait

    @property
    def last(self) -> StepValues:
        return self.learner.last


def make_agent(name: str, task, rng: np.random.Generator, config: AgentConfig | None = None) -> Agent:
    """The agent called ``name`` (``engine.names.AGENTS``, or the ``oracle``)
    for ``task``, drawing from ``rng``."""
    config = config or AgentConfig()
    memory = GripMemory()
    if name == ORACLE:
        learner = SarsaAgent(4 * task.grips, task.n_actions, config.sarsa, rng)
        return Agent(name, learner, Perception(OraclePart(task.grips)), memory)
    if name not in AGENTS:
        raise ValueError(f"unknown agent {name!r}: expected one of {', '.join(AGENT_NAMES + (ORACLE,))}")
    kind = AGENTS[name]
    if config.face_say == "earned" and kind.sees == "face" and kind.learns != "sarsa":
        raise ValueError(f"{name}: face_say=earned (a forecast of the presses) is Sarsa's; the actor-critic's "
                         "face has its say always (full) or until its evidence sees it tell nothing (told)")
    parts = []
    evidence = None
    face = FaceFeatures(config.face) if kind.sees == "face" else None
    if face is not None and config.body_modalities:
        if config.face.tiling != "pca":
            raise ValueError(f"{name}: modalities beyond the face are read as the face is, on this user's own "
                             f"scale: they need face.tiling=pca, not {config.face.tiling}")
        widths = {m: len(MODALITIES[m].fields) for m in config.body_modalities}
        face = BodyLanguage(face, {m: ChannelTiles(config.face, w) for m, w in widths.items()})
    components = getattr(face, "components", config.face.components)
    if kind.sees == "face":
        if config.adapt_to_face != "none":
            if config.face.tiling != "pca":
                raise ValueError(f"{name}: adapt_to_face reads the face's expression coordinates: "
                                 f"it needs face.tiling=pca, not {config.face.tiling}")
            evidence = FaceEvidence(components, config.wait_steps, config.wait_presses, config.say_regain,
                                    config.wait_finger)
        elif config.wait_presses or config.wait_finger:
            # every one left on at once, so that turning the learned wait off takes one try
            offs = [off for off, on in (("wait_presses=0", config.wait_presses),
                                        ("wait_finger=false", config.wait_finger)) if on]
            named, one = " and ".join(off.split("=")[0] for off in offs), len(offs) == 1
            raise ValueError(f"{name}: {named} {'is' if one else 'are'} learned beside the face's evidence: "
                             f"{'it needs' if one else 'they need'} adapt_to_face=wait "
                             f"(or {' '.join('--set ' + off for off in offs)})")
        parts.append(FacePart(face, evidence, config.face_since))
    if kind.sees == "task" or config.task_features:
        parts.append(TaskPart(task.grips, task.objects))
    if config.history:
        parts.append(HistoryPart(config.history))
    perception = Perception(*parts)
    blocks = None
    if config.face_alpha and kind.sees == "face" and len(parts) > 1:
        if isinstance(face, BodyLanguage):
            # each modality its own part (2, 3, …) in every copy of the face's features, at its own rate
            own = np.repeat([0, *range(2, len(face.part_sizes) + 1)], face.part_sizes)
            copies = parts[0].size // face.size
            rate = config.modality_alpha or config.face_alpha
            blocks = (np.concatenate([np.tile(own, copies), np.ones(perception.size - parts[0].size, dtype=np.int64)]),
                      (config.face_alpha, config.sarsa.alpha, *[rate] * len(face.channels)))
        else:
            blocks = (np.repeat([0, 1], [parts[0].size, perception.size - parts[0].size]),
                      (config.face_alpha, config.sarsa.alpha))
    forecast = None
    # told: the face keeps its say where nothing judges it (no learned wait) or
    # nothing could take its place (no task features, or a critic handed over)
    told = config.face_say == "told" and evidence is not None and config.task_features \
        and config.sarsa_critic != "shaping"
    if kind.learns == "sarsa" and kind.sees == "face" and (config.face_say == "earned" or told):
        if config.sarsa_critic == "shaping" or len(parts) < 2:
            raise ValueError(f"{name}: face_say={config.face_say} needs the task features beside the face, "
                             "and no shaping critic")
        skip = (parts[0].size, parts[1].size) if config.task_features else None
        if config.face_say == "earned":
            forecast = FaceForecast(perception.size, components)
        learner = EarnedFaceSarsa(perception.size, task.n_actions, parts[0].size, forecast or evidence, config.sarsa,
                                  config.actor_critic, rng, skip=skip, parts=blocks,
                                  task_epsilon=config.say_epsilon or None)
    elif kind.learns == "sarsa" and config.sarsa_critic != "none":
        # the critic leaves out the task's one-hots, so that it carries to other tasks
        skip = (parts[0].size, parts[1].size) if kind.sees == "face" and config.task_features else None
        learner = SarsaWithCritic(perception.size, task.n_actions, config.sarsa, config.actor_critic, rng,
                                  shaping=config.sarsa_critic == "shaping", skip=skip, parts=blocks)
    elif kind.learns == "sarsa":
        learner = SarsaAgent(perception.size, task.n_actions, config.sarsa, rng, parts=blocks)
    elif told:
        learner = EarnedFaceActorCritic(perception.size, task.n_actions, parts[0].size, evidence,
                                        config.actor_critic, rng)
    else:
        learner = ActorCriticAgent(perception.size, task.n_actions, config.actor_critic, rng,
                                   face_size=parts[0].size if kind.sees == "face" else 0)
    actions = []
    if config.wait_steps:
        say = (lambda: learner.say) if isinstance(learner, (EarnedFaceSarsa, EarnedFaceActorCritic)) else None
        actions.append(WaitForFace(config.wait_steps, memory, evidence, say))
    if config.relative_grips:
        actions.append(RelativeGrips(task.grips, memory))
    return Agent(name, learner, perception, memory, actions, evidence, forecast,
                 wait_carry=config.wait_carry and config.relative_grips)

