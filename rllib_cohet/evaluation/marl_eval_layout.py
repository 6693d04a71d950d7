"""marl-eval's result-file layout: writer, reader and validator (no marl-eval dependency).

The layout (Gorsane et al., NeurIPS 2022, "Towards a Standardised Performance Evaluation
Protocol for Cooperative MARL"; written by marl-eval's ``JsonLogger`` and by BenchMARL)::

    {env: {task: {algorithm: {seed: {
        "step_0": {"step_count": 0, "return": [per-episode values], ...},
        "step_1": {"step_count": 60000, "return": [...], ...},
        ...
        "absolute_metrics": {"return": [per-episode values], ...},
    }}}}}

``step_k`` is the k-th evaluation during training (``step_count``: environment steps so
far); ``absolute_metrics`` holds the re-evaluation of the best (or final) policy at the end
with more episodes (the "absolute metric"). Seeds are named ``seed_<n>`` as marl-eval's
logger does. marl-eval lower-cases every key and forbids commas in algorithm names, so
keys that differ only by case and algorithm names with a comma are refused here too. Every
step and the absolute metrics carry the same metric names (marl-eval normalises a metric at
every step); a step may also hold ``elapsed_time`` (a number, as marl-eval's logger writes).

Files written by :func:`write_marl_eval` load with marl-eval's ``data_process_pipeline``.
Pure Python (no Ray, no torch).
"""

from __future__ import annotations

import json
import math
import os
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rllib_cohet.settings import ExperimentError

#: The key of the end-of-training re-evaluation.
ABSOLUTE_METRICS = "absolute_metrics"
#: Environment steps at an evaluation.
STEP_COUNT = "step_count"
#: Wall-clock seconds marl-eval's logger adds to each step (a number, not a metric list).
ELAPSED_TIME = "elapsed_time"
#: What the layout looks like, for error messages.
LAYOUT = ('{env: {task: {algorithm: {seed: {"step_<k>": {"step_count": int, metric: '
          '[values]}, ..., "absolute_metrics": {metric: [values]}}}}}}')
_STEP_KEY = re.compile(r"step_(\d+)")


class MarlEvalLayoutError(ExperimentError):
    """A result file (or data for one) that is not in marl-eval's layout."""


@dataclass(frozen=True)
class EvalStep:
    """One evaluation during training.

    Attributes:
        step_count: Environment steps sampled for training when it ran.
        metrics: Metric name -> one value per evaluation episode.
    """

    step_count: int
    metrics: Mapping[str, Sequence[float]]


@dataclass(frozen=True)
class EvalRun:
    """One training run's evaluations (one seed of one algorithm on one task).

    Attributes:
        env: Environment suite, e.g. ``"vmas"``.
        task: Task (scenario), e.g. ``"navigation"``.
        algorithm: Algorithm name, e.g. ``"cohet_team"``.
        seed: The seed (an int becomes the key ``seed_<n>``) or the seed key itself.
        steps: The evaluations during training, in order (``step_0``, ``step_1``, ...).
        absolute: The absolute metric: metric name -> one value per episode.
    """

    env: str
    task: str
    algorithm: str
    seed: int | str
    steps: Sequence[EvalStep]
    absolute: Mapping[str, Sequence[float]]

    @property
    def seed_key(self) -> str:
        """The seed's key in the file (``seed_<n>`` for an int seed)."""
        return seed_key(self.seed)


def seed_key(seed: int | str) -> str:
    """``seed_<n>`` for an int seed (marl-eval's logger names seeds so), else ``seed``."""
    if isinstance(seed, bool) or not isinstance(seed, int | str):
        raise MarlEvalLayoutError(f"seed must be an int or a str, got {seed!r}")
    return f"seed_{seed}" if isinstance(seed, int) else seed


