"""Named agent settings: ``thesis``, the thesis' agents as written;
``tuned``, each kind's settings chosen by the worst of several user
populations, with a wait learned per user; ``tuned-fixed-wait``, the same
with the fixed wait it had before; ``tuned-on-default``, as chosen on the
default population alone before that; and ``set_option``, one setting
changed from text (``--set KEY=VALUE``)."""

from __future__ import annotations

import dataclasses
from dataclasses import replace

from ..errors import ConfigError
from .agents.actor_critic import ActorCriticConfig
from .agents.config import AgentConfig
from .agents.sarsa import SarsaConfig
from .features import FaceFeatureConfig
from ..names import sees_face

#: Named settings, compared side by side in the pilot runs, per kind of
#: agent: ``thesis`` is the thesis' agent as written (the same for both
#: kinds); ``tuned`` is each kind's best measured settings (infinite
#: objects, 4 grips), so neither side of a comparison is handicapped: both get relative grips and their own history; the face
#: agents get face features that survive landmark noise (the user's own
#: expression basis, lightly smoothed) and the waiting rule (which only slows
#: an agent that cannot see a face).
_TUNED_SARSA = SarsaConfig(epsilon=0.01, traces="replacing")
#: The textbook actor, linear in the state: its softmax over the value alone
#: (the thesis') could not tell a frown from being far from the station.
_TUNED_AC = ActorCriticConfig(traces="replacing", actor_input="state", alpha_pi=0.3)
#: Chosen on the ``default`` population alone (infinite objects, 4 grips),
#: before issue 13: kept so that what the robust choice changed can be
#: measured against it (``--variant tuned-on-default``).
_TUNED_ON_DEFAULT = {
    "face": AgentConfig(
        sarsa=replace(_TUNED_SARSA, epsilon=0.02),
        face=FaceFeatureConfig(align_eyes=True, tiling="pca", tiles=3, tilings=8, smoothing=0.6),
        actor_critic=_TUNED_AC, relative_grips=True, history=6, wait_steps=4, task_features=True,
        # a critic learned beside Sarsa, which 's' saves and --load-critic carries to
        # another session (it does not change what Sarsa learns)
        sarsa_critic="beside",
    ),
    "task": AgentConfig(sarsa=_TUNED_SARSA, actor_critic=_TUNED_AC, relative_grips=True, history=6),
}
#: Chosen by the worst of five populations (issue 13's first rule): the
#: face's tiles learn at their own step size, so the task's features learn as
#: fast as in the task agent and a face that says little costs less. Its
#: wait is fixed; ``tuned``'s is learned per user.
_TUNED_FIXED_WAIT = {"face": replace(_TUNED_ON_DEFAULT["face"], face_alpha=0.05), "task": _TUNED_ON_DEFAULT["task"]}
VARIANTS: dict[str, dict[str, AgentConfig]] = {
    "thesis": {"face": AgentConfig(), "task": AgentConfig()},
    # chosen by the worst of the populations, five development seeds pooled
    # (README, "Face valuing on users it was not tuned on"): on top of
    # tuned-fixed-wait, the wait is learned for each user
    "tuned": {"face": replace(_TUNED_FIXED_WAIT["face"], adapt_to_face="wait"), "task": _TUNED_FIXED_WAIT["task"]},
    "tuned-fixed-wait": _TUNED_FIXED_WAIT,
    "tuned-on-default": _TUNED_ON_DEFAULT,
}


def variant(name: str, agent: str = "face-sarsa", **changes) -> AgentConfig:
    """The settings of variant ``name`` for the agent called ``agent``."""
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}: expected one of {', '.join(VARIANTS)}")
    return replace(VARIANTS[name]["face" if sees_face(agent) else "task"], **changes)


def set_option(config: AgentConfig, key: str, text: str) -> AgentConfig:
    """``config`` with one setting changed from text: ``wait_steps=0``,
    ``sarsa.lam=0.9``, ``face.tiling=points`` (for measured ablations).
    A bad key or value raises a ``ConfigError`` about the field ``set``."""
    path = key.split(".")
    if len(path) > 2:
        raise ConfigError("set", f"{key}: expected FIELD or PART.FIELD (part: sarsa, actor_critic, face)")
    outer = config
    inner = getattr(config, path[0], None) if len(path) == 2 else None
    target = inner if len(path) == 2 else outer
    if target is None or not dataclasses.is_dataclass(target):
        raise ConfigError("set", f"{key}: no part {path[0]!r}; expected sarsa, actor_critic or face")
    names = {f.name for f in dataclasses.fields(target)}
    if path[-1] not in names:
        raise ConfigError("set", f"{key}: no setting {path[-1]!r}; expected one of {', '.join(sorted(names))}")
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
        raise ConfigError("set", f"{key}={text}: expected {kind} like {current!r}") from None
    try:
        changed = replace(target, **{path[-1]: value})
    except ValueError as error:  # the settings' own checks
        raise ConfigError("set", f"{key}={text}: {error}") from None
    return replace(outer, **{path[0]: changed}) if len(path) == 2 else changed
