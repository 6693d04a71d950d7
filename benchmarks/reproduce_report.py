"""docs/results.md and its figures, written from the campaign's CSVs alone.

Called by ``benchmarks/reproduce.py`` at the end of a sweep and by ``--report-only``. Reads
``<docs>/table1.csv``, ``table3.csv``, ``beta_search.csv`` and ``curves/*.csv``
(:mod:`reproduce_records`); writes ``--results-md`` (docs/results.md) and, into
``<docs>``, ``figure3_<scenario>.png`` (learning curves, mean and 95% t band over seeds),
``figure4_joint_passage.png`` (dynamics loss and raw r_int) and
``beta_search_<scenario>.png``.

Statistics (:mod:`rllib_cohet.confidence`): per cell the mean, the sample std and Student's
t 95% interval over seeds; per scenario the difference of two variants' means with Welch's
95% interval. A claim of the paper (the sign of a difference in its Table 1) is
*reproduced* when our interval excludes 0 on the paper's side, *contradicted* when it
excludes 0 on the other side, and *not decidable at this budget* when it contains 0.
"""

from __future__ import annotations

import argparse
import copy
import datetime
import json
import math
import statistics
from collections.abc import Sequence
from pathlib import Path

import numpy as np
from reproduce_records import RunRecord, SearchRecord, read_curve, read_records

from rllib_cohet.confidence import mean_interval, welch_detectable, welch_difference

PAPER_BUDGET = 1000 * 60000
#: The paper's Table 1 (mean episodic reward after 2e5 environment steps).
PAPER_TABLE1 = {
    "flocking": {"ippo": -0.73, "hetgppo": -0.49, "cohet_team": 0.41, "cohet_self": 0.28},
    "navigation": {"ippo": 2.93, "hetgppo": 0.75, "cohet_team": 1.97, "cohet_self": 1.80},
    "reverse_transport": {"ippo": 7.92, "hetgppo": 0.96, "cohet_team": 5.27,
                          "cohet_self": 5.13},
    "sampling": {"ippo": 26.13, "hetgppo": 17.81, "cohet_team": 34.86, "cohet_self": 31.75},
    "joint_passage": {"ippo": -112.47, "hetgppo": -55.10, "cohet_team": -2.73,
                      "cohet_self": -9.11},
    "simple_spread": {"ippo": -528.98, "hetgppo": -701.15, "cohet_team": -477.73,
                      "cohet_self": -390.18},
}
#: The paper's Table 2 (mean intrinsic reward of an agent after 1000 iterations).
PAPER_TABLE2 = {
    "flocking": (-0.0013, -0.0023), "navigation": (-0.0052, -0.0027),
    "reverse_transport": (-0.0011, -0.0050), "sampling": (-0.2289, -1.118),
    "simple_spread": (-0.3458, -0.1890), "joint_passage": (-0.0145, -0.0249),
}
#: The paper's Table 3 (CoHet_team, navigation, mean episodic reward after 1000 episodes).
PAPER_TABLE3 = {1: 0.9983, 2: 1.6803, 3: 1.7812, 4: 1.9698, 8: 2.6768, 16: 2.9670}
#: Differences checked against the paper's Table 1: (a, b) means mean(a) - mean(b).
CLAIMS = (("cohet_team", "hetgppo"), ("cohet_self", "hetgppo"), ("ippo", "hetgppo"),
          ("cohet_team", "cohet_self"))
#: The 60000-step reference iteration measured on this project's 2-core CPU machine.
FULL_ITERATION = (
    "One 60000-step iteration of the reference profile (sampling, CoHet_team, 300 sub-envs, "
    "minibatch 4096, 45 epochs) took 119.8 s and 130.5 s on one core of the 2-core CPU "
    "machine this project is developed on (commit 94d2ed6, `rllib train -f "
    "configs/reference/sampling_team.yaml --stop '{\"training_iteration\": 2}'`). 1000 "
    "iterations are therefore about 35 hours per run there, 96 runs about 3400 core-hours."
)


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


