"""Which profile version each table cell of the report is: the rows a cell reads, its tag.

The report of a profile reads the rows of the profile's version. A profile carried over from
an older version (:mod:`rllib_cohet.campaign.profiles`: v2 from v1) reads the older rows as
well, cell by cell (a cell: a scenario and variant, or a searched beta's; a Table-3 agent
count), so the tables stay whole while a re-run is under way:

- a *carried* cell (its experiment files build the same ``PPOConfig`` in both versions) takes,
  seed by seed, the profile's row where there is one, else the older one;
- any other cell takes the profile's rows once it has one, else the older rows (the cell
  has not been re-run yet: its tag says so).

A cell's tag is the versions of the rows it read: ``v2``, ``v1``, ``v1+v2`` (a carried cell
with seeds of both), ``project``.
"""

from __future__ import annotations

from collections.abc import Sequence

from rllib_cohet.campaign.options import CampaignOptions
from rllib_cohet.campaign.profiles import PROFILES
from rllib_cohet.campaign.records import RunRecord, SearchRecord


def tag(version: str) -> str:
    """The short name of a row's version: ``v1``, ``v2``, ``project``."""
    return version.removeprefix("reference-")


def cell_tag(rows: Sequence[RunRecord | SearchRecord]) -> str:
    """The versions of ``rows``, short and sorted, ``+`` between: ``v2``, ``v1+v2``."""
    return "+".join(sorted({tag(r.profile) for r in rows}))


def _cell(r: RunRecord | SearchRecord) -> tuple:
    if isinstance(r, SearchRecord):
        return r.scenario, r.variant
    if r.table == "table3":
        return r.table, r.n_agents
    searched = (r.beta, r.beta_mode) if r.beta_source == "searched" else ()
    return r.table, r.scenario, r.variant, searched


def _carried(r: RunRecord | SearchRecord, options: CampaignOptions) -> bool:
    return (isinstance(r, RunRecord) and r.table == "table1" and r.beta_source != "searched"
            and (r.scenario, r.variant) in options.spec.carried)


def settings_versions(r: RunRecord | SearchRecord, options: CampaignOptions) -> frozenset[str]:
    """The versions whose settings ``r`` ran: both the report's own and the older one for a
    carried cell's row (its files are the same settings in both), else the row's
    ``profile``. Two cells are compared only when one version is among every row's."""
    if _carried(r, options):
        return frozenset({options.spec.version, options.spec.carried_from})
    return frozenset({r.profile})


def report_rows(rows: Sequence, options: CampaignOptions) -> list:
    """The rows of ``rows`` (RunRecords or SearchRecords, in the order written) that the
    report of ``options.profile`` reads, in that order (see the module's docstring)."""
    spec = options.spec
    own = [r for r in rows if r.profile == spec.version]
    if not spec.carried_from:
        return own
    own_cells = {_cell(r) for r in own}
    own_seeds = {(_cell(r), r.seed) for r in own}
    keep = []
    for r in rows:
        if r.profile == spec.version:
            keep.append(r)
        elif r.profile != spec.carried_from:
            continue
        elif _carried(r, options):
            if (_cell(r), r.seed) not in own_seeds:
                keep.append(r)
        elif _cell(r) not in own_cells:
            keep.append(r)
    return keep


def versions_lines(options: CampaignOptions, rows: Sequence) -> list[str]:
    """The report's line on the versions its tables read (none when all are the profile's)."""
    spec = options.spec
    versions = sorted({r.profile for r in rows})
    if versions in ([], [spec.version]):
        return []
    folders = {p.version: p.folder for p in PROFILES.values()}
    named = ", ".join(f"`{tag(v)}`: `{folders.get(v, '?')}/`" for v in versions)
    carried = ", ".join(f"{v} {s}" for s, v in sorted(spec.carried))
    return [f"- Profile versions: each Table 1 row says which version its cells are ({named}). "
            f"This report is of `{tag(spec.version)}`; a cell it has not re-run yet, and "
            f"those it does not re-run (the searched betas, the beta search, Table 3), show "
            f"their `{tag(spec.carried_from)}` rows. Carried over from "
            f"`{tag(spec.carried_from)}` (the experiment files build the same PPOConfig in "
            f"both: tests/test_campaign.py): {carried}, clean rows at this budget; "
            f"`{tag(spec.carried_from)}+{tag(spec.version)}`: such a cell with seeds re-run "
            f"under `{tag(spec.version)}` (its `-dirty` ones)."]
