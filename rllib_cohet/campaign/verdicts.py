"""The report's verdict on a claim of the paper: the sign of a difference in its Table 1.

A claim (mean(a) - mean(b) has the sign of the paper's difference) is

- *reproduced* when Welch's 95% interval of our difference excludes 0 on the paper's side;
- *contradicted* when it excludes 0 on the other side;
- *not decidable at this budget* when it contains 0;
- *not comparable* when a CoHet side trains on a reward dominated by its added term:
  mean |beta r_int| per agent-step above :data:`NOT_COMPARABLE_RATIO` x mean |r_ext| per
  agent-step. CoHet's reward is r_ext + beta r_int (Algorithm 1); when the added term is
  several times r_ext, the policy optimises mostly the intrinsic objective, and its extrinsic
  return tests that configuration's beta, not the paper's claim that CoHet's r_int helps;
- *too few seeds* when a side has fewer than two.

The Holm-adjusted verdict (:func:`adjusted_verdict`) reads the same way with the family's
Holm-adjusted p-value of the same Welch test in place of the interval
(:mod:`rllib_cohet.campaign.statistics`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from rllib_cohet.campaign.statistics import welch_difference

#: |added| / |r_ext| per agent-step above which a CoHet cell is *not comparable*. Why 3: the
#: authors' percent mode caps the added term at beta % (20%) of an agent's largest |r_ext| in
#: the episode, so in their design it is a small part of the reward; at 3x it is at least 75%
#: of the reward's magnitude. The report's |r_ext| scale is HetGPPO's |final agent return| /
#: episode steps, a lower bound on mean |r_ext| per agent-step (rewards of both signs cancel
#: in a return; episodes may end early), so ratios of 1-2 can come from that bound's slack
#: alone; 3 leaves a margin for it.
NOT_COMPARABLE_RATIO = 3.0
#: 1 - the intervals' confidence level: the test level of the p-values.
ALPHA = 0.05
REPRODUCED = "reproduced"
CONTRADICTED = "contradicted"
UNDECIDED = "not decidable at this budget"
NOT_COMPARABLE = "not comparable"
TOO_FEW = "too few seeds"


def not_comparable(ratio: float) -> str:
    """The verdict text of a cell whose added term is ``ratio`` x |r_ext|."""
    return f"{NOT_COMPARABLE} (added term {ratio:.3g}x r_ext)"  # no '|': a table cell


def dominated(ratio: float) -> bool:
    """True when |added| / |r_ext| = ``ratio`` is above :data:`NOT_COMPARABLE_RATIO` (NaN:
    False)."""
    return ratio > NOT_COMPARABLE_RATIO


def verdict(a: Sequence[float], b: Sequence[float], paper_sign: float,
            ratio: float = math.nan) -> tuple[str, str]:
    """(Welch interval text, claim verdict) for mean(a) - mean(b) against the paper's sign.

    ``ratio``: the larger |added| / |r_ext| of the comparison's CoHet sides (NaN: none).
    """
    a, b = [v for v in a if v == v], [v for v in b if v == v]
    if len(a) < 2 or len(b) < 2:
        return "n/a", TOO_FEW
    ci = welch_difference(a, b)
    text = f"{ci.estimate:.3g} [{ci.low:.3g}, {ci.high:.3g}]"
    if dominated(ratio):
        return text, not_comparable(ratio)
    if not ci.excludes_zero:
        return text, UNDECIDED
    return text, _side(ci.estimate, paper_sign)


def adjusted_verdict(estimate: float, p_adjusted: float, paper_sign: float,
                     ratio: float = math.nan) -> str:
    """The claim verdict at the family's Holm-adjusted p-value ``p_adjusted`` (NaN: too few
    seeds)."""
    if p_adjusted != p_adjusted:
        return TOO_FEW
    if dominated(ratio):
        return NOT_COMPARABLE
    if p_adjusted >= ALPHA:
        return UNDECIDED
    return _side(estimate, paper_sign)


def _side(estimate: float, paper_sign: float) -> str:
    return REPRODUCED if (estimate > 0) == (paper_sign > 0) else CONTRADICTED
