"""docs/results.md and its figures, written from the campaign's CSVs alone.

Written at the end of every sweep and by ``rllib reproduce --report-only``. Reads
``<docs>/table1.csv``, ``table3.csv``, ``beta_search.csv`` and ``curves/*.csv``
(:mod:`rllib_cohet.campaign.records`); writes ``--results-md`` (docs/results.md) and, into
``<docs>``, ``figure3_<scenario>.png`` (learning curves, mean and 95% t band over seeds),
``figure4_joint_passage.png`` (dynamics loss and raw r_int) and
``beta_search_<scenario>.png`` (:mod:`rllib_cohet.campaign.figures`).

Statistics (:mod:`rllib_cohet.campaign.statistics`): per cell the mean, the sample std and
Student's t 95% interval over seeds; per scenario the difference of two variants' means
with Welch's 95% interval and the p-value of the same test, Holm-adjusted over the family of
CoHet-minus-HetGPPO comparisons. A claim of the paper (the sign of a difference in its Table
1) is *reproduced*, *contradicted*, *not decidable at this budget* or *not comparable* (the
added term dominates the reward; :mod:`rllib_cohet.campaign.verdicts`).

The held-out evaluations (runs trained with ``--eval-interval``) go into one marl-eval file,
``<docs>/marl_eval.json``, and an rliable section beside the paper-metric tables
(:mod:`rllib_cohet.campaign.rliable_section`; figures in ``<docs>/rliable/``).

:func:`write_report` joins one function per section of the page, in its order.
"""

from __future__ import annotations

import dataclasses
import datetime
import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rllib_cohet.campaign.constants import (
    COHET,
    ENDS_EARLY,
    ROOT,
    SCENARIOS,
    SEARCH_CSV,
    SMOOTHING_EPISODES,
    TABLES,
    VARIANTS,
)
from rllib_cohet.campaign.figures import curve_figure, search_figure
from rllib_cohet.campaign.job import Job
from rllib_cohet.campaign.options import CampaignOptions
from rllib_cohet.campaign.paper import (
    CLAIMS,
    FULL_ITERATION,
    PAPER_BUDGET_A,
    PAPER_BUDGET_B,
    PAPER_METRIC,
    PAPER_TABLE1,
    PAPER_TABLE2,
    PAPER_TABLE3,
    SCALE_CAUSES,
    SCALE_CAUSES_1_2,
    SCALED_BY_AGENTS,
)
from rllib_cohet.campaign.plan import chosen_beta, done_keys, finished_rows, plan
from rllib_cohet.campaign.profiles import PROFILES
from rllib_cohet.campaign.records import RunRecord, SearchRecord, read_curve, read_records
from rllib_cohet.campaign.rliable_section import rliable_lines
from rllib_cohet.campaign.schedule import format_duration, job_seconds
from rllib_cohet.campaign.statistics import (
    holm_adjust,
    mean_interval,
    welch_detectable,
    welch_p_value,
)
from rllib_cohet.campaign.sweep_log import read_log
from rllib_cohet.campaign.verdicts import (
    NOT_COMPARABLE,
    NOT_COMPARABLE_RATIO,
    adjusted_verdict,
    dominated,
    verdict,
)
from rllib_cohet.campaign.versions import (
    cell_tag,
    report_rows,
    settings_versions,
    tag,
    versions_lines,
)
from rllib_cohet.runs import FINAL_ITERATIONS


@dataclass(frozen=True)
class _Records:
    """What every section reads: the options (every scenario with rows) and the CSVs."""

    options: CampaignOptions
    t1: list[RunRecord]
    t3: list[RunRecord]
    searched: list[SearchRecord]
    rel: Path  # --docs as the markdown links it

    @property
    def groups(self) -> dict[tuple[str, str], list[RunRecord]]:
        """Table 1's rows per (scenario, label)."""
        groups: dict[tuple[str, str], list[RunRecord]] = {}
        for r in self.t1:
            groups.setdefault((r.scenario, _label(r)), []).append(r)
        return groups

    @property
    def episode(self) -> int:
        """Steps of an episode: one whole episode per sub-env per iteration."""
        return self.options.batch // self.options.envs


def _label(r: RunRecord) -> str:
    """``cohet_team`` at the authors' beta; ``cohet_team (beta 5 percent)`` at a searched one."""
    if r.beta_source == "searched":
        return f"{r.variant} (beta {r.beta} {r.beta_mode})"
    return r.variant