def _groups(records: list[RunRecord]) -> dict[tuple[str, str], list[RunRecord]]:
    groups: dict[tuple[str, str], list[RunRecord]] = {}
    for r in records:
        groups.setdefault((r.scenario, _label(r)), []).append(r)
    return groups


def verdict(a: Sequence[float], b: Sequence[float], paper_sign: float) -> tuple[str, str]:
    """(Welch interval text, claim verdict) for mean(a) - mean(b) against the paper's sign."""
    a, b = [v for v in a if v == v], [v for v in b if v == v]
    if len(a) < 2 or len(b) < 2:
        return "n/a", "too few seeds"
    ci = welch_difference(a, b)
    text = f"{ci.estimate:.3g} [{ci.low:.3g}, {ci.high:.3g}]"
    if not ci.excludes_zero:
        return text, "not decidable at this budget"
    return text, "reproduced" if (ci.estimate > 0) == (paper_sign > 0) else "contradicted"


def _budget(iterations: int, batch: int) -> str:
    steps = iterations * batch
    return (f"{iterations} iterations x {batch:,} = {steps:,} env steps per run "
            f"(1/{PAPER_BUDGET / steps:.0f} of the paper's 6e7)")


def _band_plot(ax, curves: list[dict[str, np.ndarray]], x: str, y: str, label: str) -> None:
    """Mean over runs of ``y`` against ``x`` with a 95% t band (rows where all runs have y)."""
    rows = min(len(c[y]) for c in curves)
    xs = np.nanmean([c[x][:rows] for c in curves], axis=0)
    ys = np.array([c[y][:rows] for c in curves])
    keep = ~np.isnan(ys).any(axis=0)
    if not keep.any():
        return
    mean = ys[:, keep].mean(axis=0)
    line = ax.plot(xs[keep], mean, label=f"{label} (n={len(curves)})")[0]
    if len(curves) > 1:
        cis = [mean_interval(col) for col in ys[:, keep].T]
        ax.fill_between(xs[keep], [c.low for c in cis], [c.high for c in cis],
                        color=line.get_color(), alpha=0.2)


def _figure(path: Path, panels: list[tuple[str, str, str, dict[str, list]]]) -> Path | None:
    """One PNG with a panel per (title, x, y, {label: curves}); None when nothing to draw."""
    panels = [p for p in panels if p[3]]
    if not panels:
        return None
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.5 * len(panels), 4.2), layout="constrained")
    for k, (title, x, y, groups) in enumerate(panels):
        ax = fig.add_subplot(1, len(panels), k + 1)
        for label, curves in groups.items():
            _band_plot(ax, curves, x, y, label)
        ax.set_title(title)
        ax.set_xlabel(x.replace("_", " "))
        ax.set_ylabel(y.replace("_", " "))
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=100)
    return path


def _curves(docs: Path, records: list[RunRecord]) -> dict[str, list[dict]]:
    out: dict[str, list[dict]] = {}
    for r in records:
        path = docs / "curves" / f"{r.key}.csv"
        if path.is_file():
            out.setdefault(_label(r), []).append(read_curve(path))
    return out


