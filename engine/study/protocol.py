"""The protocol lock: the analysis plan a study is made with (its measures,
tests, planned number of participants and stopping rule, from the
config's ``[plan]`` with defaults), written by ``study new`` to
``protocol.json`` with the config's SHA-256, its own SHA-256 kept in
``study.json``; and where the data deviate from it, for the report."""

from __future__ import annotations

from dataclasses import dataclass

from ..errors import ConfigError

PROTOCOL_FORMAT = "facevalue-study-protocol/1"
#: The planned N when the config gives none: at least this many participants...
DEFAULT_PARTICIPANTS = 12
DEFAULT_STOPPING_RULE = ("stop when the planned number of participants have completed every session; "
                         "no interim analysis, no stopping early for an effect")
DEFAULT_ALPHA = 0.05


@dataclass(frozen=True)
class Plan:
    """``participants``: the planned N (participants with every session
    complete); ``measures``: the planned comparisons' measures, in order."""

    participants: int
    stopping_rule: str
    measures: tuple[str, ...]
    alpha: float

    def to_json(self, conditions: int) -> dict:
        return {
            "participants": self.participants, "stopping_rule": self.stopping_rule, "measures": list(self.measures),
            "alpha": self.alpha,
            "tests": ["paired t-test (two-sided)", "Wilcoxon signed-rank test (two-sided)",
                      "mean difference with its t-based 95% confidence interval", "d_z",
                      *(["Friedman's test over the conditions",
                         "Holm's correction of each measure's p-values over the pairs of conditions"]
                        if conditions >= 3 else []),
                      "order effect: each session against each other"
                      + (", Friedman's test over the places in the order" if conditions >= 3 else "")],
        }


def parse_plan(table, available: tuple[str, ...], rows: int) -> Plan:
    """The config's ``[plan]`` (``None``: absent), checked. ``available``: the
    measures this study reports; ``rows``: its Latin square's rows (the
    default N is the smallest multiple of them from 12 up, so that every
    order is used as often)."""
    import math

    table = {} if table is None else table
    if not isinstance(table, dict):
        raise ConfigError("plan", f"is {table!r}: expected a table [plan]")
    known = ("participants", "stopping_rule", "measures", "alpha")
    for key in table:
        if key not in known:
            raise ConfigError(f"plan.{key}", f": not a setting; expected one of {', '.join(known)}")
    participants = table.get("participants", rows * math.ceil(DEFAULT_PARTICIPANTS / rows))
    if type(participants) is not int or not 2 <= participants <= 10000:
        raise ConfigError("plan.participants", f"is {participants!r}: expected a whole number of participants "
                          "from 2 to 10000")
    rule = table.get("stopping_rule", DEFAULT_STOPPING_RULE)
    if not isinstance(rule, str) or not rule.strip():
        raise ConfigError("plan.stopping_rule", f"is {rule!r}: expected the rule in words")
    measures = table.get("measures", list(available))
    if not isinstance(measures, list) or not measures or not all(isinstance(m, str) for m in measures):
        raise ConfigError("plan.measures", f"is {measures!r}: expected a list of measures such as "
                          '["total_steps", "presses"]')
    for m in measures:
        if m not in available:
            raise ConfigError("plan.measures", f"has {m!r}: expected measures of this study, of "
                              f"{', '.join(available)}")
    if len(set(measures)) != len(measures):
        raise ConfigError("plan.measures", f"is {measures!r}: expected each measure once")
    alpha = table.get("alpha", DEFAULT_ALPHA)
    if type(alpha) not in (int, float) or not 0 < alpha < 1:
        raise ConfigError("plan.alpha", f"is {alpha!r}: expected a significance level between 0 and 1, such as 0.05")
    return Plan(participants, " ".join(rule.split()), tuple(measures), float(alpha))


def protocol(config, config_sha256: str, created: float) -> dict:
    """What ``protocol.json`` holds."""
    return {"format": PROTOCOL_FORMAT, "config_sha256": config_sha256, "created": created,
            "conditions": len(config.conditions), "episodes": config.episodes,
            "plan": config.plan.to_json(len(config.conditions))}


def deviations(plan: dict, enrolled: int, complete: int, measures: list[str]) -> list[str]:
    """Where the data deviate from ``plan`` (protocol.json's): more
    participants than planned, measures reported that it does not name."""
    out = []
    planned = plan["participants"]
    if complete > planned:
        out.append(f"{complete} participants completed every session, more than the {planned} planned")
    elif enrolled > planned:
        out.append(f"{enrolled} participants enrolled, more than the {planned} planned")
    extra = [m for m in measures if m not in plan["measures"]]
    if extra:
        out.append(f"not in the plan (exploratory): {', '.join(extra)}")
    return out