def _cell(values: Sequence[float]) -> str:
    x = [v for v in values if v == v]
    if not x:
        return "n/a"
    ci = mean_interval(x)
    std = statistics.stdev(x) if len(x) > 1 else 0.0
    band = f"[{ci.low:.3g}, {ci.high:.3g}]" if len(x) > 1 else "[n/a]"
    return f"{ci.estimate:.3g} ± {std:.2g} {band} (n={len(x)})"


def _finite(values: Sequence[float]) -> list[float]:
    return [v for v in values if v == v]


def _r_ext_scale(rec: _Records, scenario: str) -> float:
    """HetGPPO's final agent return per agent-step of the episode (signed; NaN: no rows)."""
    het = _finite([r.agent_return for r in rec.groups.get((scenario, "hetgppo"), [])])
    return float(np.mean(het)) / rec.episode if het else math.nan


def _added_ratio(rec: _Records, scenario: str, label: str) -> float:
    """|mean added term| / |r_ext scale| per agent-step of one Table-1 cell (NaN: no r_int,
    e.g. IPPO and HetGPPO, or no HetGPPO rows; inf where the r_ext scale is 0)."""
    added = _finite([r.r_int_added for r in rec.groups.get((scenario, label), [])])
    r_ext = _r_ext_scale(rec, scenario)
    if not added or r_ext != r_ext:
        return math.nan
    size = abs(float(np.mean(added)))
    return size / abs(r_ext) if r_ext else (math.inf if size else math.nan)


def _sci(x: float) -> str:
    """6e7 for 60000000."""
    return f"{x:.0e}".replace("e+0", "e").replace("e+", "e")


def _budget(iterations: int, batch: int) -> str:
    steps = iterations * batch
    return (f"{iterations} iterations x {batch:,} = {steps:,} env steps per run "
            f"(1/{PAPER_BUDGET_A / steps:.0f} of the paper's {_sci(PAPER_BUDGET_A)} under "
            f"reading A, {steps / PAPER_BUDGET_B:.3g}x its {_sci(PAPER_BUDGET_B)} under "
            "reading B)")


def _left_line(missing: Sequence, seconds: Sequence[float | None]) -> list[str]:
    """The report's line on what is left: the pending jobs' expected seconds in all (one
    after another, and two at a time) and the longest one; none when nothing is left."""
    if not missing:
        return []
    if any(s is None for s in seconds):
        return [f"- Left: {len(missing)} jobs, not estimated yet (no run has finished)."]
    total = sum(seconds)
    longest = max(range(len(missing)), key=lambda i: seconds[i])
    return [f"- Left: {len(missing)} jobs, about {format_duration(total)} of runs one after "
            f"another, {format_duration(total / 2)} two at a time (the estimates of "
            "`--time-limit`, `rllib_cohet/campaign/schedule.py`); the longest: "
            f"{missing[longest].key}, about {format_duration(seconds[longest])}."]


def _header(rec: _Records) -> list[str]:
    return [
        "# Reproducing the paper: CoHet as its authors ran it", "",
        "Written by `rllib reproduce --report-only` from the CSVs in "
        f"[`{rec.rel}/`]({rec.rel}/) (one row per finished run). Do not edit by hand: rerun "
        f"it. Written {datetime.date.today().isoformat()}.", "",
        "## The budget: two readings", "",
        "The paper does not pin its budget down: its text gives a batch of 60000 env steps, "
        "\"1000 episodes\" of at most 200 steps and, for Figure 4, \"after 1000 "
        "iterations\"; Table 1's caption says \"after 2 x 10^5 environment steps\". Neither "
        "reading below is established.", "",
        f"- **Reading A** (the text): 1000 iterations x 60000 = **{_sci(PAPER_BUDGET_A)} env "
        "steps per run**; the caption's 2e5 is then one sub-env's timeline (1000 x 200, one "
        "200-step episode in each of 300 sub-envs per iteration).",
        f"- **Reading B** (the caption, literally): **{_sci(PAPER_BUDGET_B)} env steps per "
        "run** in all, about 3.3 iterations of 60000, which contradicts Figure 4's 1000 "
        "iterations.", "",
        "What each means for the verdicts below. Under A, a run here is a small fraction of a "
        "paper run: a verdict tests the claim early in training, a *not decidable* one says "
        "nothing about the claim at 6e7, and returns far from the paper's are expected where "
        "our curves (Figure 3) still rise at the end. Under B, a run here has the paper's "
        "budget, with as many gradient steps per env step as its settings (*Profile* below): "
        "a verdict tests the claim at the paper's own budget, and what still separates our "
        "numbers from the paper's is the reward scale of the VMAS version (*The metric*) and "
        "the reference profile (docs/reference_profile.md). Every budget below is given "
        "against both readings.", "",
    ]