def to_marl_eval(runs: Iterable[EvalRun]) -> dict[str, Any]:
    """marl-eval's nested dict of ``runs`` (validated).

    Raises:
        MarlEvalLayoutError: Two runs with the same (env, task, algorithm, seed), or data
            the layout does not allow (see :func:`validate_marl_eval`).
    """
    data: dict[str, Any] = {}
    for run in runs:
        seeds = data.setdefault(run.env, {}).setdefault(run.task, {}).setdefault(
            run.algorithm, {})
        key = run.seed_key
        if key in seeds:
            raise MarlEvalLayoutError(
                f"two runs for {run.env}/{run.task}/{run.algorithm}/{key}; give each run "
                "its own seed")
        record: dict[str, Any] = {}
        for k, step in enumerate(run.steps):
            record[f"step_{k}"] = {STEP_COUNT: step.step_count,
                                   **{m: _floats(v) for m, v in step.metrics.items()}}
        record[ABSOLUTE_METRICS] = {m: _floats(v) for m, v in run.absolute.items()}
        seeds[key] = record
    validate_marl_eval(data, "the runs to write")
    return data


def write_marl_eval(runs: Iterable[EvalRun], path: str | os.PathLike) -> Path:
    """Write ``runs`` as one marl-eval JSON file (atomically: a temp file, then renamed).

    Returns:
        The path written.
    """
    data = to_marl_eval(runs)
    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(data, indent=2) + "\n")
    tmp.replace(path)
    return path


