"""Learning-curve PNGs from runs on disk (``rllib plot``), as in the paper's Figures 3 and 4.

One figure per metric (extrinsic team return, intrinsic reward, dynamics loss) against env
steps, one line per run (``variant seed s``), or with ``mean_over_seeds`` one line per
variant with a band of +- one std over its seeds. Headless: it draws on matplotlib's
``Figure`` directly (Agg canvas), never on a window.
"""

from __future__ import annotations

import warnings
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from rllib_cohet.runs import (
    DYNAMICS_LOSS,
    ENV_STEPS,
    INTRINSIC_REWARD,
    ITERATION,
    TEAM_RETURN,
    Run,
)

#: metric -> (file stem, y-axis label) of the figures ``rllib plot`` writes by default.
CURVES: dict[str, tuple[str, str]] = {
    TEAM_RETURN: ("team_return", "extrinsic episode return (team sum)"),
    INTRINSIC_REWARD: ("intrinsic_reward", "mean intrinsic reward r_int per agent-step"),
    DYNAMICS_LOSS: ("dynamics_loss", "dynamics model loss (agent mean)"),
}
X_AXES = {ENV_STEPS: "env steps", ITERATION: "training iteration"}
#: One colour per variant in every figure (legend order: this order).
VARIANT_COLORS = {"ippo_mlp": "tab:purple", "ippo": "tab:red", "hetgppo": "tab:green",
                  "cohet_team": "tab:orange", "cohet_self": "tab:blue"}


def _finite(x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    keep = ~(np.isnan(x) | np.isnan(y))
    return x[keep], y[keep]


def seed_band(runs: Sequence[Run], metric: str, x: str = ENV_STEPS
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Row-by-row mean and population std of ``metric`` over ``runs`` (one variant's seeds).

    Rows are iterations; only the rows every run reached count. A run's NaN (no episode
    ended that iteration) is left out of that row; rows where all are NaN are dropped.

    Returns:
        ``(x, mean, std)``, each of the kept rows.
    """
    n = min((r.rows for r in runs), default=0)
    if n == 0:
        return np.array([]), np.array([]), np.array([])
    xs = np.array([r.metric(x)[:n] for r in runs])
    ys = np.array([r.metric(metric)[:n] for r in runs])
    with warnings.catch_warnings():  # all-NaN rows -> NaN, dropped below
        warnings.simplefilter("ignore", RuntimeWarning)
        x_mean, mean, std = np.nanmean(xs, 0), np.nanmean(ys, 0), np.nanstd(ys, 0)
    keep = ~(np.isnan(x_mean) | np.isnan(mean))
    return x_mean[keep], mean[keep], std[keep]


def plot_metric(
    runs: Sequence[Run],
    metric: str,
    out: str | Path,
    *,
    x: str = ENV_STEPS,
    mean_over_seeds: bool = False,
    title: str | None = None,
    ylabel: str | None = None,
) -> Path | None:
    """Draws ``metric`` of ``runs`` against ``x`` into the PNG ``out``.

    With ``mean_over_seeds``, runs of one variant are averaged row by row (over the
    iterations all of them reached; returns NaN in an iteration count as missing) and drawn
    with a +- std band.

    Returns:
        ``out``, or ``None`` (nothing written) when no run has a finite value of ``metric``.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6.4, 4.0), layout="constrained")
    ax = fig.add_subplot()
    drawn = 0
    if mean_over_seeds:
        groups: dict[str, list[Run]] = defaultdict(list)
        for run in runs:
            groups[run.variant].append(run)
        order = [*VARIANT_COLORS, *sorted(set(groups) - set(VARIANT_COLORS))]
        for variant in [v for v in order if v in groups]:
            members = groups[variant]
            xv, mv, sv = seed_band(members, metric, x)
            if not len(mv):
                continue
            (line,) = ax.plot(xv, mv, label=f"{variant} ({len(members)} seeds)",
                              color=VARIANT_COLORS.get(variant))
            ax.fill_between(xv, mv - sv, mv + sv, alpha=0.2, color=line.get_color())
            drawn += 1
    else:
        for run in runs:
            xv, yv = _finite(run.metric(x), run.metric(metric))
            if len(yv):
                ax.plot(xv, yv, label=run.label, marker="." if len(yv) < 20 else None)
                drawn += 1
    if not drawn:
        return None
    ax.set_xlabel(X_AXES.get(x, x))
    ax.set_ylabel(ylabel or CURVES.get(metric, (metric, metric))[1])
    ax.set_title(title or ", ".join(sorted({r.scenario for r in runs})))
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    return out