def _budget_lines(o: CampaignOptions) -> list[str]:
    iters_search, iters3 = o.iterations(o.search_steps), o.iterations(o.table3_steps)
    search = (_budget(iters_search, o.batch).replace("per run", "per trial") + "; seeds "
              + ", ".join(map(str, o.search_seeds)) + ".") if iters_search else "off."
    return [
        f"- Table 1 and Table 2: {_budget(o.iterations(o.steps), o.batch)}; "
        f"seeds 0..{o.seeds - 1}.",
        f"- Beta search: {search}",
        f"- Table 3: {_budget(iters3, o.batch)}; seeds 0..{o.table3_seeds - 1}."
        if iters3 else "- Table 3: off.",
        f"- Profile: `configs/{'reference/' if o.profile == 'reference' else ''}` "
        "(docs/reference_profile.md: the authors' settings, with their source). The batch is "
        f"sized down to {o.batch} env steps on {o.envs} sub-envs (one whole 200-step "
        "episode per sub-env per iteration, as the authors' 60000 on 300); minibatch "
        f"{o.minibatch or 4096} and epochs {o.epochs or 'the profile values (40-45)'}, "
        "so each env step gets the authors' epochs and gradient steps; the policy is "
        "updated 10x as often, on 10x smaller batches.",
        *_final_lines(o),
    ]


def _final_lines(o: CampaignOptions) -> list[str]:
    """What a *final* value averages, as the code computes it (rllib_cohet.runs.Run.final,
    VmasEnvRunner.get_metrics)."""
    n, k, episode = o.iterations(o.steps), FINAL_ITERATIONS, o.batch // o.envs
    fixed = [s for s in SCENARIOS if s not in ENDS_EARLY]
    return [
        f"- A *final* value is the mean of a run's last {k} iterations' values (Table 1: "
        f"iterations {n - k + 1}-{n} of {n}, the episodes that ended in env steps "
        f"{(n - k) * o.batch:,}-{n * o.batch:,}). An iteration's return is the mean over "
        "the episodes that ended in that iteration, its last "
        f"{SMOOTHING_EPISODES} at most (`VmasEnvRunner.get_metrics` logs them with the window "
        f"`metrics_num_episodes_for_smoothing`, RLlib's default {SMOOTHING_EPISODES}; RLlib's "
        "`MetricsLogger` empties a mean when it reduces an iteration's results, so no episode "
        "of an earlier iteration enters). Where every episode runs its "
        f"{episode} steps ({', '.join(fixed)}: no done condition) that is {o.envs} "
        f"episodes per iteration and {k * o.envs} per seed; where an episode can end at its "
        f"goal ({', '.join(ENDS_EARLY)}) more, each episode that ended counted once. r_int "
        "and the dynamics loss are per iteration means over its train batch, averaged over "
        f"the same {k} iterations. Returns are extrinsic; *agent* return = team return / "
        "agents.",
    ]


def _provenance(rec: _Records) -> list[str]:
    """Which code produced the rows: commits per table, and the ``-dirty`` rows of Table 1."""
    def commits(rows: Sequence) -> str:
        return f"{len(rows)} rows from {len({r.commit for r in rows})} commits"

    dirty = [r for r in rec.t1 if r.commit.endswith("-dirty")]
    listed = (": " + ", ".join(f"{r.key} ({r.commit})" for r in dirty)) if dirty else ""
    return [
        "- Provenance: each row's `commit` is the code its (last) subprocess started from; "
        "`-dirty`: with uncommitted changes to what a run executes (the package, configs, "
        f"scripts). Table 1: {commits(rec.t1)}, {len(dirty)} of them `-dirty`{listed}. "
        f"Table 3: {commits(rec.t3)}. Beta search: {commits(rec.searched)}.",
    ]


def _campaign_lines(rec: _Records) -> list[str]:
    """Jobs done and missing, the time left, the sweeps and the ``--forget``s."""
    o = rec.options
    jobs = plan(o)
    keys = done_keys(o)
    missing: list[Job] = [j for j in jobs if j.key not in keys]
    rows = finished_rows(o)
    sweeps, forgets = read_log(o.docs)
    more = f" and {len(missing) - 12} more" if len(missing) > 12 else ""
    listed = f"; missing: {', '.join(j.key for j in missing[:12])}{more}" if missing else ""
    return [
        *_provenance(rec),
        f"- Campaign: {len(jobs) - len(missing)} of {len(jobs)} jobs done{listed}.",
        *_left_line(missing, [job_seconds(j, o, rows) for j in missing]),
        "- Sweeps: " + ("; ".join(f"{s['date']} at {s['commit']}: `{s['command']}`"
                                  for s in sweeps[-6:]) or "none logged") + ".",
        *(f"- Run again from scratch (`--forget`, {f['date']} at {f['commit']}): "
          f"{', '.join(f['forgot'])}. Why: {f['why']}" for f in forgets), "",
    ]


