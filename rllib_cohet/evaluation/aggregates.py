"""Aggregate scores over runs and tasks with stratified bootstrap intervals (rliable).

Agarwal, Schwarzer, Castro, Courville, Bellemare, "Deep Reinforcement Learning at the Edge
of the Statistical Precipice", NeurIPS 2021. Scores are a matrix ``[runs, tasks]`` of
normalised scores per algorithm (``[runs, tasks, evaluations]`` for sample-efficiency
curves). The point estimates are rliable's ``metrics`` functions; the intervals come from
rliable's stratified bootstrap (runs resampled within each task), percentile method:

- IQM: the mean of the middle 50% of all ``runs x tasks`` scores (``scipy.stats.trim_mean``
  cutting 25% at each end);
- mean: the mean over tasks of the per-task mean over runs;
- median: the median over tasks of the per-task mean over runs;
- optimality gap: ``gamma - mean(min(score, gamma))`` with ``gamma = 1`` (how far below the
  normalised target the scores are, a score above it counting as ``gamma``);
- probability of improvement ``P(X > Y)``: per task, the Mann-Whitney U statistic of X's
  runs against Y's divided by ``runs_X * runs_Y`` (a tie counts 1/2), averaged over tasks;
- performance profile: the fraction of all ``runs x tasks`` scores above each threshold tau.

Pure numpy/scipy/rliable (no Ray, no torch); rliable is imported on first use.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

#: Bootstrap replications by default (Agarwal et al. use 50,000 for final figures).
DEFAULT_REPS = 2000
#: Coverage of every interval.
CONFIDENCE = 0.95


@dataclass(frozen=True)
class Interval:
    """A point estimate with its stratified bootstrap 95% confidence interval."""

    estimate: float
    low: float
    high: float


def _rliable():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        from rliable import library, metrics
    return library, metrics


def _matrix(scores: np.ndarray) -> np.ndarray:
    scores = np.asarray(scores, dtype=float)
    if scores.ndim != 2 or 0 in scores.shape:
        raise ValueError(f"scores must be a non-empty [runs, tasks] matrix, got shape "
                         f"{scores.shape}")
    return scores


def iqm(scores: np.ndarray) -> float:
    """Interquartile mean of all ``[runs, tasks]`` scores (rliable's ``aggregate_iqm``)."""
    return float(_rliable()[1].aggregate_iqm(_matrix(scores)))


def mean(scores: np.ndarray) -> float:
    """Mean over tasks of the per-task mean over runs (rliable's ``aggregate_mean``)."""
    return float(_rliable()[1].aggregate_mean(_matrix(scores)))


def median(scores: np.ndarray) -> float:
    """Median over tasks of the per-task mean over runs (rliable's ``aggregate_median``)."""
    return float(_rliable()[1].aggregate_median(_matrix(scores)))


def optimality_gap(scores: np.ndarray, gamma: float = 1.0) -> float:
    """``gamma - mean(min(scores, gamma))`` (rliable's ``aggregate_optimality_gap``)."""
    return float(_rliable()[1].aggregate_optimality_gap(_matrix(scores), gamma))


def probability_of_improvement(scores_x: np.ndarray, scores_y: np.ndarray) -> float:
    """``P(X > Y)`` averaged over tasks (rliable's ``probability_of_improvement``).

    Args:
        scores_x: ``[runs_x, tasks]``.
        scores_y: ``[runs_y, tasks]``, the same tasks in the same order.
    """
    x, y = _matrix(scores_x), _matrix(scores_y)
    if x.shape[1] != y.shape[1]:
        raise ValueError(f"X and Y must cover the same tasks, got shapes {x.shape} and "
                         f"{y.shape}")
    return float(_rliable()[1].probability_of_improvement(x, y))


#: Name -> point estimate of the four aggregates, in the order of every table and figure.
AGGREGATES: dict[str, Callable[[np.ndarray], float]] = {
    "IQM": iqm, "mean": mean, "median": median, "optimality gap": optimality_gap}


def _intervals(score_dict: Mapping, func: Callable, reps: int, seed: int
               ) -> tuple[dict, dict]:
    library, _ = _rliable()
    # rliable 1.2 draws its stratified resamples from numpy's global RNG (not the
    # random_state it hands to arch): seed that for the call, then put its state back.
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():  # arch: random_state is deprecated (rliable passes it)
            warnings.simplefilter("ignore", FutureWarning)
            return library.get_interval_estimates(
                score_dict, func, reps=reps, confidence_interval_size=CONFIDENCE,
                random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(state)


def aggregate_intervals(score_dict: Mapping[str, np.ndarray], reps: int = DEFAULT_REPS,
                        seed: int = 0) -> dict[str, dict[str, Interval]]:
    """IQM, mean, median and optimality gap of each algorithm with 95% CIs.

    Args:
        score_dict: Algorithm -> normalised scores ``[runs, tasks]``.
        reps: Bootstrap replications.
        seed: Seed of the bootstrap (same seed, same intervals).

    Returns:
        Algorithm -> aggregate name (:data:`AGGREGATES`) -> :class:`Interval`.
    """
    names = list(AGGREGATES)

    def func(x: np.ndarray) -> np.ndarray:
        return np.array([AGGREGATES[n](x) for n in names])

    points, cis = _intervals({a: _matrix(s) for a, s in score_dict.items()}, func, reps, seed)
    return {a: {n: Interval(float(points[a][i]), float(cis[a][0, i]), float(cis[a][1, i]))
                for i, n in enumerate(names)} for a in score_dict}


def improvement_intervals(score_dict: Mapping[str, np.ndarray],
                          pairs: Sequence[tuple[str, str]], reps: int = DEFAULT_REPS,
                          seed: int = 0) -> dict[tuple[str, str], Interval]:
    """``P(X > Y)`` for each pair ``(X, Y)`` with 95% CIs (independent stratified bootstrap).

    Returns:
        ``(X, Y)`` -> :class:`Interval`.
    """
    data = {f"{x},{y}": (_matrix(score_dict[x]), _matrix(score_dict[y])) for x, y in pairs}

    def func(x: np.ndarray, y: np.ndarray) -> np.ndarray:
        return np.array([probability_of_improvement(x, y)])

    points, cis = _intervals(data, func, reps, seed)
    return {(x, y): Interval(float(points[f"{x},{y}"][0]), float(cis[f"{x},{y}"][0, 0]),
                             float(cis[f"{x},{y}"][1, 0])) for x, y in pairs}


def performance_profiles(score_dict: Mapping[str, np.ndarray], taus: np.ndarray,
                         reps: int = DEFAULT_REPS, seed: int = 0
                         ) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """Score distributions: the fraction of ``runs x tasks`` scores above each tau.

    Returns:
        Algorithm -> ``(profile, low, high)``, each of ``len(taus)``.
    """
    library, _ = _rliable()
    taus = np.asarray(taus, dtype=float)

    def func(x: np.ndarray) -> np.ndarray:
        return library.score_distributions(x, taus)

    points, cis = _intervals({a: _matrix(s) for a, s in score_dict.items()}, func, reps, seed)
    return {a: (np.asarray(points[a]), cis[a][0], cis[a][1]) for a in score_dict}


def iqm_curves(curve_dict: Mapping[str, np.ndarray], reps: int = DEFAULT_REPS, seed: int = 0
               ) -> dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """IQM at each evaluation (sample-efficiency curves) with 95% CIs.

    Args:
        curve_dict: Algorithm -> normalised scores ``[runs, tasks, evaluations]``.

    Returns:
        Algorithm -> ``(iqm, low, high)``, each of ``evaluations``.
    """
    _, metrics = _rliable()

    def func(x: np.ndarray) -> np.ndarray:
        return np.array([metrics.aggregate_iqm(x[..., k]) for k in range(x.shape[-1])])

    data = {a: np.asarray(c, dtype=float) for a, c in curve_dict.items()}
    for a, c in data.items():
        if c.ndim != 3 or 0 in c.shape:
            raise ValueError(f"{a}: curves must be [runs, tasks, evaluations], got {c.shape}")
    points, cis = _intervals(data, func, reps, seed)
    return {a: (np.asarray(points[a]), cis[a][0], cis[a][1]) for a in data}
