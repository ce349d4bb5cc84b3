"""The statistics of a pilot: scipy's paired two-tailed t-test, and means
and sample standard deviations, as JSON-safe dicts (NaN becomes null)."""

from __future__ import annotations

import math
import warnings
from collections.abc import Iterable, Sequence
from typing import TypedDict

import numpy as np


class MeanStd(TypedDict):
    mean: float | None
    #: Sample standard deviation (ddof 1); null with one value.
    std: float | None


class TTest(TypedDict, total=False):
    #: What was compared: ``total_steps``, ``presses`` or ``first_five_steps``.
    measure: str
    #: The agents, a and b: the statistic is of a − b.
    a: str
    b: str
    n: int
    mean_difference: float | None
    #: Null when the test is undefined (fewer than two pairs, or every difference the same).
    statistic: float | None
    p_value: float | None
    #: Why the test is undefined, when it is.
    note: str


def _num(x) -> float | None:
    """A JSON-safe float (NaN and infinities become null)."""
    x = float(x)
    return None if not math.isfinite(x) else x


def mean_std(values: Iterable[float]) -> MeanStd:
    """Mean and sample standard deviation (ddof 1; null with one value)."""
    v = np.asarray(list(values), dtype=float)
    return {"mean": _num(v.mean()) if v.size else None, "std": _num(v.std(ddof=1)) if v.size > 1 else None}


def paired_t_test(a: Sequence[float], b: Sequence[float], measure: str = "total_steps",
                  names: tuple[str, str] = ("a", "b")) -> TTest:
    """Paired two-tailed t-test (scipy.stats.ttest_rel) of a − b.

    ``statistic`` and ``p_value`` are null when the test is undefined (fewer
    than two pairs, or every difference the same: say both agents hit the
    step limit in every episode; ``note`` says so)."""
    from scipy import stats

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired t-test needs as many values in each group, got {a.size} and {b.size}")
    diff = a - b
    out = {"measure": measure, "a": names[0], "b": names[1], "n": int(a.size),
           "mean_difference": _num(diff.mean()) if a.size else None, "statistic": None, "p_value": None}
    if a.size >= 2 and np.ptp(diff) == 0:
        out["note"] = f"every difference is {diff[0]:g}: the t-test is undefined"
    elif a.size >= 2:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)  # zero variance: nan, reported as null
            result = stats.ttest_rel(a, b)
        out["statistic"], out["p_value"] = _num(result.statistic), _num(result.pvalue)
    return out


class PairedComparison(TTest, total=False):
    """``paired_t_test``'s fields, and a Wilcoxon signed-rank test, a 95%
    confidence interval of the mean difference and an effect size."""

    #: t-based 95% interval of the mean of a − b.
    ci95: list[float | None]
    #: Cohen's d for paired data (d_z): the mean difference over the differences' standard deviation.
    effect_size: float | None
    wilcoxon_statistic: float | None
    wilcoxon_p_value: float | None
    wilcoxon_note: str


def paired_comparison(a: Sequence[float], b: Sequence[float], measure: str,
                      names: tuple[str, str] = ("a", "b")) -> PairedComparison:
    """The paired t-test of a − b (``paired_t_test``), scipy's two-sided
    Wilcoxon signed-rank test, the 95% confidence interval of the mean
    difference and d_z. What cannot be computed (too few pairs, every
    difference the same or zero) is null, with a note."""
    from scipy import stats

    out: PairedComparison = {**paired_t_test(a, b, measure, names), "ci95": [None, None], "effect_size": None,
                             "wilcoxon_statistic": None, "wilcoxon_p_value": None}
    diff = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if diff.size >= 2:
        sd = diff.std(ddof=1)
        half = stats.t.ppf(0.975, diff.size - 1) * sd / math.sqrt(diff.size)
        out["ci95"] = [_num(diff.mean() - half), _num(diff.mean() + half)]
        out["effect_size"] = _num(diff.mean() / sd) if sd > 0 else None
    if not np.any(diff):
        out["wilcoxon_note"] = "no pair differs: the signed-rank test is undefined"
    elif diff.size >= 1:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy's note on ties and small samples
            result = stats.wilcoxon(a, b)
        out["wilcoxon_statistic"], out["wilcoxon_p_value"] = _num(result.statistic), _num(result.pvalue)
    return out
