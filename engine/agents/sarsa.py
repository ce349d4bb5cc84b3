"""Sarsa(λ) with accumulating traces and linear function approximation
(Algorithm 4 of the thesis; Algorithm 2 with face features as the state)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from engine.agents.base import StepValues, available_actions, check_features, epsilon_greedy
from engine.agents.traces import TracedWeights


@dataclass(frozen=True)
class SarsaConfig:
    """The thesis gives no values; these are ours, chosen on the pilot runs."""

    #: Step size, divided by the number of active features each step.
    alpha: float = 0.1
    lam: float = 0.9
    #: 1: the task is undiscounted and episodic.
    gamma: float = 1.0
    epsilon: float = 0.05
    #: Initial value of every weight.
    init: float = 0.0


class SarsaAgent:
    """Q(s, a) = w_a · x(s): one weight row per action over the state features."""

    kind = "sarsa"

    def __init__(self, n_features: int, n_actions: int, config: SarsaConfig | None = None,
                 rng: np.random.Generator | None = None) -> None:
        self.config = config or SarsaConfig()
        self.n_features = n_features
        self.n_actions = n_actions
        self.rng = rng if rng is not None else np.random.default_rng()
        c = self.config
        self.w = TracedWeights(n_features * n_actions, c.gamma * c.lam, c.init)
        self._row = (np.arange(n_actions) * n_features)[:, None]
        self._sa: np.ndarray | None = None  # active indices of the last (s, a)
        self.last = StepValues()

    def q_values(self, x: np.ndarray) -> np.ndarray:
        return self.w.values(x[None, :] + self._row)

    def _choose(self, x: np.ndarray, mask) -> tuple[int, float]:
        x = check_features(x, self.n_features)
        actions = available_actions(mask)
        if actions[-1] >= self.n_actions:
            raise ValueError(f"action mask has {len(mask)} entries, expected {self.n_actions}")
        q = self.q_values(x)
        a = epsilon_greedy(q, actions, self.config.epsilon, self.rng)
        self._next_sa = x + a * self.n_features
        return a, float(q[a])

    def start(self, x: np.ndarray, mask) -> int:
        a, q = self._choose(x, mask)
        self._sa = self._next_sa
        self.last = StepValues(value=q, td_error=0.0)
        return a

    def step(self, reward: float, x: np.ndarray, mask) -> int:
        a, q_next = self._choose(x, mask)
        self._learn(reward + self.config.gamma * q_next)
        self._sa = self._next_sa
        # the value plotted is Q(S', A') after the update, what the agent now expects
        self.last.value = self.w.value(self._sa)
        return a

    def end(self, reward: float) -> None:
        self._learn(reward)
        self._sa = None
        self.w.clear_traces()
        self.last.value = 0.0

    def _learn(self, target: float) -> None:
        if self._sa is None:
            raise RuntimeError("step() or end() called before start()")
        delta = target - self.w.value(self._sa)
        self.w.update(self._sa, self.config.alpha / self._sa.size * delta)
        self.last.td_error = float(delta)
