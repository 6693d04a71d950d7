"""Confidence intervals of rllib_cohet.campaign.statistics, against numbers worked out by hand.

t quantiles from a printed table: t_{0.975, 3} = 3.182446, t_{0.975, 2} = 4.302653,
t_{0.8, 2} = 1.060660.
"""

import math

import pytest

from rllib_cohet.campaign.statistics import (
    Interval,
    holm_adjust,
    mean_interval,
    welch_detectable,
    welch_difference,
    welch_dof,
    welch_p_value,
)


def test_mean_interval_four_values():
    # mean 2.5; s^2 = (2.25 + 0.25 + 0.25 + 2.25) / 3 = 5/3; se = sqrt(5/3 / 4) = 0.645497
    # half width = 3.182446 * 0.645497 = 2.054262
    ci = mean_interval([1.0, 2.0, 3.0, 4.0])
    assert ci.estimate == pytest.approx(2.5)
    assert ci.low == pytest.approx(2.5 - 2.054262, abs=1e-5)
    assert ci.high == pytest.approx(2.5 + 2.054262, abs=1e-5)
    assert ci.n == 4 and ci.excludes_zero


def test_mean_interval_skips_nan_and_needs_two_values():
    ci = mean_interval([3.0, math.nan])
    assert ci.estimate == 3.0 and ci.n == 1 and math.isnan(ci.low) and not ci.excludes_zero
    with pytest.raises(ValueError, match="at least one finite"):
        mean_interval([math.nan])
    with pytest.raises(ValueError, match=r"level must be in \(0, 1\), got 95"):
        mean_interval([1.0, 2.0], level=95)


def test_mean_interval_no_spread_is_a_point():
    ci = mean_interval([-2.0, -2.0, -2.0])
    assert (ci.low, ci.high) == (-2.0, -2.0) and ci.excludes_zero


def test_welch_equal_variances():
    # a = [1, 3]: mean 2, s^2 = 2; b = [0, 2]: mean 1, s^2 = 2. s^2/n = 1 each, se = sqrt(2),
    # nu = (1 + 1)^2 / (1^2 / 1 + 1^2 / 1) = 2; half = 4.302653 * sqrt(2) = 6.084870
    ci = welch_difference([1.0, 3.0], [0.0, 2.0])
    assert ci.estimate == pytest.approx(1.0)
    assert (ci.low, ci.high) == pytest.approx((1.0 - 6.084870, 1.0 + 6.084870), abs=1e-5)
    assert not ci.excludes_zero and ci.n == 4
    assert welch_dof([1.0, 3.0], [0.0, 2.0]) == pytest.approx(2.0)


def test_welch_unequal_variances_dof():
    # a: s^2/n = (5/3)/4 = 0.416667; b = [2, 4, 6]: s^2 = 4, s^2/n = 1.333333
    # nu = 1.75^2 / (0.416667^2 / 3 + 1.333333^2 / 2) = 3.0625 / 0.946759 = 3.234719
    assert welch_dof([1, 2, 3, 4], [2, 4, 6]) == pytest.approx(3.234719, abs=1e-5)
    ci = welch_difference([1, 2, 3, 4], [2, 4, 6])
    assert ci.estimate == pytest.approx(-1.5)
    se = math.sqrt(1.75)
    # nu between 3 and 4, so the half width lies between t_{.975,4} se and t_{.975,3} se
    assert 2.776445 * se < ci.high - ci.estimate < 3.182446 * se


def test_welch_separated_samples_exclude_zero():
    ci = welch_difference([10.0, 11.0, 12.0, 11.0], [1.0, 2.0, 1.5, 1.0])
    assert ci.low > 0 and ci.excludes_zero


def test_welch_edge_cases():
    point = welch_difference([2.0, 2.0], [1.0, 1.0])  # no spread on either side
    assert (point.estimate, point.low, point.high) == (1.0, 1.0, 1.0)
    assert math.isnan(welch_dof([2.0, 2.0], [1.0, 1.0]))
    one = welch_difference([2.0], [1.0, 3.0])  # one seed on one side: no interval
    assert one.estimate == 0.0 and math.isnan(one.high)
    with pytest.raises(ValueError, match="each side"):
        welch_difference([], [1.0])


def test_interval_text():
    assert str(Interval(0.5, 0.25, 0.75, 4)) == "0.5 [0.25, 0.75]"
    assert str(Interval(0.5, math.nan, math.nan, 1)) == "0.5 [n/a]"