def read_marl_eval(path: str | os.PathLike) -> list[EvalRun]:
    """The runs of one marl-eval JSON file, validated.

    Raises:
        MarlEvalLayoutError: The file is missing, not JSON, or not in marl-eval's layout
            (the message names the file and the first bad key).
    """
    path = Path(path)
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise MarlEvalLayoutError(f"{path}: no such results file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise MarlEvalLayoutError(f"{path}: not a JSON file ({e})") from None
    return from_marl_eval(data, str(path))


def from_marl_eval(data: Any, source: str) -> list[EvalRun]:
    """The runs of marl-eval's nested dict ``data`` (validated; ``source`` names it in errors)."""
    validate_marl_eval(data, source)
    runs = []
    for env, tasks in data.items():
        for task, algorithms in tasks.items():
            for algorithm, seeds in algorithms.items():
                for key, record in seeds.items():
                    steps = sorted((int(_STEP_KEY.fullmatch(s).group(1)), v)
                                   for s, v in record.items() if s != ABSOLUTE_METRICS)
                    runs.append(EvalRun(
                        env=env, task=task, algorithm=algorithm, seed=key,
                        steps=tuple(EvalStep(int(v[STEP_COUNT]), {
                            m: _as_list(x) for m, x in v.items()
                            if m not in (STEP_COUNT, ELAPSED_TIME)}) for _, v in steps),
                        absolute={m: _as_list(x)
                                  for m, x in record[ABSOLUTE_METRICS].items()}))
    return runs


def validate_marl_eval(data: Any, source: str) -> None:
    """Check that ``data`` is in marl-eval's layout.

    Args:
        data: The parsed JSON.
        source: What to call it in the error (the file's path).

    Raises:
        MarlEvalLayoutError: ``"<source>: <key path>: <what is wrong>"`` for the first bad
            entry, with the layout expected.
    """
    def fail(where: Sequence[str], what: str) -> None:
        at = "/".join(where)
        raise MarlEvalLayoutError(
            f"{source}: {at + ': ' if at else ''}{what}; marl-eval's layout is {LAYOUT}")

    def level(obj: Any, where: list[str], what: str) -> None:
        if not isinstance(obj, dict) or not obj:
            fail(where, f"expected a non-empty mapping of {what}, got {_show(obj)}")
        seen: dict[str, str] = {}
        for key in obj:
            if not isinstance(key, str) or not key:
                fail(where, f"{what} names must be non-empty strings, got {key!r}")
            if key.lower() in seen:
                fail(where, f"{seen[key.lower()]!r} and {key!r} differ only by case "
                     "(marl-eval lower-cases keys)")
            seen[key.lower()] = key

    level(data, [], "environments")
    for env, tasks in data.items():
        level(tasks, [env], "tasks")
        for task, algorithms in tasks.items():
            level(algorithms, [env, task], "algorithms")
            for algorithm, seeds in algorithms.items():
                if "," in algorithm:
                    fail([env, task], f"algorithm name {algorithm!r} has a comma "
                         "(marl-eval forbids it)")
                level(seeds, [env, task, algorithm], "seeds")
                for key, record in seeds.items():
                    _check_run(record, [env, task, algorithm, key], fail, level)


def _check_run(record: Any, where: list[str], fail, level) -> None:
    level(record, where, '"step_<k>" entries and "absolute_metrics"')
    bad = [k for k in record if k != ABSOLUTE_METRICS and not _STEP_KEY.fullmatch(k)]
    if bad:
        fail(where, f"unknown key {bad[0]!r} (expected step_<k> or {ABSOLUTE_METRICS})")
    if ABSOLUTE_METRICS not in record:
        fail(where, f"no {ABSOLUTE_METRICS!r} entry (the end-of-training re-evaluation)")
    steps = sorted((int(_STEP_KEY.fullmatch(k).group(1)), k) for k in record
                   if k != ABSOLUTE_METRICS)
    if not steps:
        fail(where, "no step_<k> entry (evaluations during training)")
    names = _metrics(record[ABSOLUTE_METRICS], [*where, ABSOLUTE_METRICS], fail, step=False)
    last = -1
    for _, k in steps:
        step = record[k]
        at = [*where, k]
        step_names = _metrics(step, at, fail, step=True)
        count = step[STEP_COUNT]
        if count < last:
            fail(at, f"step_count {count} is below the previous step's {last}")
        last = count
        if step_names != names:
            fail(at, f"metrics {sorted(step_names)} differ from {ABSOLUTE_METRICS}'s "
                 f"{sorted(names)} (marl-eval needs the same metrics at every step)")


def _metrics(entry: Any, where: list[str], fail, step: bool) -> set[str]:
    if not isinstance(entry, dict):
        fail(where, f"expected a mapping of metric -> values, got {_show(entry)}")
    if step:
        count = entry.get(STEP_COUNT)
        if isinstance(count, bool) or not isinstance(count, int) or count < 0:
            fail(where, f"step_count must be an int >= 0, got {_show(count)}")
        elapsed = entry.get(ELAPSED_TIME, 0.0)
        if not _is_number(elapsed):
            fail(where, f"elapsed_time must be a number, got {_show(elapsed)}")
    elif STEP_COUNT in entry:
        fail(where, "has a step_count; absolute_metrics holds metrics only")
    names = {m for m in entry if m not in (STEP_COUNT, ELAPSED_TIME)}
    if not names:
        fail(where, "no metric (e.g. \"return\": [per-episode values])")
    for m in names:
        values = entry[m]
        ok = (_is_number(values) or isinstance(values, list) and values
              and all(_is_number(v) for v in values))
        if not ok:
            fail([*where, m], f"expected a non-empty list of finite numbers (one per "
                 f"episode), got {_show(values)}")
    return names


def _is_number(x: Any) -> bool:
    return isinstance(x, int | float) and not isinstance(x, bool) and math.isfinite(x)


def _as_list(x: Any) -> list[float]:
    return [float(v) for v in x] if isinstance(x, list) else [float(x)]


def _floats(values: Sequence[float]) -> list[float]:
    if isinstance(values, str | bytes):
        raise MarlEvalLayoutError(f"metric values must be numbers, got {values!r}")
    try:
        return [float(v) for v in values]
    except (TypeError, ValueError):
        raise MarlEvalLayoutError(
            f"metric values must be a sequence of numbers, got {_show(values)}") from None


def _show(x: Any) -> str:
    text = repr(x)
    return text if len(text) <= 60 else text[:57] + "..."