def _table1(rec: _Records) -> list[str]:
    L = ["## Table 1: final agent return, mean ± std [95% t interval] (seeds)", "",
         "| scenario | variant | beta | profile | ours | paper |", "|---|---|---|---|---|---|"]
    ordered = sorted(rec.groups.items(), key=lambda g: (
        g[0][0], list(VARIANTS).index(g[1][0].variant), g[0][1]))
    for s in rec.options.scenarios:
        for (scen, label), rs in ordered:
            if scen != s:
                continue
            beta = f"{rs[0].beta} {rs[0].beta_mode}" if rs[0].beta else ""
            paper = PAPER_TABLE1[s][rs[0].variant] if rs[0].beta_source != "searched" else ""
            L.append(f"| {s} | {label} | {beta} | {cell_tag(rs)} | "
                     f"{_cell([r.agent_return for r in rs])} | {paper} |")
    return L


def _metric(rec: _Records) -> list[str]:
    """The paper's metric against ours, and per scenario what still separates the scales."""
    L = ["", "## The metric: the paper's and ours", "", PAPER_METRIC, "",
         "| scenario | HetGPPO, paper | HetGPPO, ours | on the paper's VMAS | what still "
         "differs, and why |", "|---|---|---|---|---|"]
    for s in rec.options.scenarios:
        rs = rec.groups.get((s, "hetgppo"), [])
        ours = _finite([r.agent_return for r in rs])
        mean = float(np.mean(ours)) if ours else math.nan
        old_vmas = _semantics(rec, s, rs) == "1.2"
        rescaled = (f"{mean / rs[0].n_agents:.3g} (ours / {rs[0].n_agents})"
                    if s in SCALED_BY_AGENTS and ours and not old_vmas else "")
        cause = SCALE_CAUSES_1_2[s] if old_vmas and s in SCALE_CAUSES_1_2 else SCALE_CAUSES[s]
        L.append(f"| {s} | {PAPER_TABLE1[s]['hetgppo']} | {mean:.3g} | {rescaled} | "
                 f"{cause} |")
    return L


def _semantics(rec: _Records, scenario: str, rows: Sequence[RunRecord]) -> str | None:
    """The ``environment.vmas_semantics`` the HetGPPO rows ``rows`` ran: their version's
    experiment file says (None: no rows, rows of several versions, or a version without a
    profile here)."""
    versions = frozenset.intersection(*(settings_versions(r, rec.options) for r in rows)) \
        if rows else frozenset()
    profile = next((p for p in PROFILES.values() if p.version in versions), None)
    if profile is None:
        return None
    from rllib_cohet.experiment import load_experiment

    path = ROOT / profile.config(scenario, "hetgppo")
    return load_experiment(path).settings.environment.vmas_semantics if path.exists() else None


def _comparisons(rec: _Records) -> list[dict]:
    """Every difference the report checks, with its Welch test and the Holm family's p."""
    rows = []
    groups = rec.groups
    for s in rec.options.scenarios:
        by = {label: [r.agent_return for r in rs] for (scen, label), rs in groups.items()
              if scen == s}
        ran = {label: [settings_versions(r, rec.options) for r in rs]
               for (scen, label), rs in groups.items() if scen == s}
        pairs = list(CLAIMS) + [(label, "hetgppo") for label in by if "(beta" in label]
        for a, b in pairs:
            if a not in by or b not in by:
                continue
            if not frozenset.intersection(*ran[a], *ran[b]):  # e.g. v1 not re-run vs v2
                rows.append({"scenario": s, "a": a, "b": b, "mixed": " vs ".join(
                    cell_tag(groups[(s, x)]) for x in (a, b))})
                continue
            ratios = _finite([_added_ratio(rec, s, x) for x in (a, b)
                              if x.split(" (")[0] in COHET])
            ratio = max(ratios) if ratios else math.nan
            rows.append({
                "scenario": s, "a": a, "b": b, "ratio": ratio,
                "sign": PAPER_TABLE1[s][a.split(" (")[0]] - PAPER_TABLE1[s][b],
                "family": a.split(" (")[0] in COHET and b == "hetgppo",
                "p": welch_p_value(by[a], by[b]), "a_values": by[a], "b_values": by[b]})
    family = [row for row in rows if row.get("family")]
    for row, p in zip(family, holm_adjust([row["p"] for row in family]), strict=True):
        row["p_holm"] = p
    return rows


