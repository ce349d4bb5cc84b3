"""The study report's comparisons: ``paired_comparison`` with each side's
mean, and their JSON form (an undefined statistic is null)."""

from __future__ import annotations

import json
import math

from facevalue.engine.experiments.json_form import json_ready
from facevalue.engine.experiments.statistics import paired_comparison
from facevalue.engine.study.analysis import Comparison, _compare


def _pairs(a: list[int], b: list[int]) -> list[tuple[dict, dict]]:
    return [({"presses": x}, {"presses": y}) for x, y in zip(a, b)]


def test_a_comparison_is_the_paired_comparison_with_each_sides_mean():
    c = _compare(_pairs([5, 9, 4], [3, 4, 4]), "presses", ("A", "B"))
    assert isinstance(c, Comparison) and (c.mean_a, c.mean_b) == (6.0, 11 / 3)
    plain = paired_comparison([5, 9, 4], [3, 4, 4], "presses", ("A", "B"))
    assert json_ready(c) == {**json_ready(plain), "mean_a": 6.0, "mean_b": 11 / 3}
    assert list(json_ready(c))[-2:] == ["mean_a", "mean_b"]


def test_no_pairs_is_null_in_the_json_never_nan():
    c = _compare([], "presses", ("A", "B"))
    assert c.n == 0 and math.isnan(c.mean_a) and math.isnan(c.mean_difference)
    j = json_ready(c)
    assert j["mean_a"] is None and j["mean_difference"] is None and j["ci95"] == [None, None]
    json.dumps(j, allow_nan=False)
    assert c == _compare([], "presses", ("A", "B"))


def test_one_pair_has_no_signed_rank_p_value():
    c = _compare(_pairs([5], [3]), "presses", ("A", "B"))
    assert c.n == 1 and math.isnan(c.wilcoxon_p_value) and "one pair" in c.wilcoxon_note
    assert json_ready(c)["wilcoxon_p_value"] is None
    two = _compare(_pairs([5, 9], [3, 4]), "presses", ("A", "B"))
    assert two.wilcoxon_p_value == paired_comparison([5, 9], [3, 4], "presses").wilcoxon_p_value
