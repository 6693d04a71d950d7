"""``rllib report RESULTS.json... --out DIR``: rliable aggregates of marl-eval result files.

From one or more files in marl-eval's layout (:mod:`.marl_eval_layout`) it writes to ``DIR``:

- ``aggregates.png``: IQM, mean, median and optimality gap per algorithm, 95% CIs;
- ``performance_profile.png``: fraction of runs x tasks with normalised score > tau;
- ``probability_of_improvement.png``: ``P(X > Y)`` for each ``--pair X:Y`` (when given);
- ``sample_efficiency.png``: IQM at each evaluation during training (``step_<k>``);
- ``report.csv`` (long format: one row per statistic, algorithm and, for P(X > Y), rival)
  and ``report.md`` (the same as tables).

A run's score is the mean over episodes of ``--metric`` (default ``return``) in its
``absolute_metrics`` (curves: in each ``step_<k>``). Scores are normalised per task, either
min-max over every per-episode value of that task in the files given (marl-eval's own
normalisation: all algorithms, seeds, evaluations and the absolute metric) or with the
bounds of ``--bounds FILE`` (YAML/JSON ``{task: [lo, hi]}``, a key ``env/task`` also
accepted); every figure's title and both tables say which. Statistics: :mod:`.aggregates`
(rliable, stratified bootstrap, percentile 95% intervals, ``--reps`` replications, seeded).

Every user error (``--out`` a file, a file not in marl-eval's layout, a pair naming an
unknown algorithm, bounds missing a task, ...) raises ``ExperimentError`` before anything is
written (``rllib`` exits 2 with one line).
"""

from __future__ import annotations

import argparse
import csv
import difflib
import json
import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rllib_cohet.evaluation import aggregates
from rllib_cohet.evaluation.marl_eval_layout import EvalRun, read_marl_eval
from rllib_cohet.settings import ExperimentError

#: The metric scored by default (BenchMARL's and marl-eval's name for the episode return).
DEFAULT_METRIC = "return"
#: The files written, in order.
FILES = ("aggregates.png", "performance_profile.png", "probability_of_improvement.png",
         "sample_efficiency.png", "report.csv", "report.md")


@dataclass(frozen=True)
class Normalisation:
    """How scores were normalised per task: ``(score - lo) / (hi - lo)``.

    Attributes:
        bounds: Task label -> ``(lo, hi)``.
        description: One line for figure titles and tables.
    """

    bounds: Mapping[str, tuple[float, float]]
    description: str


@dataclass(frozen=True)
class Scores:
    """Normalised scores of every algorithm on the same tasks.

    Attributes:
        tasks: Task labels (``task``, or ``env/task`` when several envs), column order.
        final: Algorithm -> ``[runs, tasks]`` scores of the absolute metric.
        curves: Algorithm -> ``[runs, tasks, evaluations]`` scores at the common steps.
        frames: ``[evaluations]``: the mean ``step_count`` over all runs at each step.
        normalisation: The normalisation applied.
    """

    tasks: tuple[str, ...]
    final: dict[str, np.ndarray]
    curves: dict[str, np.ndarray]
    frames: np.ndarray
    normalisation: Normalisation