def _p(p: float) -> str:
    return "n/a" if p != p else f"{p:.2g}"


def _differences(rec: _Records) -> list[str]:
    rows = _comparisons(rec)
    m = sum(row.get("family", False) and row["p"] == row["p"] for row in rows)
    L = ["", "## Differences of means against HetGPPO (Welch 95% interval)", "",
         "Verdict per claim: *reproduced* (our interval excludes 0 on the side of the "
         "paper's Table 1), *contradicted* (it excludes 0 on the other side), *not "
         "decidable at this budget* (it contains 0), *not comparable* (a CoHet side's added "
         f"term beta r_int is more than {NOT_COMPARABLE_RATIO:g}x |r_ext| per agent-step, "
         "Table 2: that reward is mostly the intrinsic term, so its return tests that "
         f"configuration's beta, not the paper's claim; at {NOT_COMPARABLE_RATIO:g}x the "
         f"added term is {NOT_COMPARABLE_RATIO / (NOT_COMPARABLE_RATIO + 1):.0%} of the "
         "reward's magnitude, and Table 2's r_ext scale is a lower bound on mean "
         "|r_ext|, so ratios of 1-2 can be its slack; `rllib_cohet/campaign/verdicts.py`). "
         "The paper's claim is that both CoHet "
         "variants beat HetGPPO in all six scenarios. *p* is the two-sided p-value of the "
         "same Welch test (p < 0.05 exactly when the interval excludes 0). *Holm*: the "
         f"p-value Holm-adjusted over the family of the {m} CoHet - HetGPPO comparisons "
         "below (the authors' and the searched betas), and the verdict it gives at 0.05; "
         "the other rows are outside that family. *Detectable* is the smallest true "
         "difference these seeds would find with 80% power (Welch's test at 95%, the "
         "variances observed: (t_{0.975,ν} + t_{0.8,ν}) se): what a verdict of *not "
         "decidable* could have missed. *Not compared*: the two cells ran different "
         "profile versions' settings (a cell not re-run yet against one that was; "
         "Table 1's profile column): their difference would be the settings', so it is "
         "left out of the tests and of the family.", "",
         "| scenario | difference | paper | ours [95% CI] | p | detectable | verdict | "
         "Holm p | Holm verdict |", "|---|---|---|---|---|---|---|---|---|"]
    for row in rows:
        if "mixed" in row:
            L.append(f"| {row['scenario']} | {row['a']} - {row['b']} | | not compared "
                     f"({row['mixed']}) | | | not compared | | |")
            continue
        text, v, holm = _claim(row)
        delta = welch_detectable(row["a_values"], row["b_values"])
        holm = f"{_p(row['p_holm'])} | {holm}" if row["family"] else f"| {holm}"
        L.append(f"| {row['scenario']} | {row['a']} - {row['b']} | {row['sign']:+.3g} | "
                 f"{text} | {_p(row['p'])} | "
                 f"{'n/a' if delta != delta else f'{delta:.3g}'} | {v} | {holm} |")
    return L


def _claim(row: dict) -> tuple[str, str, str]:
    """(Welch interval, verdict, Holm verdict) of one compared row of :func:`_comparisons`;
    the Holm verdict of a row outside the family says so."""
    a, b = row["a_values"], row["b_values"]
    text, v = verdict(a, b, row["sign"], row["ratio"])
    if row["family"]:
        est = float(np.mean(_finite(a)) - np.mean(_finite(b))) if _finite(a) and _finite(b) \
            else math.nan
        holm = adjusted_verdict(est, row["p_holm"], row["sign"], row["ratio"])
    else:
        holm = NOT_COMPARABLE if dominated(row["ratio"]) else "outside the family"
    return text, v, holm


