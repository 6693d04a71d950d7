"""The report's figures: learning curves with a 95% t band, and the beta search's returns."""

from __future__ import annotations

import statistics
from pathlib import Path

import numpy as np

from rllib_cohet.campaign.records import SearchRecord
from rllib_cohet.campaign.statistics import mean_interval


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


def curve_figure(path: Path, panels: list[tuple[str, str, str, dict[str, list]]]) -> Path | None:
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


def _ticks_at(ax, betas: list[float]) -> None:
    """x ticks at the betas searched (a log axis over 5, 20, 50 would show only 10^1)."""
    from matplotlib.ticker import NullLocator

    ax.set_xticks(betas, [f"{b:g}" for b in betas])
    ax.xaxis.set_minor_locator(NullLocator())


def _search_panel(ax, rows: list[SearchRecord], scenario: str, mode: str) -> None:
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
    _ticks_at(ax, sorted({r.beta for r in rows if r.beta_mode == mode}))
    ax.set_xlabel(f"beta ({mode} mode)")
    ax.set_ylabel("final agent return")
    ax.set_title(f"{scenario}: beta search, {mode}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize="small")


def search_figure(path: Path, rows: list[SearchRecord], scenario: str) -> Path | None:
    """Final agent return against beta, a panel per mode (None: no finite trial)."""
    rows = [r for r in rows if r.scenario == scenario and r.agent_return == r.agent_return]
    if not rows:
        return None
    from matplotlib.figure import Figure

    modes = sorted({r.beta_mode for r in rows})
    fig = Figure(figsize=(5.5 * len(modes), 4.0), layout="constrained")
    for k, mode in enumerate(modes):
        _search_panel(fig.add_subplot(1, len(modes), k + 1), rows, scenario, mode)
    fig.savefig(path, dpi=100)
    return path
