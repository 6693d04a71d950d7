"""The campaign's beta-search figure puts its x ticks at the betas searched."""

from __future__ import annotations

from matplotlib.figure import Figure

from rllib_cohet.campaign.figures import _search_panel
from rllib_cohet.campaign.records import SearchRecord


def _record(beta: float, seed: int, value: float) -> SearchRecord:
    return SearchRecord(scenario="flocking", variant="cohet_team", beta_mode="percent", beta=beta,
                        seed=seed, iterations=10, env_steps=60000, agent_return=value,
                        team_return=value, r_int_raw=0.0, r_int_added=0.0, commit="abc")


def test_percent_mode_search_has_a_tick_per_beta_searched():
    # A log axis over 5, 20 and 50 alone shows a single major tick (10^1).
    rows = [_record(b, s, 0.1 * b + s) for b in (5.0, 20.0, 50.0) for s in (100, 101)]
    ax = Figure().add_subplot()
    _search_panel(ax, rows, "flocking", "percent")
    assert list(ax.get_xticks()) == [5.0, 20.0, 50.0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["5", "20", "50"]
    assert len(ax.xaxis.get_minorticklocs()) == 0