def test_welch_detectable_difference():
    # a = [0, 2], b = [10, 12]: s_a^2 / 2 = s_b^2 / 2 = 1, se = sqrt(2) = 1.414214,
    # nu = 2^2 / (1 + 1) = 2; delta = (4.302653 + 1.060660) * 1.414214 = 7.584870
    assert welch_detectable([0.0, 2.0], [10.0, 12.0]) == pytest.approx(7.584870, abs=1e-5)
    # the interval's half width is t_{0.975, 2} se = 6.084; delta adds t_{0.8, 2} se
    half = welch_difference([0.0, 2.0], [10.0, 12.0]).high + 10.0
    assert welch_detectable([0.0, 2.0], [10.0, 12.0]) == pytest.approx(
        half + 1.060660 * math.sqrt(2), abs=1e-5)
    assert welch_detectable([1.0, 1.0], [3.0, 3.0, math.nan]) == 0.0  # no spread
    assert math.isnan(welch_detectable([1.0], [2.0, 3.0]))  # one seed on a side
    with pytest.raises(ValueError, match=r"power must be in \(0, 1\), got 80"):
        welch_detectable([0.0, 2.0], [1.0, 3.0], power=80)


def test_welch_p_value_by_hand_at_two_degrees_of_freedom():
    # a = [1, 3], b = [4, 6]: d = -3, s^2 = 2 each, se = sqrt(2/2 + 2/2) = sqrt(2), nu = 2;
    # |t| = 3 / sqrt(2) = 2.121320. Student's t CDF at nu = 2: F(t) = 1/2 + t / (2 sqrt(2 + t^2)),
    # so p = 1 - t / sqrt(2 + t^2) = 1 - 2.121320 / 2.549510 = 0.167950
    assert welch_p_value([1.0, 3.0], [4.0, 6.0]) == pytest.approx(0.167950, abs=1e-6)
    # the p-value of the test whose interval welch_difference gives: below 0.05 exactly
    # when the 95% interval excludes 0
    far = ([10.0, 11.0, 12.0, 11.0], [1.0, 2.0, 1.5, 1.0])
    assert welch_p_value(*far) < 0.05 and welch_difference(*far).excludes_zero
    near = ([1.0, 2.0, 3.0, 4.0], [2.0, 4.0, 6.0])
    assert welch_p_value(*near) > 0.05 and not welch_difference(*near).excludes_zero
    from scipy.stats import ttest_ind

    assert welch_p_value(*near) == pytest.approx(ttest_ind(*near, equal_var=False).pvalue)


def test_welch_p_value_edge_cases():
    assert welch_p_value([2.0, 2.0], [1.0, 1.0]) == 0.0  # no spread, means differ
    assert welch_p_value([2.0, 2.0], [2.0, 2.0, math.nan]) == 1.0  # no spread, equal means
    assert math.isnan(welch_p_value([2.0], [1.0, 3.0]))  # one seed on a side


def test_holm_adjust_by_hand():
    # sorted: 0.005 (4th), 0.01 (1st), 0.03 (3rd), 0.04 (2nd); m = 4:
    # 4 x 0.005 = 0.02; 3 x 0.01 = 0.03; 2 x 0.03 = 0.06; 1 x 0.04 = 0.04 -> max(0.06, 0.04)
    assert holm_adjust([0.01, 0.04, 0.03, 0.005]) == pytest.approx([0.03, 0.06, 0.06, 0.02])
    # capped at 1: 2 x 0.5 = 1, then max(1, 0.6) = 1
    assert holm_adjust([0.5, 0.6]) == pytest.approx([1.0, 1.0])
    # a NaN stays NaN and leaves the family: m = 2, 2 x 0.01 = 0.02, max(0.02, 1 x 0.02)
    out = holm_adjust([math.nan, 0.02, 0.01])
    assert math.isnan(out[0]) and out[1:] == pytest.approx([0.02, 0.02])
    assert holm_adjust([]) == [] and holm_adjust([0.2]) == [0.2]
    with pytest.raises(ValueError, match=r"p-values must be in \[0, 1\], got 1.5"):
        holm_adjust([0.1, 1.5])


def test_holm_adjust_agrees_with_statsmodels():
    multitest = pytest.importorskip("statsmodels.stats.multitest")
    p = [0.001, 0.2, 0.013, 0.04, 0.0049, 0.5, 0.011]
    assert holm_adjust(p) == pytest.approx(list(multitest.multipletests(p, method="holm")[1]))
