"""Confidence intervals over seeds: a cell's mean and the difference of two variants' means.

Used by the campaign's report (:mod:`rllib_cohet.campaign.report`) for Table 1. With n
seeds x_1 .. x_n (sample mean x̄, sample standard deviation s, n - 1 degrees of freedom),
the two-sided 95% interval of the mean is Student's t interval

    x̄ ± t_{0.975, n-1} · s / sqrt(n).

The difference of two variants' means (e.g. CoHet_team minus HetGPPO, seeds not paired) is
Welch's interval, which does not assume equal variances:

    d = x̄_a - x̄_b,    se = sqrt(s_a² / n_a + s_b² / n_b),
    ν = se⁴ / ((s_a² / n_a)² / (n_a - 1) + (s_b² / n_b)² / (n_b - 1))   (Welch-Satterthwaite),
    d ± t_{0.975, ν} · se.

The smallest true difference those seeds would detect (Welch's two-sided test at level
1 - alpha, with probability ``power``), given the variances observed, is the usual
approximation

    delta = (t_{1 - alpha/2, ν} + t_{power, ν}) · se,

which says how large an effect a "contains 0" verdict could have missed.

The two-sided p-value of the same Welch test (the same t statistic and ν as the interval, so
p < 1 - level exactly when the interval excludes 0) is

    p = 2 · (1 - F_ν(|d| / se)),   F_ν the CDF of Student's t with ν degrees of freedom.

Over a family of m such tests, Holm's step-down adjustment (Holm 1979) controls the
family-wise error rate without assuming the tests independent: with the p-values sorted,
p_(1) <= ... <= p_(m),

    p̃_(i) = max_{j <= i} min(1, (m - j + 1) · p_(j)),

and a test is rejected at level alpha when p̃ < alpha.

An interval needs at least two values (one value: a NaN interval). When both samples have
zero spread, se = 0 and the interval is the point d (ν is then undefined and reported as
NaN). ``scipy`` (a Ray dependency) gives the t quantiles.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class Interval:
    """An estimate with its two-sided confidence interval ``[low, high]``."""

    estimate: float
    low: float
    high: float
    n: int

    @property
    def excludes_zero(self) -> bool:
        """True when the whole interval lies on one side of 0 (NaN intervals: False)."""
        return self.low > 0 or self.high < 0

    def __str__(self) -> str:
        if math.isnan(self.low):
            return f"{self.estimate:.3g} [n/a]"
        return f"{self.estimate:.3g} [{self.low:.3g}, {self.high:.3g}]"


def _finite(values: Sequence[float]) -> list[float]:
    return [float(v) for v in values if v == v and not math.isinf(v)]


def _t(level: float, dof: float) -> float:
    from scipy.stats import t

    return float(t.ppf(0.5 + level / 2, dof))


def mean_interval(values: Sequence[float], level: float = 0.95) -> Interval:
    """Student's t interval of the mean of ``values`` (NaN and inf left out).

    Raises:
        ValueError: ``values`` has no finite value, or ``level`` is not in (0, 1).
    """
    _check_level(level)
    x = _finite(values)
    if not x:
        raise ValueError("mean_interval needs at least one finite value")
    mean = statistics.fmean(x)
    if len(x) < 2:
        return Interval(mean, math.nan, math.nan, len(x))
    half = _t(level, len(x) - 1) * statistics.stdev(x) / math.sqrt(len(x))
    return Interval(mean, mean - half, mean + half, len(x))


def welch_difference(a: Sequence[float], b: Sequence[float], level: float = 0.95) -> Interval:
    """Welch's interval of mean(a) - mean(b) (NaN and inf left out); ``n`` is len(a) + len(b).

    Raises:
        ValueError: ``a`` or ``b`` has no finite value, or ``level`` is not in (0, 1).
    """
    _check_level(level)
    xa, xb = _finite(a), _finite(b)
    if not xa or not xb:
        raise ValueError("welch_difference needs at least one finite value on each side")
    diff = statistics.fmean(xa) - statistics.fmean(xb)
    n = len(xa) + len(xb)
    if len(xa) < 2 or len(xb) < 2:
        return Interval(diff, math.nan, math.nan, n)
    se = math.sqrt(sum(_variances_of_means(xa, xb)))
    if se == 0:
        return Interval(diff, diff, diff, n)
    half = _t(level, welch_dof(xa, xb)) * se
    return Interval(diff, diff - half, diff + half, n)


def welch_detectable(a: Sequence[float], b: Sequence[float], level: float = 0.95,
                     power: float = 0.8) -> float:
    """delta = (t_{(1 + level)/2, ν} + t_{power, ν}) · se: the smallest true mean(a) - mean(b)
    that Welch's test at ``level`` detects with probability ``power`` (module docstring).

    NaN when a side has fewer than two finite values; 0 when neither side has any spread.

    Raises:
        ValueError: ``level`` or ``power`` is not in (0, 1).
    """
    _check_level(level)
    if not 0 < power < 1:
        raise ValueError(f"power must be in (0, 1), got {power}")
    xa, xb = _finite(a), _finite(b)
    if len(xa) < 2 or len(xb) < 2:
        return math.nan
    se = math.sqrt(sum(_variances_of_means(xa, xb)))
    if se == 0:
        return 0.0
    dof = welch_dof(xa, xb)
    return (_t(level, dof) + _t(2 * power - 1, dof)) * se


def welch_p_value(a: Sequence[float], b: Sequence[float]) -> float:
    """Two-sided p-value of Welch's test of mean(a) = mean(b) (module docstring).

    NaN when a side has fewer than two finite values; with no spread on either side
    (se = 0), 0 when the means differ and 1 when they are equal.
    """
    xa, xb = _finite(a), _finite(b)
    if len(xa) < 2 or len(xb) < 2:
        return math.nan
    diff = statistics.fmean(xa) - statistics.fmean(xb)
    se = math.sqrt(sum(_variances_of_means(xa, xb)))
    if se == 0:
        return 0.0 if diff != 0 else 1.0
    from scipy.stats import t

    return float(2 * t.sf(abs(diff) / se, welch_dof(xa, xb)))


def holm_adjust(p_values: Sequence[float]) -> list[float]:
    """Holm's step-down adjusted p-values, in the order given (module docstring).

    NaN p-values (a test with too few seeds) stay NaN and are not counted in the family's m.

    Raises:
        ValueError: a p-value outside [0, 1].
    """
    bad = [p for p in p_values if p == p and not 0 <= p <= 1]
    if bad:
        raise ValueError(f"p-values must be in [0, 1], got {bad[0]}")
    order = sorted((i for i, p in enumerate(p_values) if p == p), key=lambda i: p_values[i])
    m = len(order)
    adjusted = [math.nan] * len(p_values)
    running = 0.0
    for rank, i in enumerate(order):  # rank j - 1 of the sorted p_(j)
        running = max(running, min(1.0, (m - rank) * p_values[i]))
        adjusted[i] = running
    return adjusted


def welch_dof(a: Sequence[float], b: Sequence[float]) -> float:
    """Welch-Satterthwaite ν of :func:`welch_difference` (NaN when se = 0 or a side has < 2)."""
    xa, xb = _finite(a), _finite(b)
    if len(xa) < 2 or len(xb) < 2:
        return math.nan
    va, vb = _variances_of_means(xa, xb)
    if va + vb == 0:
        return math.nan
    return (va + vb) ** 2 / (va**2 / (len(xa) - 1) + vb**2 / (len(xb) - 1))


def _variances_of_means(xa: list[float], xb: list[float]) -> tuple[float, float]:
    """s_a² / n_a and s_b² / n_b."""
    return statistics.variance(xa) / len(xa), statistics.variance(xb) / len(xb)


def _check_level(level: float) -> None:
    if not 0 < level < 1:
        raise ValueError(f"confidence level must be in (0, 1), got {level}")
