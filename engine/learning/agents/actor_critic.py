"""Actor-critic for face valuing (Algorithm 5 of the thesis, §6.1).

The critic learns v(s) = w·φ(s) over the state features by TD(λ). In the
thesis the actor is a softmax over the available actions whose only input is
the critic's value of the current state, tile-coded in one dimension (ψ(S)):
it learns which action to take when the user seems pleased and which when
not. ``actor_input`` can give it the state features instead.
Both keep accumulating traces, as in the thesis (the critic's may be
replacing).
The critic's weights are what carries to another task
(``save_critic``/``load_critic`` in ``engine.learning.agents.io``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import StepValues, available_actions, check_features, check_learner_settings
from .traces import TracedWeights
from ..features import ValueFeatures

ACTOR_INPUTS = ("value", "state", "task")


@dataclass(frozen=True)
class ActorCriticConfig:
    """The thesis gives no values; these are ours, chosen on the pilot runs."""

    #: Critic step size, divided by the number of active state features.
    alpha_v: float = 0.1
    #: Actor step size, divided by the number of active value features.
    alpha_pi: float = 0.1
    lam: float = 0.9
    gamma: float = 1.0
    #: Range of the critic value the actor tiles (values outside are clipped).
    value_low: float = -2.0
    value_high: float = 0.5
    value_tiles: int = 10
    value_tilings: int = 8
    #: The critic's traces: "accumulating" (the thesis) or "replacing" (a
    #: state repeated while the agent waits is then not blamed many times
    #: over for one press). The actor's stay accumulating.
    traces: str = "accumulating"
    #: What the actor's softmax is linear in: "value" (the thesis: the
    #: critic's value, tiled), "state" (the state features, the textbook
    #: actor-critic) or "task" (the state features but the face's: a face
    #: agent's face then enters only through the critic's TD error).
    actor_input: str = "value"
    #: The face actor-critic with ``face_say=told``, while the face has its
    #: say: the TD error its actor follows. "full": its own critic's, over the
    #: face too; "shared": the mean of that and the task-only critic's. (A
    #: critic that sees annoyance coming in the face expects the press, so
    #: the action that drew it goes unblamed; the task-only critic is
    #: surprised by it: with "full", users annoyed by dwelling kept a face-ac
    #: at the station until the step limit.)
    blame: str = "full"

    def __post_init__(self) -> None:
        check_learner_settings(self)
        if self.blame not in ("full", "shared"):
            raise ValueError(f"blame must be 'full' or 'shared', got {self.blame!r}")
        if self.traces not in ("accumulating", "replacing"):
            raise ValueError(f"traces must be 'accumulating' or 'replacing', got {self.traces!r}")
        if self.actor_input not in ACTOR_INPUTS:
            raise ValueError(f"actor_input must be one of {', '.join(ACTOR_INPUTS)}, got {self.actor_input!r}")


def without_face(x: np.ndarray, face_size: int) -> np.ndarray:
    """Active features ``x`` without the face's (the first ``face_size``), renumbered from 0."""
    return x[x >= face_size] - face_size if face_size else x


