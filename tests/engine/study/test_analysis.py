"""The study report's comparisons: ``paired_comparison`` with each side's
mean, and their JSON form (an undefined statistic is null)."""

from __future__ import annotations

import json
import math

import pytest

from facevalue.engine.experiments.json_form import json_ready
from facevalue.engine.experiments.statistics import paired_comparison
from facevalue.engine.study.analysis import Comparison, _compare


def _pairs(a: list[int], b: list[int]) -> list[tuple[dict, dict]]:
    return [({"presses": x}, {"presses": y}) for x, y in zip(a, b)]


def test_a_comparison_is_the_paired_comparison_with_each_sides_mean():
    c = _compare(_pairs([5, 9, 4], [3, 4, 4]), "presses", ("A", "B"))
    assert isinstance(c, Comparison) and (c.mean_a, c.mean_b) == (6.0, 11 / 3)
    plain = paired_comparison([5, 9, 4], [3, 4, 4], "presses", ("A", "B"))
    assert json_ready(c) == {**json_ready(plain), "mean_a": 6.0, "mean_b": 11 / 3, "p_value_holm": None,
                             "wilcoxon_p_value_holm": None}  # set by the report, over its pairs
    assert list(json_ready(c))[-4:] == ["mean_a", "mean_b", "p_value_holm", "wilcoxon_p_value_holm"]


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


def test_holm_steps_down_and_leaves_an_undefined_test_out_of_the_family():
    from facevalue.engine.study.analysis import holm

    assert holm([0.01, 0.04, 0.03]) == pytest.approx([0.03, 0.06, 0.06])  # 3 × 0.01, 2 × 0.03, then kept at 0.06
    assert holm([0.5, 0.001]) == pytest.approx([0.5, 0.002])
    assert holm([0.4, 0.6]) == pytest.approx([0.8, 0.8])  # never below the one before it
    adjusted = holm([0.02, math.nan, 0.04])
    assert adjusted[0] == pytest.approx(0.04) and math.isnan(adjusted[1]) and adjusted[2] == pytest.approx(0.04)
    assert holm([0.9, 0.8]) == [1.0, 1.0] and holm([]) == []


def test_friedman_is_scipys_with_kendalls_w_and_a_note_where_undefined():
    from scipy import stats

    from facevalue.engine.study.analysis import friedman

    samples = [[10, 12, 9, 14], [8, 11, 9, 10], [7, 12, 6, 9]]
    r = friedman(samples, "presses")
    expected = stats.friedmanchisquare(*samples)
    assert (r.n, r.k) == (4, 3) and r.statistic == pytest.approx(expected.statistic)
    assert r.p_value == pytest.approx(expected.pvalue) and r.kendalls_w == pytest.approx(expected.statistic / 8)
    assert r.means == pytest.approx((11.25, 9.5, 8.5))
    tied = friedman([[5, 6], [5, 6], [5, 6]], "presses")
    assert math.isnan(tied.p_value) and "tied" in tied.note and json_ready(tied)["p_value"] is None
    one = friedman([[5], [6], [7]], "presses")
    assert math.isnan(one.statistic) and "needs two or more" in one.note