def _rerun(rec: _Records) -> list[str]:
    """The paper's claims (each CoHet variant at the authors' beta minus HetGPPO) as the older
    version's rows alone give them (that version's own report) beside this report's: what
    the re-run changed. Nothing for a profile without an older version."""
    spec = rec.options.spec
    older = next((p for p in PROFILES.values() if p.version == spec.carried_from), None)
    if older is None:
        return []
    old_rec = _records(dataclasses.replace(rec.options, profile=older.name))
    old, new = ({(r["scenario"], r["a"]): r for r in _comparisons(x) if r["b"] == "hetgppo"}
                for x in (old_rec, rec))
    v_old, v_new = tag(older.version), tag(spec.version)
    L = ["", f"## The re-run: CoHet - HetGPPO under {v_old} and under {v_new}", "",
         f"The paper's claims (each CoHet variant at the authors' beta above HetGPPO; the "
         f"paper's difference in brackets), from the `{v_old}` rows alone (the report of "
         f"`--profile {older.name}`) and from this report's rows. The *cells* column gives "
         f"the versions the {v_new} side read (Table 1's profile column), CoHet's then "
         f"HetGPPO's: a pair whose cells are both still `{v_old}` has not been re-run yet, "
         "and its two sides agree. Each side's Holm verdict is over its own report's family.",
         "",
         f"| scenario | difference (paper) | {v_old} [95% CI] | {v_old} verdict | "
         f"{v_old} Holm | cells | {v_new} [95% CI] | {v_new} verdict | {v_new} Holm |",
         "|---|---|---|---|---|---|---|---|---|"]
    for s in rec.options.scenarios:
        for a in COHET:
            sides = [old.get((s, a)), new.get((s, a))]
            if not any(sides):
                continue
            paper = PAPER_TABLE1[s][a] - PAPER_TABLE1[s]["hetgppo"]
            cells = ["n/a | n/a | n/a" if r is None else
                     f"not compared ({r['mixed']}) | | " if "mixed" in r else
                     " | ".join(_claim(r)) for r in sides]
            tags = " vs ".join(cell_tag(rec.groups.get((s, x), [])) or "n/a"
                               for x in (a, "hetgppo"))
            L.append(f"| {s} | {a} - hetgppo ({paper:+.3g}) | {cells[0]} | {tags} | "
                     f"{cells[1]} |")
    return L


def _table2(rec: _Records) -> list[str]:
    L = ["", "## Table 2: mean intrinsic reward per agent-step (final)", "",
         "*added* is the term that entered the reward (with `beta_mode: percent`, r_int "
         "scaled to at most beta % of the agent's largest |r_ext| in the episode; the "
         "paper's Table 2 is comparable to this column, the authors' code logged it), *raw* "
         "is r_int itself (Eq. 6 or its self variant). CoHet at the authors' beta. *r_ext "
         "(HetGPPO)* is the scale the added term competes with: HetGPPO's final agent "
         f"return over the {rec.episode}-step episode, per agent-step (a lower bound where "
         "episodes end early).", "",
         "| scenario | team added | self added | team raw | self raw | paper team | "
         "paper self | r_ext (HetGPPO) |", "|---|---|---|---|---|---|---|---|"]
    groups, dwarfed = rec.groups, []
    for s in rec.options.scenarios:
        rs = {v: groups.get((s, v), []) for v in COHET}
        if not any(rs.values()):
            continue
        cells = [_cell([r.r_int_added for r in rs[v]]) for v in COHET]
        cells += [_cell([r.r_int_raw for r in rs[v]]) for v in COHET]
        L.append(f"| {s} | " + " | ".join(cells) + f" | {PAPER_TABLE2[s][0]} | "
                 f"{PAPER_TABLE2[s][1]} | {_r_ext_scale(rec, s):.3g} |")
        for v in COHET:
            ratio = _added_ratio(rec, s, v)
            if ratio > 1:  # False where it is nan
                mark = ", not comparable" if dominated(ratio) else ""
                dwarfed.append(f"{s} {v} ({ratio:.3g}x{mark})")
    return L + _dwarfed_note(dwarfed)


def _dwarfed_note(dwarfed: list[str]) -> list[str]:
    if not dwarfed:
        return []
    return ["", "Where |added| is larger than |r_ext|, the intrinsic term is the larger part "
            "of the reward CoHet trains on at the authors' beta (|added| / |r_ext|): "
            + ", ".join(dwarfed) + f". Above {NOT_COMPARABLE_RATIO:g}x the verdicts call the "
            "cell *not comparable*. Here r_int enters the reward before GAE, as Algorithm 1 "
            "says (r_total = r_ext + beta r_int), so it reaches the PPO update. In the "
            "authors' code it depends on the version: their master branch adds beta r_int "
            "after GAE has produced the advantages and value targets, where it does not reach "
            "the update; their branch `gae-post` (commit 1842a02, 2023-10-31) adds it before "
            "GAE, as Algorithm 1 says. Which version produced the paper is not known "
            "(docs/reference_profile.md). The beta search below runs the same variants at "
            "other betas."]