def plot_learning_curves(
    runs: Sequence[Run],
    out_dir: str | Path,
    *,
    metrics: Sequence[str] = tuple(CURVES),
    x: str = ENV_STEPS,
    mean_over_seeds: bool = False,
) -> list[Path]:
    """One PNG per metric and scenario: ``<out_dir>/<scenario>_<metric stem>.png``.

    Metrics no run logs (the intrinsic reward of HetGPPO-only runs) are skipped.

    Returns:
        The files written.
    """
    by_scenario: dict[str, list[Run]] = defaultdict(list)
    for run in runs:
        by_scenario[run.scenario].append(run)
    written = []
    for scenario, members in sorted(by_scenario.items()):
        for metric in metrics:
            stem = CURVES.get(metric, (metric.replace("/", "_"), metric))[0]
            name = f"{scenario.replace('/', '_')}_{stem}.png"
            path = plot_metric(members, metric, Path(out_dir) / name, x=x,
                               mean_over_seeds=mean_over_seeds, title=scenario)
            if path is not None:
                written.append(path)
    return written


def plot_shift(tables: Sequence[Sequence[dict[str, str]]], out_dir: str | Path) -> list[Path]:
    """Return against the shifted value, one PNG per shift key, one line per run.

    Args:
        tables: The rows of ``rllib evaluate --shift`` CSVs
            (:func:`rllib_cohet.shift.read_csv`), one table per run (or several runs per
            table: rows are grouped by their ``run`` column).
        out_dir: Folder for ``shift_<key>.png``.

    Returns:
        The files written: ``<out_dir>/shift_<key>.png`` with the team return's mean and its
        95% interval (error bars) at each value.
    """
    from matplotlib.figure import Figure

    by_key: dict[str, dict[str, list[dict[str, str]]]] = defaultdict(lambda: defaultdict(list))
    for table in tables:
        for row in table:
            by_key[row["shift"]][row["run"]].append(row)
    written = []
    for key, runs in sorted(by_key.items()):
        fig = Figure(figsize=(6.4, 4.0), layout="constrained")
        ax = fig.add_subplot()
        categorical = any(not np.isfinite(float(r["x"])) for rows in runs.values() for r in rows)
        ticks: list[str] = []
        for run, rows in sorted(runs.items()):
            if categorical:
                for r in rows:
                    if r["value"] not in ticks:
                        ticks.append(r["value"])
                xs = np.array([ticks.index(r["value"]) for r in rows], dtype=float)
            else:
                xs = np.array([float(r["x"]) for r in rows])
            mean = np.array([float(r["team_return_mean"]) for r in rows])
            low = np.array([float(r["team_return_ci95_low"]) for r in rows])
            high = np.array([float(r["team_return_ci95_high"]) for r in rows])
            order = np.argsort(xs)
            err = np.nan_to_num(np.stack([mean - low, high - mean])[:, order])
            ax.errorbar(xs[order], mean[order], yerr=err, marker="o", capsize=3, label=run)
        if categorical:
            ax.set_xticks(range(len(ticks)), ticks)
        ax.set_xlabel(key if key != "drop" else "dropped agent")
        ax.set_ylabel("team return (mean, 95% interval)")
        ax.set_title(f"evaluation under shift: {key}")
        ax.grid(alpha=0.3)
        ax.legend(fontsize="small")
        out = Path(out_dir) / f"shift_{key.replace('.', '_')}.png"
        out.parent.mkdir(parents=True, exist_ok=True)
        fig.savefig(out, dpi=110)
        written.append(out)
    return written
