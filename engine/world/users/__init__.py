"""Simulated users and the named populations they are drawn from.

``make_population(name, n, seed)`` gives ``n`` users, each reproducible from
(population, index, seed). Users differ in their face, their cues (what they
do when pleased and when annoyed, and how strongly), their timing and their
nuisances; no agent knows any of it.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from engine.world.users.user import SimulatedUser, UserConfig, View, user_seed

__all__ = ["POPULATIONS", "SimulatedUser", "UserConfig", "View", "make_population", "make_user"]

#: Cue styles: (pleased, annoyed) action units with weights.
STYLES: dict[str, tuple[dict[str, float], dict[str, float]]] = {
    "expressive": ({"smile": 1.0, "brow_raise": 0.3}, {"brow_lower": 1.0, "frown_mouth": 0.7}),
    "brows-only": ({"brow_raise": 1.0}, {"brow_lower": 1.0}),
    "mouth-only": ({"smile": 1.0}, {"lip_press": 1.0, "frown_mouth": 0.4}),
    # the opposite of what a designer would assume: a tight smile when annoyed
    "tight-smile": ({"brow_raise": 0.6, "mouth_open": 0.2}, {"smile": 0.6, "lip_press": 0.8}),
    "squinter": ({"smile": 0.5}, {"squint": 1.0, "brow_lower": 0.5}),
}


def _clean(rng: np.random.Generator) -> UserConfig:
    pleased, annoyed = STYLES[list(STYLES)[rng.integers(len(STYLES))]]
    return UserConfig(pleased=pleased, annoyed=annoyed, amplitude=float(rng.uniform(0.04, 0.08)),
                      face_delay=0, press_delay=0, onset=1.0, press_chance=1.0, cancel_on_correction=1.0)


def _default(rng: np.random.Generator) -> UserConfig:
    """As messy as real faces: late reactions, head motion, idle expressions,
    blinks, habituation, subtle users, missed and late presses, drift."""
    pleased, annoyed = STYLES[list(STYLES)[rng.integers(len(STYLES))]]
    subtle = rng.random() < 0.25
    return UserConfig(
        pleased=pleased,
        annoyed=annoyed,
        # the main point's movement, in inter-ocular distances (real: ~0.05)
        amplitude=float(rng.uniform(0.025, 0.04) if subtle else rng.uniform(0.04, 0.08)),
        onset=float(rng.uniform(0.4, 0.8)),
        habituation_steps=float(rng.choice([0.0, 400.0, 800.0])),
        habituation_floor=float(rng.uniform(0.4, 0.7)),
        face_delay=int(rng.integers(1, 4)),  # 0.3–0.9 s
        press_delay=int(rng.integers(1, 4)),
        landmark_noise_px=float(rng.uniform(0.5, 1.5)),
        head_shift_px=float(rng.uniform(1.0, 4.0)),
        head_scale=float(rng.uniform(0.005, 0.02)),
        head_roll=float(rng.uniform(0.005, 0.02)),
        blink_rate=float(rng.uniform(0.03, 0.1)),
        idle_rate=float(rng.uniform(0.02, 0.06)),
        press_chance=float(rng.uniform(0.6, 0.95)),
        cancel_on_correction=float(rng.uniform(0.6, 0.95)),
        station_patience=int(rng.integers(5, 9)),
        vigilance_drift=float(rng.uniform(0.0, 0.4)),
    )


POPULATIONS = {"default": _default, "clean": _clean}


def make_user(population: str, index: int, seed: int, **overrides) -> SimulatedUser:
    if population not in POPULATIONS:
        raise ValueError(f"unknown population {population!r}: expected one of {', '.join(POPULATIONS)}")
    ss = user_seed(population, index, seed)
    config_ss, user_ss = ss.spawn(2)
    config = POPULATIONS[population](np.random.default_rng(config_ss))
    if overrides:
        config = replace(config, **overrides)
    return SimulatedUser(config, user_ss, name=f"{population}-{index}")


def make_population(population: str, n: int, seed: int, **overrides) -> list[SimulatedUser]:
    return [make_user(population, i, seed, **overrides) for i in range(n)]
