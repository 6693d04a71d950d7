"""A Ray Tune grid search over CoHet's beta (total reward r_ext + beta * r_int), x seeds.

Used by ``tune_experiments/beta_search.py``. The search starts from one experiment YAML (a
CoHet variant), so every trial is exactly what ``rllib train`` would run, except for
``intrinsic.beta`` (a ``tune.grid_search`` in the learner's
:class:`~rllib_cohet.settings.IntrinsicSettings`) and ``seed`` (a grid over
``seed .. seed + seeds - 1``). An optional ASHA scheduler stops weak trials early on the
extrinsic team return. At the end :func:`results_table` gives one row per trial and
:func:`write_csv` / :func:`plot_return_vs_beta` write ``beta_search.csv`` and
``beta_search.png`` into the experiment folder.
"""

from __future__ import annotations

import csv
import dataclasses
import math
import statistics
from collections import defaultdict
from collections.abc import Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from rllib_cohet.experiment import Experiment
from rllib_cohet.runs import (
    AGENT_RETURN,
    INTRINSIC_REWARD,
    ITERATION,
    TEAM_RETURN,
    Run,
    columns_from_result_json,
    run_from_record,
)
from rllib_cohet.settings import ExperimentError, IntrinsicSettings

if TYPE_CHECKING:
    from ray.rllib.algorithms.ppo import PPOConfig
    from ray.tune import ResultGrid


@dataclass
class BetaResult:
    """One trial of the search (a row of ``beta_search.csv``).

    ``team_return`` / ``agent_return`` are extrinsic (team sum, per-agent mean) and
    ``intrinsic_reward`` is the agent-mean r_int per step, each the mean of the trial's last
    three iterations with a value (:meth:`rllib_cohet.runs.Run.final`).
    """

    beta: float
    seed: int | None
    iterations: int
    team_return: float
    agent_return: float
    intrinsic_reward: float
    status: str


def check_betas(betas: Sequence[float]) -> list[float]:
    """The grid, validated: at least one value, all finite and >= 0, no repeats.

    Raises:
        ExperimentError: Naming the bad value.
    """
    if not betas:
        raise ExperimentError("--betas needs at least one value, e.g. --betas 0 0.05 0.2")
    for b in betas:
        if not (math.isfinite(b) and b >= 0):
            raise ExperimentError(f"--betas: beta must be a finite number >= 0, got {b}")
    if len(set(betas)) != len(betas):
        raise ExperimentError(f"--betas: repeated values in {list(betas)}")
    return [float(b) for b in betas]


def param_space(config: PPOConfig, exp: Experiment, betas: Sequence[float],
                seeds: int) -> dict[str, Any]:
    """``config`` as Tune's param space, with the grid over beta and seeds.

    Raises:
        ExperimentError: ``exp`` is not a CoHet variant (it has no beta to search).
    """
    from ray import tune

    space = config.to_dict()
    intrinsic = exp.settings.intrinsic
    if intrinsic is None:
        raise ExperimentError(
            f"{exp.source}: variant {exp.variant or 'hetgppo'!r} has no intrinsic reward, so no "
            f"beta to search; use a cohet_team or cohet_self config "
            f"(e.g. configs/sampling_team.yaml)"
        )
    searched = dataclasses.replace(intrinsic, beta=tune.grid_search(list(betas)))
    space["learner_config_dict"] = {**space["learner_config_dict"], **searched.learner_config()}
    seed = exp.settings.runner.seed or 0
    space["seed"] = tune.grid_search([seed + k for k in range(seeds)]) if seeds > 1 else seed
    return space


def asha(iterations: int, grace_period: int) -> Any:
    """ASHA on the extrinsic team return (max), over training iterations.

    RLlib reports no episode return in an iteration in which no episode ended: the metric
    is missing (before the first episode end) or NaN. Tune's strict metric check would stop
    the search at the first such result, and a NaN would be ranked at a rung; so the check
    is turned off for this process (``TUNE_DISABLE_STRICT_METRIC_CHECKING=1``) and
    :class:`FiniteASHA` ranks a trial at its first finite result at or after each rung.
    """
    import os

    if not 1 <= grace_period <= iterations:
        raise ExperimentError(
            f"--grace-period must be in 1..{iterations} (the iterations), got {grace_period}"
        )
    os.environ["TUNE_DISABLE_STRICT_METRIC_CHECKING"] = "1"
    return _finite_asha_class()(time_attr=ITERATION, metric=TEAM_RETURN, mode="max",
                                max_t=iterations, grace_period=grace_period,
                                reduction_factor=2)


