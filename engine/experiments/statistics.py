"""The statistics of a pilot and of a study: means and sample standard
deviations, the paired two-tailed t-test, and the paired comparison
(the t-test, Wilcoxon's signed-rank test, a 95% interval and an effect size).

Pure functions of sequences of numbers that return frozen dataclasses of
floats, in rliable's manner: no I/O, no JSON. A number that is undefined
(the mean of no values, the standard deviation of one, a test of fewer than
two pairs) is NaN; two results are equal when their numbers are, NaN to NaN.
Their JSON form (NaN as null) is ``engine.experiments.json_form``'s.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np

from .json_form import ABSENT_WHEN_NONE

NAN = math.nan


def _float(x) -> float:
    """A Python float; NaN as ``math.nan``."""
    x = float(x)
    return NAN if math.isnan(x) else x


def _key(value):
    """``value`` with every NaN as one thing: what equality and hashing compare."""
    if isinstance(value, float) and math.isnan(value):
        return NAN_KEY
    if isinstance(value, tuple):
        return tuple(_key(v) for v in value)
    return value


NAN_KEY = ("NaN",)


class NaNEqual:
    """Equality (and a hash to match) of a frozen dataclass of numbers,
    field by field, NaN equal to NaN: two undefined statistics are the same
    result. (Python 3.13's generated ``__eq__`` says NaN != NaN, 3.12's
    said so too unless the NaN was the same object.) Dataclasses that use it
    are declared with ``eq=False``."""

    def _numbers(self) -> tuple:
        return tuple(_key(getattr(self, f.name)) for f in dataclasses.fields(self))

    def __eq__(self, other: object) -> bool:
        if other.__class__ is not self.__class__:
            return NotImplemented
        return self._numbers() == other._numbers()

    def __hash__(self) -> int:
        return hash(self._numbers())


@dataclass(frozen=True, eq=False)
class MeanStd(NaNEqual):
    """Mean and sample standard deviation (ddof 1) of some values."""

    #: NaN with no values.
    mean: float
    #: NaN with fewer than two values.
    std: float


@dataclass(frozen=True, eq=False)
class TTest(NaNEqual):
    """A paired two-tailed t-test of a − b."""

    #: What was compared: ``total_steps``, ``presses`` or ``first_five_steps``.
    measure: str
    #: The agents, a and b: the statistic is of a − b.
    a: str
    b: str
    #: Pairs.
    n: int
    #: NaN with no pairs.
    mean_difference: float
    #: NaN when the test is undefined (fewer than two pairs, or every difference the same).
    statistic: float
    p_value: float
    #: Why the test is undefined, when it is (else ``None``).
    note: str | None = field(default=None, metadata=ABSENT_WHEN_NONE)


@dataclass(frozen=True, eq=False)
class PairedComparison(TTest):
    """``paired_t_test``'s fields, and a Wilcoxon signed-rank test, a 95%
    confidence interval of the mean difference and an effect size (NaN
    where they cannot be computed)."""

    #: t-based 95% interval of the mean of a − b.
    ci95: tuple[float, float] = (NAN, NAN)
    #: Cohen's d for paired data (d_z): the mean difference over the differences' standard deviation.
    effect_size: float = NAN
    wilcoxon_statistic: float = NAN
    wilcoxon_p_value: float = NAN
    #: Why the signed-rank test is undefined, when it is (else ``None``).
    wilcoxon_note: str | None = field(default=None, metadata=ABSENT_WHEN_NONE)


def mean_std(values: Iterable[float]) -> MeanStd:
    """Mean and sample standard deviation (ddof 1): NaN mean with no
    values, NaN std with one."""
    v = np.asarray(list(values), dtype=float)
    return MeanStd(mean=_float(v.mean()) if v.size else NAN, std=_float(v.std(ddof=1)) if v.size > 1 else NAN)


def paired_t_test(a: Sequence[float], b: Sequence[float], measure: str = "total_steps",
                  names: tuple[str, str] = ("a", "b")) -> TTest:
    """Paired two-tailed t-test of a − b (two sequences of n numbers, pair i
    being ``a[i]``, ``b[i]``): ``scipy.stats.ttest_rel``'s, to rounding (1e-14 relative).

    ``statistic`` and ``p_value`` are NaN when the test is undefined (fewer
    than two pairs, or every difference the same: say both agents hit the
    step limit in every episode; ``note`` says so)."""
    # scipy.special's t distribution, not scipy.stats: importing scipy.stats
    # costs every pilot, sweep and baselines process 0.8-2 s of CPU, more
    # than a small pilot's sessions
    from scipy.special import stdtr

    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    if a.shape != b.shape:
        raise ValueError(f"paired t-test needs as many values in each group, got {a.size} and {b.size}")
    diff = a - b
    statistic, p_value, note = NAN, NAN, None
    if a.size >= 2 and np.ptp(diff) == 0:
        note = f"every difference is {diff[0]:g}: the t-test is undefined"
    elif a.size >= 2:
        statistic = diff.mean() / math.sqrt(diff.var(ddof=1) / diff.size)
        statistic, p_value = _float(statistic), _float(2.0 * stdtr(diff.size - 1, -abs(statistic)))
    return TTest(measure=measure, a=names[0], b=names[1], n=int(a.size),
                 mean_difference=_float(diff.mean()) if a.size else NAN, statistic=statistic, p_value=p_value,
                 note=note)


def paired_comparison(a: Sequence[float], b: Sequence[float], measure: str,
                      names: tuple[str, str] = ("a", "b")) -> PairedComparison:
    """The paired t-test of a − b (``paired_t_test``), scipy's two-sided
    Wilcoxon signed-rank test, the 95% confidence interval of the mean
    difference and d_z. What cannot be computed (too few pairs, every
    difference the same or zero) is NaN, with a note."""
    from scipy import stats

    t_test = paired_t_test(a, b, measure, names)
    ci95, effect_size, w_statistic, w_p_value, w_note = (NAN, NAN), NAN, NAN, NAN, None
    diff = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    if diff.size >= 2:
        sd = diff.std(ddof=1)
        half = stats.t.ppf(0.975, diff.size - 1) * sd / math.sqrt(diff.size)
        ci95 = (_float(diff.mean() - half), _float(diff.mean() + half))
        effect_size = _float(diff.mean() / sd) if sd > 0 else NAN
    if not np.any(diff):
        w_note = "no pair differs: the signed-rank test is undefined"
    elif diff.size >= 1:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # scipy's note on ties and small samples
            result = stats.wilcoxon(a, b)
        w_statistic, w_p_value = _float(result.statistic), _float(result.pvalue)
    return PairedComparison(**{f.name: getattr(t_test, f.name) for f in dataclasses.fields(TTest)}, ci95=ci95,
                            effect_size=effect_size, wilcoxon_statistic=w_statistic, wilcoxon_p_value=w_p_value,
                            wilcoxon_note=w_note)