def _curves(docs: Path, records: list[RunRecord]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for r in records:
        path = docs / "curves" / f"{r.key}.csv"
        if path.is_file():
            out.setdefault(_label(r), []).append(read_curve(path))
    return out


def _figures(rec: _Records) -> list[str]:
    """Figure 3 (a PNG per scenario) and Figure 4 (joint passage)."""
    docs = rec.options.docs
    L = ["", "## Figure 3: learning curves (mean and 95% t band over seeds)", ""]
    for s in rec.options.scenarios:
        curves = _curves(docs, [r for r in rec.t1 if r.scenario == s])
        path = curve_figure(docs / f"figure3_{s}.png",
                            [(f"{s}: agent return", "env_steps", "agent_return", curves)])
        if path:
            L.append(f"![{s}]({rec.rel}/{path.name})")
    jp = _curves(docs, [r for r in rec.t1 if r.scenario == "joint_passage"
                        and r.variant in COHET and r.beta_source == "authors"])
    path = curve_figure(docs / "figure4_joint_passage.png",
                        [("joint passage: dynamics model loss", "iteration", "dynamics_loss",
                          jp), ("joint passage: raw r_int", "iteration", "r_int_raw", jp)])
    return L + ["", "## Figure 4: joint passage, dynamics loss and r_int", "",
                f"![figure 4]({rec.rel}/{path.name})" if path
                else "(no joint passage CoHet runs yet)"]


def _table3(rec: _Records) -> list[str]:
    o = rec.options
    iters3 = o.iterations(o.table3_steps) or max((r.iterations for r in rec.t3), default=0)
    if not iters3:
        return []
    L = ["", f"## Table 3: CoHet_team on navigation, 1-16 agents "
         f"({_budget(iters3, o.batch)}; profile {cell_tag(rec.t3) or 'n/a'})", "",
         "| agents | agent return | raw r_int | paper |", "|---|---|---|---|"]
    for n in o.table3_agents:
        rs = [r for r in rec.t3 if r.n_agents == n]
        cells = (f"{_cell([r.agent_return for r in rs])} | {_cell([r.r_int_raw for r in rs])}"
                 if rs else "not run yet | ")
        L.append(f"| {n} | {cells} | {PAPER_TABLE3.get(n, '')} |")
    return L


def _search_rows(rec: _Records, s: str, v: str) -> list[str]:
    """The beta search table's rows of one scenario and variant (one per mode searched)."""
    grid = rec.options.search_grid()
    have = {(r.beta_mode, r.beta) for r in rec.searched if (r.scenario, r.variant) == (s, v)}
    missing = sum(cell not in have for cell in grid)
    pick = chosen_beta(rec.searched, s, v) if not missing else None
    L = []
    for mode in ("percent", "plain"):
        sel = [r for r in rec.searched if (r.scenario, r.variant, r.beta_mode) ==
               (s, v, mode) and r.agent_return == r.agent_return]
        if not sel:
            continue
        cells = "; ".join(
            f"{b:g}: {statistics.mean(r.agent_return for r in sel if r.beta == b):.3g}"
            f" ({sum(r.beta == b for r in sel)})" for b in sorted({r.beta for r in sel}))
        mark = (f"beta {pick[0]:g} {pick[1]}" if pick and pick[1] == mode else
                f"waits for {missing} of {len(grid)} betas" if missing else "")
        L.append(f"| {s} | {v} | {mode} | {cells} | {mark} |")
    return L


def _beta_search(rec: _Records) -> list[str]:
    L = ["", "## Beta search", "",
         "Mean final agent return over the search seeds per (beta, mode); the pick is the "
         "best mean (the authors' beta is also run in Table 1 whatever the pick).", "",
         "| scenario | variant | mode | beta: mean agent return (trials) | pick |",
         "|---|---|---|---|---|"]
    plots = []  # after the table: an image between its rows would end it
    for s in rec.options.scenarios:
        for v in COHET:
            L += _search_rows(rec, s, v)
        path = search_figure(rec.options.docs / f"beta_search_{s}.png", rec.searched, s)
        if path:
            plots.append(f"![beta search {s}]({rec.rel}/{path.name})")
    for p in plots:
        L += ["", p]
    return L


def _heterogeneity(rec: _Records) -> list[str]:
    """HetGPPO, HomGPPO and CoHet_team: return, SND and return under obs_noise
    (:mod:`rllib_cohet.campaign.heterogeneity`), only where its CSV exists."""
    from rllib_cohet.campaign.heterogeneity import CSV_NAME, read_rows, report_lines

    return report_lines(read_rows(rec.options.docs / CSV_NAME), str(rec.rel))


def _full_budget() -> list[str]:
    return [
        "", "## What a full-budget run needs", "", FULL_ITERATION, "",
        "```bash",
        "# reading A of the budget. One GPU machine: VMAS and the learner on CUDA, the",
        "# authors' batch, 1000 iterations",
        "OMP_NUM_THREADS=1 rllib reproduce --steps 60000000 --batch 60000 --envs 300 \\",
        "    --search-steps 6000000 --table3-steps 60000000 --jobs 1 \\",
        "    --set environment.device=cuda --set runner.num_gpus_per_learner=1",
        "# a Ray cluster (tune_experiments/cluster/*.yaml, which install this checkout in",
        "# ~/rllib-cohet on every node): on the head, all runs at once",
        "ray exec tune_experiments/cluster/aws.yaml 'cd ~/rllib-cohet && OMP_NUM_THREADS=1 \\",
        "    rllib reproduce --ray-address auto --steps 60000000 --batch 60000 \\",
        "    --envs 300 --jobs 32' --tmux",
        "# or as a Ray job from this checkout, through the dashboard's SSH tunnel",
        "ray job submit --working-dir . -- rllib reproduce --ray-address auto \\",
        "    --steps 60000000 --batch 60000 --envs 300 --jobs 32",
        "```", "",
        "The CUDA flags have not run on a GPU in this project (no GPU machine was lent); "
        "`python benchmarks/gpu_check.py` is the first thing to run on one.", "",
    ]


def _project_profile(results_md: Path) -> list[str]:
    return [
        "## The project profile (earlier sweep, not the authors' settings)", "",
        "The sweep of 2026-12-13 ran `configs/` (the project's own settings: beta 0.05 "
        "plain, L2 error, shared critic, heterogeneity presets, lr 3e-4) at 48,000 env "
        "steps per run (1/1250 of 6e7), 3 seeds, with RLlib's MLP as IPPO. Its tables, "
        "figures and discussion: [results_project_profile.md](results_project_profile.md).",
        "", *_project_table(results_md.parent / "results_project_profile.md")]


def _project_table(path: Path) -> list[str]:
    """The headline table of the project-profile sweep (between its markers)."""
    if not path.is_file():
        return []
    text = path.read_text()
    begin, end = "<!-- headline:begin -->", "<!-- headline:end -->"
    if begin not in text or end not in text:
        return []
    return text.split(begin, 1)[1].split(end, 1)[0].strip().splitlines()


def _records(options: CampaignOptions) -> _Records:
    """The CSVs, and the options widened to every scenario they hold rows of."""
    docs = options.docs
    t1 = report_rows(read_records(docs / TABLES["table1"], RunRecord), options)
    t3 = report_rows(read_records(docs / TABLES["table3"], RunRecord), options)
    searched = report_rows(read_records(docs / SEARCH_CSV, SearchRecord), options)
    held = {r.scenario for r in [*t1, *t3, *searched]}
    order = [*options.spec.scenarios, *(s for s in SCENARIOS if s not in options.spec.scenarios)]
    wide = dataclasses.replace(options, scenarios=tuple(
        s for s in order if s in options.scenarios or s in held))
    parent = options.results_md.parent
    rel = docs.relative_to(parent) if docs.is_relative_to(parent) else docs
    return _Records(wide, t1, t3, searched, rel)


def write_report(options: CampaignOptions) -> Path:
    """Writes ``options.results_md`` and the figures; returns the markdown's path.

    It reports every scenario of ``options.scenarios`` and every scenario the CSVs hold rows
    of, in the default order: a sweep over some scenarios does not drop the others' results.
    """
    options.docs.mkdir(parents=True, exist_ok=True)
    rec = _records(options)
    lines = [*_header(rec), *_budget_lines(rec.options),
             *versions_lines(rec.options, [*rec.t1, *rec.t3, *rec.searched]),
             *_campaign_lines(rec),
             *_table1(rec), *_metric(rec), *_differences(rec), *_rerun(rec), *_table2(rec),
             *rliable_lines(options.docs, rec.t1, rec.rel), *_figures(rec),
             *_table3(rec), *_beta_search(rec), *_heterogeneity(rec), *_full_budget(),
             *_project_profile(options.results_md)]
    options.results_md.write_text("\n".join(lines) + "\n")
    return options.results_md