class ActorCriticAgent:
    kind = "actor-critic"

    def __init__(self, n_features: int, n_actions: int, config: ActorCriticConfig | None = None,
                 rng: np.random.Generator | None = None, face_size: int = 0) -> None:
        self.config = c = config or ActorCriticConfig()
        self.n_features = n_features
        self.n_actions = n_actions
        self.rng = rng if rng is not None else np.random.default_rng()
        self.critic = TracedWeights(n_features, 1, c.gamma * c.lam, replacing=c.traces == "replacing")
        self.value_features = ValueFeatures(c.value_low, c.value_high, c.value_tiles, c.value_tilings)
        self._sees_state = c.actor_input != "value"
        #: The features the actor leaves out (the face's, which come first):
        #: with actor_input="task", ``face_size``; else none.
        self._actor_skip = face_size if c.actor_input == "task" else 0
        self.theta = np.zeros((n_actions, n_features - self._actor_skip if self._sees_state
                               else self.value_features.size))
        self.theta_trace = np.zeros_like(self.theta)
        self._at: np.ndarray | None = None  # where the last state's critic weights are
        self._grad: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None
        self.last = StepValues()

    def policy(self, value: float, mask, x: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(available actions, their probabilities, the actor's active
        features); ``x``, the state's features, if the actor sees them."""
        actions = available_actions(mask)
        if actions[-1] >= self.n_actions:
            raise ValueError(f"action mask has {len(mask)} entries, expected {self.n_actions}")
        psi = without_face(x, self._actor_skip) if self._sees_state else self.value_features(value)
        prefs = self.theta[actions[:, None], psi[None, :]].sum(axis=1)
        prefs -= prefs.max()
        p = np.exp(prefs)
        p /= p.sum()
        return actions, p, psi

    def _act(self, x: np.ndarray, at: np.ndarray, v: float, mask) -> int:
        actions, p, psi = self.policy(v, mask, x)
        i = int(np.searchsorted(np.cumsum(p), self.rng.random() * p.sum(), side="right"))
        i = min(i, actions.size - 1)
        # ∇θ log π(A|S) = ψ(S) ⊗ (1[b = A] − π(b|S)) over the available b
        coeff = -p
        coeff[i] += 1.0
        self._grad = (actions, psi, coeff)
        self._at = at
        self.last.value = v
        return int(actions[i])

    def start(self, x: np.ndarray, mask) -> int:
        x = check_features(x, self.n_features)
        at = self.critic.positions(x)
        self.last = StepValues()
        return self._act(x, at, self.critic.value(at), mask)

    def step(self, reward: float, x: np.ndarray, mask) -> int:
        x = check_features(x, self.n_features)
        at = self.critic.positions(x)
        self._learn(reward + self.config.gamma * self.critic.value(at))
        # the actor sees v(S') after the critic's update, as in Algorithm 5
        return self._act(x, at, self.critic.value(at), mask)

    def end(self, reward: float) -> None:
        self._learn(reward)
        self._forget()

    def truncate(self, reward: float, x: np.ndarray, mask) -> None:
        """The step limit cut the episode off in S', which is not terminal:
        learn from r + γv(S') as a step does, then forget the traces."""
        self.step(reward, x, mask)
        self._forget()

    def _forget(self) -> None:
        self.critic.clear_traces()
        self.theta_trace[:] = 0.0
        self._at = None
        self.last.value = 0.0

    def _learn(self, target: float) -> None:
        self._learn_from(target)

    def _learn_from(self, target: float, actor_delta=None) -> None:
        """The critic learns from ``target``; the actor from its TD error,
        or from ``actor_delta(δ)``."""
        if self._at is None:
            raise RuntimeError("step() or end() called before start()")
        c = self.config
        delta = self.critic.td_update(self._at, target, c.alpha_v / self.critic.norm(self._at))
        actions, psi, coeff = self._grad
        self.theta_trace *= c.gamma * c.lam
        self.theta_trace[actions[:, None], psi[None, :]] += coeff[:, None]
        self.theta += (c.alpha_pi / psi.size * (delta if actor_delta is None else actor_delta(delta))) \
            * self.theta_trace
        self.last.td_error = float(delta)


class EarnedFaceActorCritic(ActorCriticAgent):
    """A face actor-critic whose face has to earn its say (``face_say=told``).

    Two critics on the same steps: the agent's own, over all its features,
    and one over the features without the face (what task-ac's critic
    sees). The actor follows ``say·δ_full + (1 − say)·δ_task`` (with
    ``blame="shared"``, δ_full's place is taken by ``(δ_full + δ_task)/2``), ``say``
    from ``judge`` (``FaceEvidence``): with a face that has told the grip at
    no step, it learns as task-ac would. With ``actor_input="task"`` the
    actor never sees the face, so the agent is then task-ac (its wait aside,
    which the same say ends: ``WaitForFace``)."""

    def __init__(self, n_features: int, n_actions: int, face_size: int, judge,
                 config: ActorCriticConfig | None = None, rng: np.random.Generator | None = None) -> None:
        super().__init__(n_features, n_actions, config, rng, face_size=face_size)
        c = self.config
        self.task_critic = TracedWeights(n_features - face_size, 1, c.gamma * c.lam,
                                         replacing=c.traces == "replacing")
        self._face_size = face_size
        self._task_at: np.ndarray | None = None
        self.judge = judge

    @property
    def say(self) -> float:
        return self.judge.say

    def start(self, x: np.ndarray, mask) -> int:
        x = check_features(x, self.n_features)
        self._task_at = self.task_critic.positions(without_face(x, self._face_size))
        return super().start(x, mask)

    def step(self, reward: float, x: np.ndarray, mask) -> int:
        x = check_features(x, self.n_features)
        at, task_at = self.critic.positions(x), self.task_critic.positions(without_face(x, self._face_size))
        g = self.config.gamma
        self._learn(reward + g * self.critic.value(at), reward + g * self.task_critic.value(task_at))
        self._task_at = task_at
        return self._act(x, at, self.critic.value(at), mask)

    def end(self, reward: float) -> None:
        self._learn(reward, reward)
        self._forget()

    def _forget(self) -> None:
        self.task_critic.clear_traces()
        self._task_at = None
        super()._forget()

    def _learn(self, target: float, task_target: float | None = None) -> None:
        if self._task_at is None:
            raise RuntimeError("step() or end() called before start()")
        c = self.config
        say = self.say
        delta_task = self.task_critic.td_update(self._task_at, task_target,
                                                c.alpha_v / self.task_critic.norm(self._task_at))
        if c.blame == "shared":
            self._learn_from(target, lambda delta: say * 0.5 * (delta + delta_task) + (1.0 - say) * delta_task)
        else:
            self._learn_from(target, lambda delta: say * delta + (1.0 - say) * delta_task)