def add_parser(sub: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """Add the ``report`` sub-command to ``rllib``'s sub-parsers."""
    rep = sub.add_parser("report", help="rliable aggregates (IQM, CIs, profiles, P(X>Y)) of "
                         "marl-eval result JSON files")
    rep.add_argument("results", nargs="+", help="marl-eval JSON files ({env: {task: "
                     "{algorithm: {seed: {step_k: ..., absolute_metrics: ...}}}}})")
    rep.add_argument("--out", required=True, help="folder for the PNGs, report.csv and "
                     "report.md (created if missing)")
    rep.add_argument("--pair", dest="pairs", action="append", default=[], metavar="X:Y",
                     help="probability of improvement of X over Y, e.g. "
                     "cohet_team:hetgppo; repeatable")
    rep.add_argument("--bounds", help="YAML/JSON {task: [lo, hi]} to normalise with "
                     "(default: min-max per task over the runs given)")
    rep.add_argument("--metric", default=DEFAULT_METRIC,
                     help=f"the metric to score (default {DEFAULT_METRIC})")
    rep.add_argument("--reps", type=int, default=aggregates.DEFAULT_REPS,
                     help=f"bootstrap replications (default {aggregates.DEFAULT_REPS})")
    rep.add_argument("--seed", type=int, default=0, help="bootstrap seed (default 0)")
    return rep


def run(args: argparse.Namespace, prog: str) -> int:
    """``rllib report``: check everything, then write the report; returns the exit code."""
    written = report(args.results, args.out, pairs=args.pairs, bounds=args.bounds,
                     metric=args.metric, reps=args.reps, seed=args.seed)
    for path in written:
        print(f"wrote {path}", flush=True)
    return 0


def report(results: Sequence[str | os.PathLike], out: str | os.PathLike,
           pairs: Sequence[str] = (), bounds: str | os.PathLike | None = None,
           metric: str = DEFAULT_METRIC, reps: int = aggregates.DEFAULT_REPS, seed: int = 0
           ) -> list[Path]:
    """Write the report of ``results`` to the folder ``out``.

    Args:
        results: marl-eval JSON files.
        out: The folder (created if missing; must not be a file or look like one).
        pairs: ``"X:Y"`` strings, probability of improvement of X over Y.
        bounds: A YAML/JSON file ``{task: [lo, hi]}``; None: min-max over the runs given.
        metric: The metric to score.
        reps: Bootstrap replications.
        seed: Bootstrap seed.

    Returns:
        The files written.

    Raises:
        ExperimentError: A bad argument or file, before anything is written.
    """
    if reps < 1:
        raise ExperimentError(f"--reps must be >= 1, got {reps}")
    out = check_out_dir(out)
    runs = load_runs(results)
    algorithms = sorted({r.algorithm for r in runs})
    parsed = [parse_pair(p, algorithms) for p in pairs]
    return report_runs(runs, out, parsed, bounds, metric, reps, seed,
                       [str(p) for p in results])


def report_runs(runs: Sequence[EvalRun], out: Path, pairs: Sequence[tuple[str, str]],
                bounds: str | os.PathLike | None = None, metric: str = DEFAULT_METRIC,
                reps: int = aggregates.DEFAULT_REPS, seed: int = 0,
                sources: Sequence[str] = ()) -> list[Path]:
    """The report of ``runs`` (already read) into the folder ``out``: :func:`report`'s
    files; ``pairs`` are ``(X, Y)`` algorithms of ``runs``, ``sources`` the file names the
    table's caption gives. Returns the files written."""
    parsed = list(pairs)
    scores = collect_scores(runs, metric, bounds)

    import matplotlib

    matplotlib.use("Agg", force=False)
    out.mkdir(parents=True, exist_ok=True)
    agg = aggregates.aggregate_intervals(scores.final, reps=reps, seed=seed)
    poi = aggregates.improvement_intervals(scores.final, parsed, reps=reps, seed=seed)
    all_final = np.concatenate([s.ravel() for s in scores.final.values()])
    taus = np.linspace(min(0.0, all_final.min()), max(1.0, all_final.max()), 101)
    profiles = aggregates.performance_profiles(scores.final, taus, reps=reps, seed=seed)
    curves = (aggregates.iqm_curves(scores.curves, reps=reps, seed=seed)
              if scores.frames.size else {})

    written = [_plot_aggregates(out / "aggregates.png", agg, scores, metric),
               _plot_profiles(out / "performance_profile.png", profiles, taus, scores, metric)]
    if poi:
        written.append(_plot_improvement(out / "probability_of_improvement.png", poi, scores,
                                         metric))
    if curves:
        written.append(_plot_curves(out / "sample_efficiency.png", curves, scores, metric))
    written.append(_write_csv(out / "report.csv", agg, poi, scores, metric))
    written.append(_write_md(out / "report.md", agg, poi, scores, metric, reps, seed,
                             sources))
    return written


def check_out_dir(out: str | os.PathLike) -> Path:
    """``out`` as a folder path; an existing file or a name with a file suffix is an error."""
    path = Path(out)
    if path.exists() and not path.is_dir():
        raise ExperimentError(f"--out {out}: exists and is not a folder; give a folder")
    if not path.exists() and path.suffix:
        raise ExperimentError(f"--out {out}: looks like a file name ({path.suffix}); give a "
                              "folder (the report writes several files)")
    return path


def load_runs(results: Sequence[str | os.PathLike]) -> list[EvalRun]:
    """Every run of ``results``; the same (env, task, algorithm, seed) twice is an error."""
    if not results:
        raise ExperimentError("give at least one marl-eval results file")
    seen: dict[tuple[str, str, str, str], str] = {}
    runs = []
    for path in results:
        for run in read_marl_eval(path):
            key = (run.env, run.task, run.algorithm, run.seed_key)
            if key in seen:
                raise ExperimentError(f"{path}: {'/'.join(key)} is also in {seen[key]}; "
                                      "give each run once")
            seen[key] = str(path)
            runs.append(run)
    return runs


def parse_pair(text: str, algorithms: Sequence[str]) -> tuple[str, str]:
    """``"X:Y"`` -> ``(X, Y)``, both algorithms of the files and different."""
    parts = text.split(":")
    if len(parts) != 2 or not all(parts):
        raise ExperimentError(f"--pair {text!r}: expected X:Y (e.g. cohet_team:hetgppo)")
    for name in parts:
        if name not in algorithms:
            close = difflib.get_close_matches(name, algorithms, n=1)
            hint = f"did you mean {close[0]!r}? " if close else ""
            raise ExperimentError(f"--pair {text}: algorithm {name!r} is not in the results "
                                  f"files; {hint}they hold {', '.join(algorithms)}")
    if parts[0] == parts[1]:
        raise ExperimentError(f"--pair {text}: X and Y are the same algorithm")
    return parts[0], parts[1]


def load_bounds(path: str | os.PathLike) -> dict[str, tuple[float, float]]:
    """``{task: (lo, hi)}`` from a YAML or JSON file."""
    try:
        text = Path(path).read_text()
    except OSError as e:
        raise ExperimentError(f"--bounds {path}: cannot read it ({e.strerror})") from None
    try:
        if str(path).endswith(".json"):
            data = json.loads(text)
        else:
            import yaml

            data = yaml.safe_load(text)
    except Exception as e:  # noqa: BLE001 - any parse error is the user's file
        raise ExperimentError(f"--bounds {path}: not YAML/JSON ({e})") from None
    if not isinstance(data, dict) or not data:
        raise ExperimentError(f"--bounds {path}: expected a mapping {{task: [lo, hi]}}")
    bounds = {}
    for task, pair in data.items():
        ok = (isinstance(pair, list | tuple) and len(pair) == 2
              and all(isinstance(v, int | float) and not isinstance(v, bool)
                      and math.isfinite(v) for v in pair) and pair[0] < pair[1])
        if not ok:
            raise ExperimentError(f"--bounds {path}: {task}: expected [lo, hi] with lo < hi, "
                                  f"got {pair!r}")
        bounds[str(task)] = (float(pair[0]), float(pair[1]))
    return bounds


def collect_scores(runs: Sequence[EvalRun], metric: str,
                   bounds: str | os.PathLike | None = None) -> Scores:
    """Normalised score matrices of ``runs`` (same tasks and runs per task per algorithm)."""
    envs = sorted({r.env for r in runs})
    label = (lambda r: r.task) if len(envs) == 1 else (lambda r: f"{r.env}/{r.task}")
    tasks = tuple(sorted({label(r) for r in runs}))
    algorithms = sorted({r.algorithm for r in runs})
    for r in runs:
        where = f"{r.env}/{r.task}/{r.algorithm}/{r.seed_key}"
        if metric not in r.absolute:
            raise ExperimentError(f"--metric {metric}: not in {where}'s absolute_metrics; "
                                  f"it has {', '.join(sorted(r.absolute))}")
    by_cell: dict[tuple[str, str], list[EvalRun]] = {}
    for r in sorted(runs, key=lambda r: r.seed_key):
        by_cell.setdefault((r.algorithm, label(r)), []).append(r)
    for a in algorithms:
        counts = {t: len(by_cell.get((a, t), [])) for t in tasks}
        if min(counts.values()) == 0:
            missing = [t for t, c in counts.items() if c == 0]
            raise ExperimentError(f"algorithm {a!r} has no run on task {missing[0]!r}; every "
                                  "algorithm needs runs on every task (rliable's matrices)")
        if len(set(counts.values())) > 1:
            raise ExperimentError(f"algorithm {a!r} has different numbers of runs per task "
                                  f"({counts}); give the same seeds on every task")

    norm = _normalisation(runs, tasks, label, metric, bounds)

    def score(values: Sequence[float], task: str) -> float:
        lo, hi = norm.bounds[task]
        return (float(np.mean(values)) - lo) / (hi - lo)

    final = {a: np.array([[score(by_cell[(a, t)][i].absolute[metric], t) for t in tasks]
                          for i in range(len(by_cell[(a, tasks[0])]))]) for a in algorithms}
    k = min(len(r.steps) for r in runs)
    curves = {a: np.array([[[score(by_cell[(a, t)][i].steps[j].metrics[metric], t)
                             for j in range(k)] for t in tasks]
                           for i in range(len(by_cell[(a, tasks[0])]))]) for a in algorithms}
    frames = np.array([np.mean([r.steps[j].step_count for r in runs]) for j in range(k)])
    return Scores(tasks, final, curves, frames, norm)


def _normalisation(runs: Sequence[EvalRun], tasks: Sequence[str], label, metric: str,
                   bounds: str | os.PathLike | None) -> Normalisation:
    if bounds is not None:
        given = load_bounds(bounds)
        names = {label(r): (r.task, f"{r.env}/{r.task}") for r in runs}
        out = {}
        for t in tasks:
            key = next((k for k in names[t] if k in given), None)
            if key is None:
                raise ExperimentError(f"--bounds {bounds}: no bounds for task {t!r}; it has "
                                      f"{', '.join(sorted(given))}")
            out[t] = given[key]
        return Normalisation(out, f"normalised per task with the bounds of {Path(bounds).name}")
    values: dict[str, list[float]] = {t: [] for t in tasks}
    for r in runs:
        vals = values[label(r)]
        vals.extend(r.absolute[metric])
        for s in r.steps:
            if metric not in s.metrics:
                raise ExperimentError(f"--metric {metric}: not in every step of "
                                      f"{r.env}/{r.task}/{r.algorithm}/{r.seed_key}")
            vals.extend(s.metrics[metric])
    out = {}
    for t, vals in values.items():
        lo, hi = min(vals), max(vals)
        if not hi > lo:
            raise ExperimentError(f"task {t!r}: every {metric} value is {lo:g}, min-max "
                                  "normalisation is undefined; give --bounds")
        out[t] = (lo, hi)
    return Normalisation(out, "normalised per task: min-max over all per-episode values of "
                         "the runs given")


def _title(scores: Scores, metric: str, what: str) -> str:
    return f"{what} of {metric} ({len(scores.tasks)} task(s))\n{scores.normalisation.description}"


def _save(fig, path: Path) -> Path:
    fig.savefig(path, dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return path


def _plot_aggregates(path: Path, agg, scores: Scores, metric: str) -> Path:
    from rliable import plot_utils

    names = list(aggregates.AGGREGATES)
    algs = list(agg)
    points = {a: np.array([agg[a][n].estimate for n in names]) for a in algs}
    cis = {a: np.array([[agg[a][n].low for n in names], [agg[a][n].high for n in names]])
           for a in algs}
    fig, _ = plot_utils.plot_interval_estimates(
        points, cis, metric_names=names, algorithms=algs, xlabel="normalised score",
        xlabel_y_coordinate=-0.25 if len(algs) < 4 else -0.1)
    fig.set_size_inches(3.4 * len(names), max(1.6, 0.5 * len(algs) + 0.8))
    fig.suptitle(_title(scores, metric, "Aggregates (95% stratified bootstrap CIs)"),
                 y=1.25, fontsize="large")
    return _save(fig, path)


def _plot_profiles(path: Path, profiles, taus, scores: Scores, metric: str) -> Path:
    import matplotlib.pyplot as plt
    from rliable import plot_utils

    fig, ax = plt.subplots(figsize=(7, 4.5))
    plot_utils.plot_performance_profiles(
        {a: p[0] for a, p in profiles.items()}, taus,
        performance_profile_cis={a: (p[1], p[2]) for a, p in profiles.items()}, ax=ax,
        xlabel=r"normalised score $\tau$", ylabel=r"fraction of runs with score $> \tau$",
        labelsize="large", ticklabelsize="medium", legend=True)
    ax.set_title(_title(scores, metric, "Performance profile"), fontsize="medium")
    return _save(fig, path)


def _plot_improvement(path: Path, poi, scores: Scores, metric: str) -> Path:
    import matplotlib.pyplot as plt
    from rliable import plot_utils

    fig, ax = plt.subplots(figsize=(5, 0.6 * len(poi) + 1.8))
    plot_utils.plot_probability_of_improvement(
        {f"{x},{y}": i.estimate for (x, y), i in poi.items()},
        {f"{x},{y}": np.array([i.low, i.high]) for (x, y), i in poi.items()}, ax=ax)
    ax.set_xlim(0.0, 1.0)
    ax.set_title(_title(scores, metric, "P(X > Y)"), fontsize="medium", pad=30)
    return _save(fig, path)


def _plot_curves(path: Path, curves, scores: Scores, metric: str) -> Path:
    import matplotlib.pyplot as plt
    from rliable import plot_utils

    fig, ax = plt.subplots(figsize=(7, 4.5))
    plot_utils.plot_sample_efficiency_curve(
        scores.frames, {a: c[0] for a, c in curves.items()},
        {a: np.array([c[1], c[2]]) for a, c in curves.items()}, ax=ax,
        xlabel="environment steps (mean step_count over runs)", ylabel="IQM normalised score",
        labelsize="large", ticklabelsize="medium", legend=True)
    ax.set_title(_title(scores, metric, "Sample efficiency: IQM"), fontsize="medium")
    return _save(fig, path)


def _runs(scores: Scores, a: str) -> int:
    return scores.final[a].shape[0]


def _write_csv(path: Path, agg, poi, scores: Scores, metric: str) -> Path:
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["statistic", "algorithm", "versus", "estimate", "ci_low", "ci_high",
                    "runs_per_task", "tasks", "metric", "normalisation"])
        for a, stats in agg.items():
            for name, i in stats.items():
                w.writerow([name, a, "", f"{i.estimate:.6g}", f"{i.low:.6g}", f"{i.high:.6g}",
                            _runs(scores, a), len(scores.tasks), metric,
                            scores.normalisation.description])
        for (x, y), i in poi.items():
            w.writerow(["P(X > Y)", x, y, f"{i.estimate:.6g}", f"{i.low:.6g}",
                        f"{i.high:.6g}", f"{_runs(scores, x)}/{_runs(scores, y)}",
                        len(scores.tasks), metric, scores.normalisation.description])
    return path


def _write_md(path: Path, agg, poi, scores: Scores, metric: str, reps: int, seed: int,
              sources: Sequence[str]) -> Path:
    def cell(i: aggregates.Interval) -> str:
        return f"{i.estimate:.3f} [{i.low:.3f}, {i.high:.3f}]"

    names = list(aggregates.AGGREGATES)
    lines = [f"Scores: `{metric}` of the absolute metric (mean over its episodes), "
             f"{scores.normalisation.description}; tasks: {', '.join(scores.tasks)}. "
             f"Point estimate [95% stratified bootstrap CI], {reps} replications, seed {seed} "
             f"(rliable). Files: {', '.join(Path(s).name for s in sources)}.", "",
             "| algorithm | runs/task | " + " | ".join(names) + " |",
             "|---|---|" + "---|" * len(names)]
    lines += [f"| {a} | {_runs(scores, a)} | " + " | ".join(cell(agg[a][n]) for n in names)
              + " |" for a in agg]
    if poi:
        lines += ["", "| X | Y | P(X > Y) |", "|---|---|---|"]
        lines += [f"| {x} | {y} | {cell(i)} |" for (x, y), i in poi.items()]
    lines += ["", "Normalisation bounds (lo, hi) per task: " + ", ".join(
        f"{t}: ({lo:.4g}, {hi:.4g})" for t, (lo, hi) in scores.normalisation.bounds.items())
              + "."]
    path.write_text("\n".join(lines) + "\n")
    return path
