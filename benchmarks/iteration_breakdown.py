"""Where one PPO training iteration's time goes: sampling, connectors + GAE, forward, backward...

Timers are put around the calls RLlib makes in one ``algo.train()`` (an instrumented profile,
with none of cProfile's per-call overhead):

- ``sampling``: the local EnvRunner's ``sample``;
- ``connectors+GAE``: the learner connector pipeline (episodes -> train batch: tensors,
  HetGPPO's joint embeddings, CoHet's intrinsic reward, value estimates, GAE);
- ``forward``: ``MultiRLModule.forward_train`` of every minibatch;
- ``loss``: ``compute_losses`` (PPO's loss per module, value heads, loss metrics);
- ``backward``: ``compute_gradients`` (zeroing gradients and ``loss.backward()``);
- ``optimizer``: ``apply_gradients`` (finiteness checks and every optimizer's step);
- ``other``: the rest of the iteration (minibatch iterator, per-minibatch metrics,
  RLlib's bookkeeping, weight sync to the EnvRunner, result reduction).

    OMP_NUM_THREADS=1 python benchmarks/iteration_breakdown.py [--variant hetgppo]
        [--iterations 3 | --short] [--paper] [--compare-with OTHER_CHECKOUT] [--clock cpu]

``--paper``: the paper-scale iteration (navigation, 4 agents, cohet_team, 60000 env steps,
minibatch 4096, 40 epochs, 60 envs as in the configs); default: BenchMARL's setting (3
agents, 60 envs, 6000 steps, minibatch 400, 45 epochs). ``--compare-with DIR`` runs the
same measurement with the ``rllib_cohet`` package of another checkout (e.g. a git worktree
of an older commit) in a second process at the same time as this one (so that both see the
same load; on 2 cores each gets one), and prints both, with the ratios (this / other).
"""

from __future__ import annotations

import argparse
import inspect
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import ray

PARTS = ("sampling", "connectors+GAE", "forward", "loss", "backward", "optimizer", "other")
SMALL = {"n_agents": 3, "num_envs": 60, "variant": None,
         "training": {"train_batch_size_per_learner": 6000, "minibatch_size": 400,
                      "num_epochs": 45}}
PAPER = {"n_agents": 4, "num_envs": 60, "variant": "cohet_team",
         "training": {"train_batch_size_per_learner": 60000, "minibatch_size": 4096,
                      "num_epochs": 40}}


#: The clock: this process's CPU time by default (sampling and learning both run in this
#: process, on one torch thread), which other jobs on the machine skew far less than wall
#: time; ``--clock wall`` for wall-clock seconds.
CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}
clock = CLOCKS["cpu"]


class _TimedCall:
    """Stands in for a callable object (the connector pipeline), timing each call."""

    def __init__(self, inner: Any, seconds: dict[str, float], part: str) -> None:
        self._inner, self._seconds, self._part = inner, seconds, part

    def __call__(self, *args, **kwargs):
        start = clock()
        try:
            return self._inner(*args, **kwargs)
        finally:
            self._seconds[self._part] += clock() - start

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def _time_method(obj: Any, method: str, seconds: dict[str, float], part: str) -> None:
    setattr(obj, method, _TimedCall(getattr(obj, method), seconds, part))


def navigation_algo(variant: str, setting: dict[str, Any]) -> Any:
    """The algorithm of ``setting`` (:data:`SMALL`, :data:`PAPER` or one shaped like them)
    for ``variant`` on navigation, seed 0: built, not trained yet.

    Also builds through the older ``build_ppo_config`` signature, from before the settings
    redesign (``--compare-with`` a checkout such as 8f2d7be, the code the training-speed
    issue measured: settings passed as dicts). The one-off investigations that timed or
    counted this setting built here too (docs/performance_history.md).
    """
    from rllib_cohet.config import build_ppo_config

    n = setting["n_agents"]
    if "training" in inspect.signature(build_ppo_config).parameters:
        config = build_ppo_config(
            "navigation", variant, env_config={"scenario_kwargs": {"n_agents": n}},
            num_envs_per_env_runner=setting["num_envs"], training=dict(setting["training"]),
            seed=0,
        )
    else:
        config = build_ppo_config(
            "navigation", variant, **{"scenario_kwargs": {"n_agents": n}},
            num_envs_per_env_runner=setting["num_envs"], **setting["training"], seed=0,
        )
    return config.build_algo()


