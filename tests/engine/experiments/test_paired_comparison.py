"""``paired_comparison``: scipy's paired t and Wilcoxon tests, a 95%
interval of the mean difference and d_z, and what is undefined said so."""

from __future__ import annotations

import math

import numpy as np
from scipy import stats

from facevalue.engine.experiments.json_form import json_ready
from facevalue.engine.experiments.statistics import PairedComparison, TTest, paired_comparison, paired_t_test


def test_against_scipy_and_the_textbook_interval():
    rng = np.random.default_rng(3)
    a = rng.normal(100, 20, 12)
    b = a + rng.normal(8, 10, 12)
    r = paired_comparison(a, b, "total_steps", ("A", "B"))
    d = a - b
    t = stats.ttest_rel(a, b)
    w = stats.wilcoxon(a, b)
    assert (r.a, r.b, r.n) == ("A", "B", 12)
    assert np.isclose(r.statistic, t.statistic) and np.isclose(r.p_value, t.pvalue)
    assert np.isclose(r.wilcoxon_statistic, w.statistic) and np.isclose(r.wilcoxon_p_value, w.pvalue)
    interval = stats.t.interval(0.95, 11, loc=d.mean(), scale=stats.sem(d))
    assert np.allclose(r.ci95, interval)
    assert np.isclose(r.effect_size, d.mean() / d.std(ddof=1))
    assert r.ci95[0] < r.mean_difference < r.ci95[1] < 0  # b is clearly more
    # the t-test's fields first, as paired_t_test gives them
    assert isinstance(r, TTest) and TTest(**{k: getattr(r, k) for k in TTest.__dataclass_fields__}) == \
        paired_t_test(a, b, "total_steps", ("A", "B"))


def test_no_difference_at_all_is_null_with_notes():
    r = paired_comparison([5, 6, 7], [5, 6, 7], "presses")
    assert math.isnan(r.p_value) and math.isnan(r.wilcoxon_p_value) and math.isnan(r.effect_size)
    assert "undefined" in r.note and "undefined" in r.wilcoxon_note
    assert r.ci95 == (0.0, 0.0)
    j = json_ready(r)
    assert j["p_value"] is None and j["wilcoxon_p_value"] is None and j["effect_size"] is None
    assert list(j) == ["measure", "a", "b", "n", "mean_difference", "statistic", "p_value", "note", "ci95",
                       "effect_size", "wilcoxon_statistic", "wilcoxon_p_value", "wilcoxon_note"]


def test_one_pair_has_no_interval():
    r = paired_comparison([5], [3], "presses")
    assert r.n == 1 and r.mean_difference == 2 and all(map(math.isnan, r.ci95)) and math.isnan(r.p_value)
    assert json_ready(r)["ci95"] == [None, None] and "wilcoxon_note" not in json_ready(r)
    assert r == PairedComparison(**{k: getattr(r, k) for k in PairedComparison.__dataclass_fields__})
