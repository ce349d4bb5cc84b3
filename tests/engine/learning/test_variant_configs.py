"""Every variant's settings, pinned: ``variant_configs.json`` holds, for
each variant and agent, every field of the ``AgentConfig`` the code built
before the variants became data files (engine/learning/variants/*.toml).
Any change to what a variant is fails here.

Options retired since (docs/results/retired-options.md) are no longer
fields: for them the test checks only that every variant had them at
their default, so their removal changed no variant; the remaining fields
must all be equal. Options added since are pinned in ``ADDED`` at the value
that keeps each variant what it was."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import pytest

from facevalue.engine.learning.variants import VARIANTS, variant

PINNED = json.loads((Path(__file__).parent / "variant_configs.json").read_text())
AGENTS = ("face-sarsa", "task-sarsa", "face-ac", "task-ac")
#: Fields removed with the options they held, and the default each had.
RETIRED: dict[str, object] = {
    "wait_ends_on_press": False,
    "sarsa.init": 0.0,
    "face.baseline": 0.0,
    "face.baseline_range": 0.25,
    "face.linear_scale": 0.05,
}
#: Fields added since, each at the value that changes nothing (its default),
#: for the variants pinned here; a new variant may set them.
ADDED: dict[str, object] = {
    "face_say": "full",
    "wait_carry": False,
    # 2026-12-21: the face actor-critic's actor followed its full critic's TD error
    "actor_critic.blame": "full",
    # 2026-12-21: the face alone (issue 25's modalities)
    "modalities": "face",
    "modality_alpha": 0.0,
    # 2026-12-21: a lost say regained by the margin it is kept by (issue 24)
    "say_regain": 0.0,
    "say_epsilon": 0.0,
    # 2026-12-22: no wait for a face that tells too little to shorten it, with a user who presses on
    # the first step away (issue 24; tuned sets it)
    "wait_finger": False,
}


def _flat(config) -> dict:
    out = {}
    for key, value in dataclasses.asdict(config).items():
        if isinstance(value, dict):
            out |= {f"{key}.{k}": list(v) if isinstance(v, tuple) else v for k, v in value.items()}
        else:
            out[key] = value
    return out


def test_the_pinned_variants_are_the_variants():
    assert sorted(PINNED) == sorted(VARIANTS)


@pytest.mark.parametrize("agent", AGENTS)
@pytest.mark.parametrize("name", sorted(PINNED))
def test_each_variant_is_what_it_was(name, agent):
    pinned, now = PINNED[name][agent], _flat(variant(name, agent))
    assert sorted(set(pinned) - set(now)) == sorted(set(pinned) & set(RETIRED)), "a field went without being retired"
    assert set(now) - set(pinned) == set(ADDED) - set(pinned), \
        "a new field: pin its value in ADDED (and say why it changes no variant)"
    # a variant that sets an added field has it pinned with its own settings
    assert ADDED | {key: value for key, value in pinned.items() if key in now} == now
    # a retired option was at its default in every variant: removing it changed none
    assert {key: pinned[key] for key in RETIRED} == RETIRED