def measure(variant: str, iterations: int, setting: dict[str, Any]) -> dict[str, float]:
    """Median seconds per part over ``iterations`` iterations after one warm-up."""
    algo = navigation_algo(variant, setting)
    algo.train()  # warm-up
    seconds: dict[str, float] = dict.fromkeys(PARTS, 0.0)
    learner = algo.learner_group._learner
    _time_method(algo.env_runner, "sample", seconds, "sampling")
    learner._learner_connector = _TimedCall(learner._learner_connector, seconds,
                                            "connectors+GAE")
    _time_method(learner.module, "forward_train", seconds, "forward")
    _time_method(learner, "compute_losses", seconds, "loss")
    _time_method(learner, "compute_gradients", seconds, "backward")
    _time_method(learner, "apply_gradients", seconds, "optimizer")
    rows = []
    for _ in range(iterations):
        for part in PARTS:
            seconds[part] = 0.0
        start = clock()
        algo.train()
        total = clock() - start
        seconds["other"] = total - sum(seconds[p] for p in PARTS if p != "other")
        rows.append({**seconds, "iteration": total})
    algo.stop()
    return {k: statistics.median(r[k] for r in rows) for k in rows[0]}


def _table(label: str, figures: dict[str, float], base: dict[str, float] | None) -> None:
    """One row: the seconds, or (with ``base``) the ratios figures / base."""
    keys = (*PARTS, "iteration")
    if base is None:
        cells = [f"{figures[k]:>8.2f}" for k in keys]
    else:
        cells = [f"{figures[k] / base[k]:>8.2f}" if base[k] > 1e-3 else f"{'-':>8}"
                 for k in keys]
    print(f"{label:>12} " + " ".join(cells))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", default=None, help="default: hetgppo (cohet_team: --paper)")
    parser.add_argument("--iterations", type=int, default=3, help="timed, after one warm-up")
    parser.add_argument("--short", action="store_true", help="one timed iteration")
    parser.add_argument("--paper", action="store_true", help="the paper-scale iteration")
    parser.add_argument("--compare-with", type=Path, default=None,
                        help="another checkout whose rllib_cohet is measured right after")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu",
                        help="cpu: this process's CPU seconds (robust to load); wall: wall clock")
    parser.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args()
    global clock
    clock = CLOCKS[args.clock]
    setting = PAPER if args.paper else SMALL
    variant = args.variant or setting["variant"] or "hetgppo"
    iterations = 1 if args.short else args.iterations
    other = None
    if args.compare_with is not None:  # runs at the same time, so both see the same load
        cmd = [sys.executable, __file__, "--variant", variant, "--iterations", str(iterations),
               "--clock", args.clock, "--json", *(["--paper"] if args.paper else [])]
        env = {**os.environ, "PYTHONPATH": str(args.compare_with.resolve())}
        other = subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL,
                                 text=True)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    before = "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())
    figures = measure(variant, iterations, setting)
    ray.shutdown()
    if args.json:
        print("BREAKDOWN " + json.dumps(figures))
        return
    tr = setting["training"]
    print(f"navigation, {variant}, {setting['n_agents']} agents, {setting['num_envs']} envs, "
          f"{tr['train_batch_size_per_learner']} env steps/iter, minibatch "
          f"{tr['minibatch_size']}, {tr['num_epochs']} epochs; median of {iterations}; "
          f"{args.clock} seconds")
    print(f"{'':>12} " + " ".join(f"{k[:8]:>8}" for k in (*PARTS, "iteration")))
    _table("this", figures, None)
    if other is not None:
        out, _ = other.communicate()
        if other.returncode != 0:
            raise SystemExit(f"the run with {args.compare_with} failed ({other.returncode})")
        line = next(x for x in out.splitlines() if x.startswith("BREAKDOWN "))
        theirs = json.loads(line.removeprefix("BREAKDOWN "))
        _table("other", theirs, None)
        _table("this / other", figures, theirs)
    print(f"({before} at the start, load %.2f %.2f %.2f at the end)" % os.getloadavg())


if __name__ == "__main__":
    main()
