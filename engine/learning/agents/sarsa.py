"""Sarsa(λ) with linear function approximation and accumulating traces (the
thesis) or replacing ones: Algorithm 4 of the thesis; Algorithm 2 with face
features as the state."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .base import StepValues, available_actions, check_features, check_learner_settings, epsilon_greedy
from .traces import TracedWeights


@dataclass(frozen=True)
class SarsaConfig:
    """The thesis gives no values; these are ours, chosen on the pilot runs."""

    #: Step size, divided by the number of active features each step.
    alpha: float = 0.1
    lam: float = 0.9
    #: 1: the task is undiscounted and episodic.
    gamma: float = 1.0
    epsilon: float = 0.05
    #: "accumulating" (the thesis) or "replacing" traces.
    traces: str = "accumulating"

    def __post_init__(self) -> None:
        check_learner_settings(self)
        if self.traces not in ("accumulating", "replacing"):
            raise ValueError(f"traces must be 'accumulating' or 'replacing', got {self.traces!r}")


class SarsaAgent:
    """Q(s, a) = w_a · x(s): one weight column per action over the state
    features, so ψ(s, a) is x(s) in action a's block."""

    kind = "sarsa"

    def __init__(self, n_features: int, n_actions: int, config: SarsaConfig | None = None,
                 rng: np.random.Generator | None = None,
                 parts: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        self.config = c = config or SarsaConfig()
        self.n_features = n_features
        self.n_actions = n_actions
        self.rng = rng if rng is not None else np.random.default_rng()
        self.w = TracedWeights(n_features, n_actions, c.gamma * c.lam, replacing=c.traces == "replacing")
        self._sa: np.ndarray | None = None  # where the last (s, a)'s weights are
        #: Each feature's part and each part's step
        #: size: a feature's step is its part's over the active features of
        #: that part, so each part learns as fast as it would alone (the
        #: task's one-hots in a face agent as fast as in the task agent).
        if parts is not None:
            parts, rates = parts
            if np.shape(parts) != (n_features,):
                raise ValueError(f"parts: expected one part index per feature ({n_features}), "
                                 f"got shape {np.shape(parts)}")
            self._parts, self._rates = np.asarray(parts, dtype=np.int64), np.asarray(rates, dtype=float)
        else:
            self._parts = self._rates = None
        self.last = StepValues()

    def q_values(self, x: np.ndarray) -> np.ndarray:
        return self.w.values(x)

    def _choose(self, x: np.ndarray, mask) -> tuple[int, float]:
        actions = available_actions(mask)
        if actions[-1] >= self.n_actions or len(mask) != self.n_actions:
            raise ValueError(f"action mask has {len(mask)} entries, expected {self.n_actions}")
        q = self.w.values(x)
        a = epsilon_greedy(q, actions, self.config.epsilon, self.rng)
        return a, float(q[a])

    def start(self, x: np.ndarray, mask) -> int:
        return self._start(check_features(x, self.n_features), mask)

    def step(self, reward: float, x: np.ndarray, mask) -> int:
        return self._step(reward, check_features(x, self.n_features), mask)

    def _start(self, x: np.ndarray, mask) -> int:
        """``start`` for features already checked."""
        a, q = self._choose(x, mask)
        self._sa = self.w.positions(x, a)
        self._alpha = self._step_size(x, self._sa)
        self.last = StepValues(value=q, td_error=0.0)
        return a

    def _step(self, reward: float, x: np.ndarray, mask) -> int:
        """``step`` for features already checked."""
        a, q_next = self._choose(x, mask)
        self._learn(reward + self.config.gamma * q_next)
        self._sa = self.w.positions(x, a)
        self._alpha = self._step_size(x, self._sa)
        # plotted: Q(S', A') as the agent chose A' (before this step's update)
        self.last.value = q_next
        return a

    def end(self, reward: float) -> None:
        self._learn(reward)
        self._forget()

    def truncate(self, reward: float, x: np.ndarray, mask) -> None:
        """The step limit cut the episode off in S', which is not terminal: learn
        from r + γQ(S', A') as a step does, then forget the trace. (Ending it
        as if terminal would tell the agent that dithering until the limit
        leads to a value of 0: Pardo et al., "Time limits in RL", 2018.)"""
        self.step(reward, x, mask)
        self._forget()

    def _forget(self) -> None:
        self._sa = None
        self.w.clear_traces()
        self.last.value = 0.0

    def _step_size(self, x: np.ndarray, sa) -> float | np.ndarray:
        """α over the active features (with ``parts``: per feature, its part's over its part's)."""
        if self._parts is None:
            return self.config.alpha / self.w.norm(sa)
        part = self._parts[x]
        return self._rates[part] / np.bincount(part)[part]

    def _learn(self, target: float) -> None:
        if self._sa is None:
            raise RuntimeError("step() or end() called before start()")
        self.last.td_error = self.w.td_update(self._sa, target, self._alpha)


class SarsaWithCritic(SarsaAgent):
    """Sarsa(λ) that also learns a state-value critic v(s) = u·x(s) by TD(λ)
    on the reward. With ``shaping`` it learns its action values from
    r + γv(S') − v(S): potential-based shaping (Ng, Harada & Russell, 1999),
    which leaves the best policy as it is. A critic handed over from another
    task (chapter 6's transfer) then tells a fresh agent at once what the
    user's face means, while its own values still come from its task's
    rewards. ``critic_config`` supplies the critic's step size, λ and traces;
    ``skip`` = (start, size), a block of features the critic does not see
    (the task's one-hots: it then sees only what means the same in any task,
    and carries to a session with other grips or objects)."""

    def __init__(self, n_features: int, n_actions: int, config: SarsaConfig | None = None,
                 critic_config=None, rng: np.random.Generator | None = None, shaping: bool = True,
                 skip: tuple[int, int] | None = None,
                 parts: tuple[np.ndarray, np.ndarray] | None = None) -> None:
        from .actor_critic import ActorCriticConfig

        super().__init__(n_features, n_actions, config, rng, parts=parts)
        self.shaping = shaping
        self.critic_config = cc = critic_config or ActorCriticConfig()
        self._skip = skip
        critic_size = n_features - (skip[1] if skip else 0)
        self.critic = TracedWeights(critic_size, 1, cc.gamma * cc.lam, replacing=cc.traces == "replacing")
        self._critic_at: np.ndarray | None = None
        self._potential = 0.0  # v(S) of the last state

    def start(self, x: np.ndarray, mask) -> int:
        x = check_features(x, self.n_features)
        self._critic_at = self.critic.positions(self._critic_view(x))
        self._potential = self.critic.value(self._critic_at)
        return self._start(x, mask)

    def step(self, reward: float, x: np.ndarray, mask) -> int:
        x = check_features(x, self.n_features)
        at = self.critic.positions(self._critic_view(x))
        v_next = self.critic.value(at)
        shaped = reward + self.config.gamma * v_next - self._potential if self.shaping else reward
        self._learn_critic(reward + self.critic_config.gamma * v_next)
        self._critic_at = at
        self._potential = self.critic.value(at)
        return self._step(shaped, x, mask)

    def end(self, reward: float) -> None:
        shaped = reward - self._potential if self.shaping else reward
        self._learn_critic(reward)
        super().end(shaped)

    def _forget(self) -> None:
        self.critic.clear_traces()
        super()._forget()

    def _critic_view(self, x: np.ndarray) -> np.ndarray:
        if self._skip is None:
            return x
        start, size = self._skip
        kept = x[(x < start) | (x >= start + size)]
        return np.where(kept >= start, kept - size, kept)

    def _learn_critic(self, target: float) -> None:
        if self._critic_at is None:
            raise RuntimeError("step() or end() called before start()")
        self.critic.td_update(self._critic_at, target, self.critic_config.alpha_v / self.critic.norm(self._critic_at))


class EarnedFaceSarsa(SarsaWithCritic):
    """A face agent whose face has to earn its say, for one user.

    Two Sarsa(λ) learners on the same steps: the agent's own, over all its
    features (the face, the task's one-hots, its history), and one over the
    features without the face (what the task agent sees). It acts on
    ``(1 − say)·Q_task + say·Q_full``, ``say`` from ``judge``
    (``face_say.FaceForecast``: whether the face forecasts this user's
    presses better than the task features alone; or ``FaceEvidence``:
    whether it has told the grip at all). With a face that says
    nothing the agent is the task agent, exploring at ``task_epsilon`` (None:
    its own ``epsilon``) as the task agent does; with one that tells, the face agent."""

    def __init__(self, n_features: int, n_actions: int, face_size: int, judge, config: SarsaConfig | None = None,
                 critic_config=None, rng: np.random.Generator | None = None, shaping: bool = False,
                 skip: tuple[int, int] | None = None,
                 parts: tuple[np.ndarray, np.ndarray] | None = None, task_epsilon: float | None = None) -> None:
        super().__init__(n_features, n_actions, config, critic_config, rng, shaping=shaping, skip=skip, parts=parts)
        c = self.config
        self.task_epsilon = c.epsilon if task_epsilon is None else task_epsilon
        self.task_view = TracedWeights(n_features, n_actions, c.gamma * c.lam, replacing=c.traces == "replacing")
        self._face_size = face_size
        self._task_sa: np.ndarray | None = None
        self.judge = judge

    @property
    def say(self) -> float:
        return self.judge.say

    def _choose(self, x: np.ndarray, mask) -> tuple[int, float]:
        actions = available_actions(mask)
        if actions[-1] >= self.n_actions or len(mask) != self.n_actions:
            raise ValueError(f"action mask has {len(mask)} entries, expected {self.n_actions}")
        say = self.say
        self._task_x_now = task_x = self._task_x(x)
        self._q_full, self._q_task = q_full, q_task = self.w.values(x), self.task_view.values(task_x)
        q = say * q_full + (1.0 - say) * q_task
        a = epsilon_greedy(q, actions, say * self.config.epsilon + (1.0 - say) * self.task_epsilon, self.rng)
        return a, float(q[a])

    def _task_x(self, x: np.ndarray) -> np.ndarray:
        return x[x >= self._face_size]

    def _start(self, x: np.ndarray, mask) -> int:
        a = super()._start(x, mask)
        self._task_sa = self.task_view.positions(self._task_x_now, a)
        return a

    def _step(self, reward: float, x: np.ndarray, mask) -> int:
        a, q_next = self._choose(x, mask)  # each learner's Q(S', ·), read once for acting and for its target
        self._learn_both(reward + self.config.gamma * self._q_full[a], reward + self.config.gamma * self._q_task[a])
        task_at = self.task_view.positions(self._task_x_now, a)
        self._sa = self.w.positions(x, a)
        self._alpha = self._step_size(x, self._sa)
        self._task_sa = task_at
        self.last.value = q_next
        return a

    def end(self, reward: float) -> None:
        self._learn_critic(reward)
        self._learn_both(reward, reward)
        self._forget()

    def _forget(self) -> None:
        self.task_view.clear_traces()
        self._task_sa = None
        super()._forget()

    def _learn_both(self, target: float, task_target: float) -> None:
        if self._sa is None or self._task_sa is None:
            raise RuntimeError("step() or end() called before start()")
        self.last.td_error = self.w.td_update(self._sa, target, self._alpha)
        self.task_view.td_update(self._task_sa, task_target, self.config.alpha / max(self.task_view.norm(self._task_sa), 1))