def _search_plot(path: Path, rows: list[SearchRecord], scenario: str) -> Path | None:
    rows = [r for r in rows if r.scenario == scenario and r.agent_return == r.agent_return]
    if not rows:
        return None
    from matplotlib.figure import Figure

    modes = sorted({r.beta_mode for r in rows})
    fig = Figure(figsize=(5.5 * len(modes), 4.0), layout="constrained")
    for k, mode in enumerate(modes):
        ax = fig.add_subplot(1, len(modes), k + 1)
        for variant in sorted({r.variant for r in rows}):
            sel = [r for r in rows if r.variant == variant and r.beta_mode == mode]
            betas = sorted({r.beta for r in sel})
            if not betas:
                continue
            means = [statistics.mean(r.agent_return for r in sel if r.beta == b) for b in betas]
            line = ax.plot(betas, means, marker="o", label=f"{variant} (mean)")[0]
            ax.scatter([r.beta for r in sel], [r.agent_return for r in sel], s=12, alpha=0.5,
                       color=line.get_color())
        ax.set_xscale("log")
        ax.set_xlabel(f"beta ({mode} mode)")
        ax.set_ylabel("final agent return")
        ax.set_title(f"{scenario}: beta search, {mode}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
    fig.savefig(path, dpi=100)
    return path


def _left_line(missing: Sequence, seconds: Sequence[float | None]) -> list[str]:
    """The report's line on what is left: the pending jobs' expected seconds in all (one
    after another, and two at a time) and the longest one; none when nothing is left."""
    from reproduce_schedule import format_duration

    if not missing:
        return []
    if any(s is None for s in seconds):
        return [f"- Left: {len(missing)} jobs, not estimated yet (no run has finished)."]
    total = sum(seconds)
    longest = max(range(len(missing)), key=lambda i: seconds[i])
    return [f"- Left: {len(missing)} jobs, about {format_duration(total)} of runs one after "
            f"another, {format_duration(total / 2)} two at a time (the estimates of "
            "`--time-limit`, `benchmarks/reproduce_schedule.py`); the longest: "
            f"{missing[longest].key}, about {format_duration(seconds[longest])}."]


def write_report(args: argparse.Namespace) -> Path:
    """Writes ``args.results_md`` and the figures; returns the markdown's path.

    It reports every scenario of ``args.scenarios`` and every scenario the CSVs hold rows
    of, in the default order: a sweep over some scenarios does not drop the others' results.
    """
    from reproduce import (COHET, SCENARIOS, SEARCH_CSV, SWEEP_LOG, TABLES, VARIANTS,
                           chosen_beta, done_keys, finished_rows, job_seconds, plan)

    docs: Path = args.docs
    docs.mkdir(parents=True, exist_ok=True)
    t1 = read_records(docs / TABLES["table1"], RunRecord)
    t3 = read_records(docs / TABLES["table3"], RunRecord)
    searched = read_records(docs / SEARCH_CSV, SearchRecord)
    held = {r.scenario for r in [*t1, *t3, *searched]}
    args = copy.copy(args)
    args.scenarios = [s for s in SCENARIOS if s in args.scenarios or s in held]
    jobs = plan(args)
    keys = done_keys(args)
    missing = [j for j in jobs if j.key not in keys]
    rows = finished_rows(args)
    log = docs / SWEEP_LOG
    logged = [json.loads(line) for line in log.read_text().splitlines()] if log.is_file() else []
    sweeps = [e for e in logged if "command" in e]
    forgets = [e for e in logged if "forgot" in e]
    rel = docs.relative_to(args.results_md.parent) if docs.is_relative_to(
        args.results_md.parent) else docs
    iters = math.ceil(args.steps / args.batch)
    iters_search = math.ceil(args.search_steps / args.batch) if args.search_steps else 0
    iters3 = math.ceil(args.table3_steps / args.batch) if args.table3_steps else 0
    episode = args.batch // args.envs  # one whole episode per sub-env per iteration

    L: list[str] = [
        "# Reproducing the paper: CoHet as its authors ran it", "",
        "Written by `python benchmarks/reproduce.py --report-only` from the CSVs in "
        f"[`{rel}/`]({rel}/) (one row per finished run). Do not edit by hand: rerun it. "
        f"Written {datetime.date.today().isoformat()}.", "",
        "## The budget", "",
        "The paper trains with a batch of 60000 env steps for 1000 iterations, and says each "
        "of its 1000 episodes lasted at most 200 steps; Table 1's caption says \"after 2 x "
        "10^5 environment steps\". These agree if one iteration collects one 200-step "
        "episode in each of 300 sub-envs: 1000 x 200 = 2e5 steps along one environment's "
        "timeline, and **1000 x 60000 = 6e7 env steps in total per run**. Every budget below "
        "is in env steps in total and as a fraction of 6e7.", "",
        f"- Table 1 and Table 2: {_budget(iters, args.batch)}; seeds 0..{args.seeds - 1}.",
        f"- Beta search: {_budget(iters_search, args.batch).replace('per run', 'per trial')}; "
        "seeds "
        f"{', '.join(map(str, args.search_seeds))}." if iters_search else "- Beta search: off.",
        f"- Table 3: {_budget(iters3, args.batch)}; seeds 0..{args.table3_seeds - 1}."
        if iters3 else "- Table 3: off.",
        f"- Profile: `configs/{'reference/' if args.profile == 'reference' else ''}` "
        "(docs/reference_profile.md: the authors' settings, with their source). The batch is "
        f"sized down to {args.batch} env steps on {args.envs} sub-envs (one whole 200-step "
        "episode per sub-env per iteration, as the authors' 60000 on 300); minibatch "
        f"{args.minibatch or 4096} and epochs {args.epochs or 'the profile values (40-45)'}, "
        "so each env step gets the authors' epochs and gradient steps; the policy is "
        "updated 10x as often, on 10x smaller batches.",
        "- A *final* value is the mean of a run's last 3 iterations (here 90 episodes per "
        "seed). Returns are extrinsic; *agent* return = team return / agents.",
        "- Each row's `commit` is the code its (last) subprocess started from; `-dirty`: with "
        "uncommitted changes to what a run executes (the package, configs, scripts).",
        f"- Campaign: {len(jobs) - len(missing)} of {len(jobs)} jobs done"
        + (f"; missing: {', '.join(j.key for j in missing[:12])}"
           + (f" and {len(missing) - 12} more" if len(missing) > 12 else "") if missing
           else "") + ".",
        *_left_line(missing, [job_seconds(j, args, rows) for j in missing]),
        "- Sweeps: " + ("; ".join(f"{s['date']} at {s['commit']}: `{s['command']}`"
                                  for s in sweeps[-6:]) or "none logged") + ".",
        *(f"- Run again from scratch (`--forget`, {f['date']} at {f['commit']}): "
          f"{', '.join(f['forgot'])}. Why: {f['why']}" for f in forgets), "",
    ]

    groups = _groups(t1)
    L += ["## Table 1: final agent return, mean ± std [95% t interval] (seeds)", "",
          "| scenario | variant | beta | ours | paper |", "|---|---|---|---|---|"]
    for s in args.scenarios:
        for (scen, label), rs in sorted(groups.items(), key=lambda g: (
                g[0][0], list(VARIANTS).index(g[1][0].variant), g[0][1])):
            if scen != s:
                continue
            beta = f"{rs[0].beta} {rs[0].beta_mode}" if rs[0].beta else ""
            paper = PAPER_TABLE1[s][rs[0].variant] if rs[0].beta_source != "searched" else ""
            L.append(f"| {s} | {label} | {beta} | {_cell([r.agent_return for r in rs])} | "
                     f"{paper} |")
    L += ["", "## Differences of means against HetGPPO (Welch 95% interval)", "",
          "Verdict per claim: *reproduced* (our interval excludes 0 on the side of the "
          "paper's Table 1), *contradicted* (it excludes 0 on the other side), *not "
          "decidable at this budget* (it contains 0). The paper's claim is that both CoHet "
          "variants beat HetGPPO in all six scenarios. *Detectable* is the smallest true "
          "difference these seeds would find with 80% power (Welch's test at 95%, the "
          "variances observed: (t_{0.975,ν} + t_{0.8,ν}) se): what a verdict of *not "
          "decidable* could have missed.", "",
          "| scenario | difference | paper | ours [95% CI] | detectable | verdict |",
          "|---|---|---|---|---|---|"]
    for s in args.scenarios:
        by = {label: [r.agent_return for r in rs] for (scen, label), rs in groups.items()
              if scen == s}
        pairs = list(CLAIMS) + [(label, "hetgppo") for label in by if "(beta" in label]
        for a, b in pairs:
            if a not in by or b not in by:
                continue
            base_a = a.split(" (")[0]
            sign = PAPER_TABLE1[s][base_a] - PAPER_TABLE1[s][b]
            text, v = verdict(by[a], by[b], sign)
            delta = welch_detectable(by[a], by[b])
            L.append(f"| {s} | {a} - {b} | {sign:+.3g} | {text} | "
                     f"{'n/a' if delta != delta else f'{delta:.3g}'} | {v} |")
    L += ["", "## Table 2: mean intrinsic reward per agent-step (final)", "",
          "*added* is the term that entered the reward (with `beta_mode: percent`, r_int "
          "scaled to at most beta % of the agent's largest |r_ext| in the episode; the "
          "paper's Table 2 is comparable to this column, the authors' code logged it), *raw* "
          "is r_int itself (Eq. 6 or its self variant). CoHet at the authors' beta. *r_ext "
          "(HetGPPO)* is the scale the added term competes with: HetGPPO's final agent "
          f"return over the {episode}-step episode, per agent-step (a lower bound where "
          "episodes end early).", "",
          "| scenario | team added | self added | team raw | self raw | paper team | "
          "paper self | r_ext (HetGPPO) |", "|---|---|---|---|---|---|---|---|"]
    dwarfed: list[str] = []
    for s in args.scenarios:
        rs = {v: groups.get((s, v), []) for v in COHET}
        if not any(rs.values()):
            continue
        cells = [_cell([r.r_int_added for r in rs[v]]) for v in COHET]
        cells += [_cell([r.r_int_raw for r in rs[v]]) for v in COHET]
        het = [r.agent_return for r in groups.get((s, "hetgppo"), [])]
        r_ext = float(np.mean(het)) / episode if het else math.nan
        L.append(f"| {s} | " + " | ".join(cells) + f" | {PAPER_TABLE2[s][0]} | "
                 f"{PAPER_TABLE2[s][1]} | {r_ext:.3g} |")
        for v in COHET:
            added = abs(float(np.mean([r.r_int_added for r in rs[v]]))) if rs[v] else 0.0
            if added > abs(r_ext):  # False where r_ext is nan
                dwarfed.append(f"{s} {v} ({added / abs(r_ext):.3g}x)")
    if dwarfed:
        L += ["", "Where |added| is larger than |r_ext|, the intrinsic term is the larger part "
              "of the reward CoHet trains on at the authors' beta (|added| / |r_ext|): "
              + ", ".join(dwarfed) + ". Here r_int enters the reward before GAE, as "
              "Algorithm 1 says (r_total = r_ext + beta r_int); in the authors' most complete "
              "code it was added after GAE and never reached the PPO update "
              "(docs/reference_profile.md), so their beta was never tested at this scale. The "
              "beta search below runs the same variants at other betas."]

    L += ["", "## Figure 3: learning curves (mean and 95% t band over seeds)", ""]
    for s in args.scenarios:
        curves = _curves(docs, [r for r in t1 if r.scenario == s])
        path = _figure(docs / f"figure3_{s}.png",
                       [(f"{s}: agent return", "env_steps", "agent_return", curves)])
        if path:
            L.append(f"![{s}]({rel}/{path.name})")
    jp = _curves(docs, [r for r in t1 if r.scenario == "joint_passage"
                        and r.variant in COHET and r.beta_source == "authors"])
    path = _figure(docs / "figure4_joint_passage.png",
                   [("joint passage: dynamics model loss", "iteration", "dynamics_loss", jp),
                    ("joint passage: raw r_int", "iteration", "r_int_raw", jp)])
    L += ["", "## Figure 4: joint passage, dynamics loss and r_int", "",
          f"![figure 4]({rel}/{path.name})" if path else "(no joint passage CoHet runs yet)"]

    if iters3:
        L += ["", f"## Table 3: CoHet_team on navigation, 1-16 agents "
              f"({_budget(iters3, args.batch)})", "",
              "| agents | agent return | raw r_int | paper |", "|---|---|---|---|"]
    for n in args.table3_agents if iters3 else ():
        rs = [r for r in t3 if r.n_agents == n]
        cells = (f"{_cell([r.agent_return for r in rs])} | {_cell([r.r_int_raw for r in rs])}"
                 if rs else "not run yet | ")
        L.append(f"| {n} | {cells} | {PAPER_TABLE3.get(n, '')} |")

    L += ["", "## Beta search", "",
          "Mean final agent return over the search seeds per (beta, mode); the pick is the "
          "best mean (the authors' beta is also run in Table 1 whatever the pick).", "",
          "| scenario | variant | mode | beta: mean agent return (trials) | pick |",
          "|---|---|---|---|---|"]
    plots = []  # after the table: an image between its rows would end it
    grid = [(m, b) for m, betas in (("percent", args.search_percent),
                                    ("plain", args.search_plain)) for b in betas]
    for s in args.scenarios:
        for v in COHET:
            have = {(r.beta_mode, r.beta) for r in searched if (r.scenario, r.variant) == (s, v)}
            missing = sum(cell not in have for cell in grid)
            pick = chosen_beta(searched, s, v) if not missing else None
            for mode in ("percent", "plain"):
                sel = [r for r in searched if (r.scenario, r.variant, r.beta_mode) ==
                       (s, v, mode) and r.agent_return == r.agent_return]
                if not sel:
                    continue
                cells = "; ".join(
                    f"{b:g}: {statistics.mean(r.agent_return for r in sel if r.beta == b):.3g}"
                    f" ({sum(r.beta == b for r in sel)})" for b in sorted({r.beta for r in sel}))
                mark = (f"beta {pick[0]:g} {pick[1]}" if pick and pick[1] == mode else
                        f"waits for {missing} of {len(grid)} betas" if missing else "")
                L.append(f"| {s} | {v} | {mode} | {cells} | {mark} |")
        path = _search_plot(docs / f"beta_search_{s}.png", searched, s)
        if path:
            plots.append(f"![beta search {s}]({rel}/{path.name})")
    for plot in plots:
        L += ["", plot]

    L += ["", "## What a full-budget run needs", "", FULL_ITERATION, "",
          "```bash",
          "# one GPU machine: VMAS and the learner on CUDA, the authors' batch, 1000 iterations",
          "OMP_NUM_THREADS=1 python benchmarks/reproduce.py --steps 60000000 --batch 60000 "
          "--envs 300 \\",
          "    --search-steps 6000000 --table3-steps 60000000 --jobs 1 \\",
          "    --set environment.device=cuda --set runner.num_gpus_per_learner=1",
          "# a Ray cluster (tune_experiments/cluster/*.yaml, which install this checkout in",
          "# ~/rllib-cohet on every node): on the head, all runs at once",
          "ray exec tune_experiments/cluster/aws.yaml 'cd ~/rllib-cohet && OMP_NUM_THREADS=1 \\",
          "    python benchmarks/reproduce.py --ray-address auto --steps 60000000 --batch 60000 \\",
          "    --envs 300 --jobs 32' --tmux",
          "# or as a Ray job from this checkout, through the dashboard's SSH tunnel",
          "ray job submit --working-dir . -- python benchmarks/reproduce.py --ray-address auto \\",
          "    --steps 60000000 --batch 60000 --envs 300 --jobs 32",
          "```", "",
          "The CUDA flags have not run on a GPU in this project (no GPU machine was lent); "
          "`python benchmarks/gpu_check.py` is the first thing to run on one.", "",
          "## The project profile (earlier sweep, not the authors' settings)", "",
          "The sweep of 2026-12-13 ran `configs/` (the project's own settings: beta 0.05 "
          "plain, L2 error, shared critic, heterogeneity presets, lr 3e-4) at 48,000 env "
          "steps per run (1/1250 of 6e7), 3 seeds, with RLlib's MLP as IPPO. Its tables, "
          "figures and discussion: [results_project_profile.md](results_project_profile.md).",
          ""]
    L += _project_table(args.results_md.parent / "results_project_profile.md")
    args.results_md.write_text("\n".join(L) + "\n")
    return args.results_md


def _project_table(path: Path) -> list[str]:
    """The headline table of the project-profile sweep (between its markers)."""
    if not path.is_file():
        return []
    text = path.read_text()
    begin, end = "<!-- headline:begin -->", "<!-- headline:end -->"
    if begin not in text or end not in text:
        return []
    return text.split(begin, 1)[1].split(end, 1)[0].strip().splitlines()
