"""How far a long run is, and when it should end: ``i / N`` and an ETA, as tqdm prints them.

The ETA is tqdm's average-rate estimate: ``elapsed * (N - i) / i``. For ``rllib train`` the
budget comes from the Tune stop criteria (:func:`budgets`): an iteration count, an env-step
count, an episode count or a time limit each give one; a return target gives none (no one
knows when it will be reached). Tune stops a trial at the first criterion met, so the line
shows every budget and the earliest ETA. For sweeps (``rllib reproduce``, the beta
search) :class:`RunsProgress` counts finished runs against the total.
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

#: Stop criteria that are budgets (a counter that grows to the value), with their label.
BUDGET_LABELS: dict[str, str] = {
    "training_iteration": "iter",
    "num_env_steps_sampled_lifetime": "env_steps",
    "env_runners/num_env_steps_sampled_lifetime": "env_steps",
    "env_runners/num_episodes_lifetime": "episodes",
    "time_total_s": "time_s",
}


def eta_s(done: float, total: float, elapsed_s: float) -> float | None:
    """Seconds left at the average rate so far: ``elapsed * (total - done) / done``.

    Returns:
        ``None`` before any progress (``done <= 0``) or without elapsed time; 0 once
        ``done >= total``.
    """
    if done <= 0 or elapsed_s <= 0 or not math.isfinite(done):
        return None
    return max(total - done, 0.0) * elapsed_s / done


def format_duration(seconds: float | None) -> str:
    """``3725`` -> ``'1h02m'``, ``185`` -> ``'3m05s'``, ``9`` -> ``'9s'``; ``None`` -> ``'?'``."""
    if seconds is None or not math.isfinite(seconds):
        return "?"
    s = int(round(seconds))
    days, s = divmod(s, 86400)
    hours, s = divmod(s, 3600)
    minutes, s = divmod(s, 60)
    if days:
        return f"{days}d{hours:02d}h"
    if hours:
        return f"{hours}h{minutes:02d}m"
    if minutes:
        return f"{minutes}m{s:02d}s"
    return f"{s}s"


def metric(result: Mapping[str, Any], key: str) -> Any:
    """``result[key]`` where ``key`` may name a nested metric with '/' (as Tune flattens)."""
    if key in result:
        return result[key]
    value: Any = result
    for part in key.split("/"):
        if not isinstance(value, Mapping) or part not in value:
            return None
        value = value[part]
    return value


def budgets(stop: Mapping[str, Any]) -> dict[str, float]:
    """The stop criteria that are budgets, ``{key: N}`` (return targets are left out)."""
    return {k: float(v) for k, v in (stop or {}).items()
            if k in BUDGET_LABELS and isinstance(v, (int, float)) and v > 0}


@dataclass
class TrainProgress:
    """How far one trial is under its stop criteria.

    Attributes:
        done: Per budget label (``'iter'``, ``'env_steps'``, ...) the count so far.
        totals: Per budget label the stop value N.
        eta_s: Seconds to the earliest budget (the criterion Tune meets first); ``None``
            without a budget or before any progress.
    """

    done: dict[str, float]
    totals: dict[str, float]
    eta_s: float | None

    def of(self, label: str) -> str:
        """``'/N'`` for ``label``'s budget, or ``''`` without one."""
        return f"/{self.totals[label]:.0f}" if label in self.totals else ""

    def eta(self) -> str:
        """``'ETA 1h23m'`` (``'ETA ?'`` before progress), or ``''`` without a budget."""
        return f"ETA {format_duration(self.eta_s)}" if self.totals else ""


def train_progress(stop: Mapping[str, Any], result: Mapping[str, Any]) -> TrainProgress:
    """The progress of one Tune result under the stop criteria ``stop``.

    The ETA is from the result's ``time_total_s`` (which a resumed trial carries on).
    """
    elapsed = float(result.get("time_total_s") or 0.0)
    done, totals, etas = {}, {}, []
    for key, total in budgets(stop).items():
        value = metric(result, key)
        if value is None and key.endswith("num_env_steps_sampled_lifetime"):
            value = metric(result, "env_runners/num_env_steps_sampled_lifetime")
        label = BUDGET_LABELS[key]
        done[label], totals[label] = float(value or 0.0), total
        eta = eta_s(done[label], total, elapsed)
        if eta is not None:
            etas.append(eta)
    return TrainProgress(done, totals, min(etas) if etas else None)


@dataclass
class RunsProgress:
    """Runs done out of ``total`` in a sweep, and the ETA at this process's average rate.

    A resumed sweep starts with ``done`` > 0 (the runs finished before); its rate counts only
    the runs finished since :attr:`start_s`, so they do not make the ETA look short.

    Args:
        total: Runs in the sweep.
        label: What is counted (``'runs'``, ``'trials'``).
        done: Runs already finished at the start.
    """

    total: int
    label: str = "runs"
    done: int = 0
    start_s: float = field(default_factory=time.monotonic)
    done_here: int = 0

    def finished(self, n: int = 1) -> str:
        """Counts ``n`` more finished runs; returns :meth:`line`."""
        self.done += n
        self.done_here += n
        return self.line()

    def line(self) -> str:
        """``'runs 3/12 done, ETA 1h02m'`` (``'ETA ?'`` before the first run ends here)."""
        left = max(self.total - self.done, 0)
        eta = eta_s(self.done_here, self.done_here + left, time.monotonic() - self.start_s)
        return f"{self.label} {self.done}/{self.total} done, ETA {format_duration(eta)}"
