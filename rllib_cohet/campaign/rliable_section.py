"""docs/results.md's rliable section: the Table-1 runs' held-out evaluations aggregated.

Beside the paper's metric (final training return, Welch intervals), the field's own report
(Agarwal et al., NeurIPS 2021; Gorsane et al., NeurIPS 2022): per variant the IQM, mean,
median and optimality gap of the normalised absolute metric over scenarios x seeds with 95%
stratified bootstrap intervals, the probability of improvement of CoHet_team and
CoHet_self over HetGPPO, and performance profiles (:mod:`rllib_cohet.evaluation.report`,
``rllib report``, into ``--docs``/rliable/). Its input is the campaign's marl-eval file
(:func:`~rllib_cohet.campaign.marl_eval.write_campaign_file`), written here too.

rliable's matrices need every algorithm on every task with one number of runs per task
(:func:`select`): the section aggregates the scenarios where every variant with evaluation
data has runs, the algorithms with runs on all of them, and per algorithm the seeds it has
on every one; what it leaves out, it names.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from rllib_cohet.campaign.constants import RLIABLE_DIR, RLIABLE_PAIRS, VARIANTS
from rllib_cohet.campaign.marl_eval import write_campaign_file
from rllib_cohet.evaluation.marl_eval_layout import EvalRun

#: The section's heading.
TITLE = "## Held-out evaluation: rliable aggregates (marl-eval)"
#: The figures of ``rllib report`` the section shows, in order.
FIGURES = ("aggregates.png", "probability_of_improvement.png", "performance_profile.png",
           "sample_efficiency.png")


def select(runs: Sequence[EvalRun]) -> tuple[list[EvalRun], list[str]]:
    """The runs rliable can aggregate together, and what was left out (one phrase each).

    Tasks: those where every base variant (IPPO, HetGPPO, CoHet_team, CoHet_self) that has
    evaluation runs anywhere has some; algorithms: those with runs on all of these tasks;
    per algorithm, the seeds it has on every one of them.
    """
    cells: dict[tuple[str, str], set[str]] = {}
    for r in runs:
        cells.setdefault((r.algorithm, r.task), set()).add(r.seed_key)
    tasks_all = sorted({r.task for r in runs})
    base = [v for v in VARIANTS if any(a == v for a, _ in cells)]
    tasks = [t for t in tasks_all if all((v, t) in cells for v in base)]
    left = [f"scenario {t} (not every variant has runs)" for t in tasks_all if t not in tasks]
    algorithms = sorted({a for a, _ in cells}, key=lambda a: (
        list(VARIANTS).index(a) if a in VARIANTS else len(VARIANTS), a))
    seeds: dict[str, set[str]] = {}
    for a in algorithms:
        if not tasks or any((a, t) not in cells for t in tasks):
            left.append(f"{a} (not on every scenario aggregated)")
            continue
        common = set.intersection(*(cells[(a, t)] for t in tasks))
        dropped = sorted(set().union(*(cells[(a, t)] for t in tasks)) - common)
        if dropped:
            left.append(f"{a} {', '.join(dropped)} (not on every scenario)")
        if common:
            seeds[a] = common
    kept = [r for r in runs if r.task in tasks and r.seed_key in seeds.get(r.algorithm, ())]
    return kept, left


def _counts(runs: Sequence[EvalRun]) -> str:
    """The evaluation budget the files hold: evaluations and episodes per run."""
    def span(values: Sequence[int]) -> str:
        lo, hi = min(values), max(values)
        return f"{lo}" if lo == hi else f"{lo}-{hi}"

    steps = [len(r.steps) for r in runs]
    episodes = [len(v) for r in runs for s in r.steps for v in s.metrics.values()]
    absolute = [len(v) for r in runs for v in r.absolute.values()]
    return (f"{span(steps)} evaluation(s) per run of {span(episodes)} episodes each, "
            f"absolute metric {span(absolute)} episodes")


def rliable_lines(docs: Path, rows: Sequence, rel: Path, reps: int = 2000) -> list[str]:
    """The section (and, into ``docs``, marl_eval.json and rliable/); ``rows``: Table 1's
    RunRecords, ``rel``: ``docs`` as the page links it."""
    path, runs = write_campaign_file(docs, rows)
    L = ["", TITLE, ""]
    if path is None:
        return L + ["No Table-1 run has held-out evaluation data yet (these rows were trained "
                    "without `evaluation:`; runs of `rllib reproduce --eval-interval N`, N >= "
                    "1, the default 10, have it), so there is nothing to aggregate here."]
    kept, left = select(runs)
    L += [f"The paper-metric tables above are final *training* returns. Here: the "
          f"campaign's held-out evaluations ([`{rel}/{path.name}`]({rel}/{path.name}), "
          f"marl-eval's layout; {len(runs)} runs, {_counts(runs)}): deterministic episodes "
          "on the evaluation seed (training seed + 1,000,000), and at the end the *absolute "
          "metric*, the best checkpoint by mean evaluation return re-evaluated with 10x the "
          "episodes (Gorsane et al., NeurIPS 2022). A run's score is the mean team return of "
          "its absolute metric (`rllib report`, rliable; Agarwal et al., NeurIPS 2021)."]
    if left:
        L += ["", "Left out of the aggregates (rliable needs every algorithm on every "
              "scenario with one number of seeds): " + "; ".join(left) + "."]
    if not kept:
        return L + ["", "No scenario has runs of every variant yet: nothing to aggregate."]
    from rllib_cohet.evaluation.report import report_runs
    from rllib_cohet.settings import ExperimentError

    algorithms = {r.algorithm for r in kept}
    pairs = [p for p in RLIABLE_PAIRS if set(p) <= algorithms]
    out = docs / RLIABLE_DIR
    out.mkdir(parents=True, exist_ok=True)
    try:
        written = report_runs(kept, out, pairs, reps=reps, sources=[str(path)])
    except ExperimentError as e:  # e.g. every value of a scenario equal: no min-max
        return L + ["", f"No aggregates: {e}."]
    L += ["", *(out / "report.md").read_text().strip().splitlines(), ""]
    names = {p.name for p in written}
    L += [f"![{f.removesuffix('.png')}]({rel}/{RLIABLE_DIR}/{f})" for f in FIGURES
          if f in names]
    return L