def _finite_asha_class() -> type:
    from ray.tune.schedulers import ASHAScheduler, TrialScheduler

    class FiniteASHA(ASHAScheduler):
        """ASHA that treats a missing or NaN metric as no result yet (continue)."""

        def _finite(self, result: dict) -> bool:
            value = result.get(self._metric)
            return value is not None and value == value

        def on_trial_result(self, tune_controller, trial, result):
            if not self._finite(result):
                return TrialScheduler.CONTINUE
            return super().on_trial_result(tune_controller, trial, result)

        def on_trial_complete(self, tune_controller, trial, result):
            if self._finite(result):
                super().on_trial_complete(tune_controller, trial, result)
            else:
                self._trial_info.pop(trial.trial_id, None)

    return FiniteASHA


def run_from_result(result: Any) -> Run:
    """A :class:`~rllib_cohet.runs.Run` from a Tune ``Result``, local or cloud storage alike.

    Reads the trial's ``result.json`` through the result's own filesystem (see
    :mod:`rllib_cohet.runs` for why not ``progress.csv`` / ``metrics_dataframe``).
    """
    path = str(result.path)
    try:
        with result.filesystem.open_input_stream(f"{path}/result.json") as f:
            columns = columns_from_result_json(f.read().decode())
    except (FileNotFoundError, OSError):
        columns = {}
    return run_from_record(path, columns, result.config or {})


def results_table(grid: ResultGrid) -> list[BetaResult]:
    """One row per trial, sorted by beta then seed."""
    rows = []
    for result in grid:
        run = run_from_result(result)
        beta = IntrinsicSettings.from_learner_config(result.config).beta
        rows.append(BetaResult(
            beta=float(beta), seed=run.seed, iterations=run.iterations,
            team_return=run.final(TEAM_RETURN), agent_return=run.final(AGENT_RETURN),
            intrinsic_reward=run.final(INTRINSIC_REWARD),
            status="error" if result.error else "ok",
        ))
    return sorted(rows, key=lambda r: (r.beta, r.seed or 0))


def write_csv(rows: Sequence[BetaResult], path: str | Path) -> Path:
    """``path`` with a header and one line per trial."""
    path = Path(path)
    fields = list(BetaResult.__dataclass_fields__)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=fields)
        writer.writeheader()
        writer.writerows(asdict(r) for r in rows)
    return path


def summary(rows: Sequence[BetaResult]) -> list[tuple[float, float, float, int]]:
    """Per beta: (beta, mean team return, std over seeds, trials with a return)."""
    by_beta: dict[float, list[float]] = defaultdict(list)
    for r in rows:
        by_beta.setdefault(r.beta, [])
        if r.team_return == r.team_return:
            by_beta[r.beta].append(r.team_return)
    out = []
    for beta, values in sorted(by_beta.items()):
        mean = statistics.mean(values) if values else math.nan
        std = statistics.stdev(values) if len(values) > 1 else 0.0
        out.append((beta, mean, std, len(values)))
    return out


def plot_return_vs_beta(rows: Sequence[BetaResult], path: str | Path, title: str) -> Path:
    """Each trial's final extrinsic team return (dots) and the mean +- std per beta (line)."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.0, 4.0), layout="constrained")
    ax = fig.add_subplot()
    finite = [r for r in rows if r.team_return == r.team_return]
    ax.scatter([r.beta for r in finite], [r.team_return for r in finite], s=18, alpha=0.6,
               label="trial (seed)")
    stats = [s for s in summary(rows) if s[3]]
    if stats:
        ax.errorbar([s[0] for s in stats], [s[1] for s in stats], yerr=[s[2] for s in stats],
                    marker="o", capsize=3, label="mean ± std over seeds")
    positive = sorted({r.beta for r in rows if r.beta > 0})
    if len(positive) >= 2 and positive[-1] / positive[0] >= 20:
        ax.set_xscale("symlog", linthresh=positive[0])
    searched = sorted({r.beta for r in rows})
    ax.set_xticks(searched, [f"{b:g}" for b in searched])  # ticks at the betas searched
    ax.set_xlabel("beta (weight of the intrinsic reward)")
    ax.set_ylabel("final extrinsic team return")
    ax.ticklabel_format(axis="y", style="plain", useOffset=False)  # values, not -1.269 + 1e-4
    ax.set_title(title)
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    fig.savefig(path, dpi=110)
    return Path(path)
