"""Seconds per PPO training iteration of each network setup, on navigation (this project only).

The setting BenchMARL's navigation baselines use (3 agents, 60 envs, 6000 env steps per
iteration, minibatch 400, 45 epochs). BenchMARL's own figures are not written down here: they
depend on the machine and its load, so ``benchmarks/peer_benchmarl.py`` runs BenchMARL and
this script's :func:`time_ours` in one invocation and prints the ratios.

    OMP_NUM_THREADS=1 python benchmarks/training_iteration.py [--iterations 3] [--short]
        [--setups ...]

Setups (:data:`SETUPS`): ``ippo_mlp`` (RLlib's MLP module), ``ippo`` (the HetGPPO network
with communication off), ``hetgppo``, and ``*_separate`` (``critic: separate``). Prints, per
setup, the median over iterations (after one warm-up iteration) of the whole iteration (wall
and CPU seconds), of sampling and of the learner update, and the load averages.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time
from typing import Any

import ray

from rllib_cohet.config import build_ppo_config

#: BenchMARL's navigation task settings that matter for speed (its defaults, 60 envs).
N_AGENTS = 3
NUM_ENVS = 60
SETTING = {"train_batch_size_per_learner": 6000, "minibatch_size": 400, "num_epochs": 45}
#: name -> (variant, model_config)
SETUPS: dict[str, tuple[str, dict]] = {
    "ippo_mlp": ("ippo_mlp", {}),
    "ippo": ("ippo", {}),
    "ippo_separate": ("ippo", {"critic": "separate"}),
    "hetgppo": ("hetgppo", {}),
    "hetgppo_separate": ("hetgppo", {"critic": "separate"}),
}


def load() -> str:
    """The machine's 1/5/15-minute load averages (other processes skew every timing)."""
    return "load {:.2f} {:.2f} {:.2f}".format(*os.getloadavg())


def _timed(obj: Any, method: str, seconds: list[float]) -> None:
    """Wraps ``obj.method`` (on the instance) so every call's seconds add to ``seconds[-1]``."""
    inner = getattr(obj, method)

    def timed(*args, **kwargs):
        start = time.perf_counter()
        try:
            return inner(*args, **kwargs)
        finally:
            seconds[-1] += time.perf_counter() - start

    setattr(obj, method, timed)


def time_ours(
    variant: str, iterations: int, training: dict[str, Any] | None = None,
    n_agents: int = N_AGENTS, num_envs: int = NUM_ENVS, model_config: dict | None = None,
) -> dict[str, float]:
    """Median seconds of ``iterations`` training iterations (after one warm-up) of ``variant``.

    Returns ``{"iter": .., "sample": .., "learn": .., "cpu": ..}``: the whole ``algo.train()``
    (wall and this process's CPU seconds), the local
    EnvRunner's ``sample`` and the ``LearnerGroup.update`` (learner connectors, GAE and all
    minibatch updates), timed around the calls (RLlib's own timers are smoothed across
    iterations, the warm-up included). Ray must be initialised.
    """
    config = build_ppo_config(
        "navigation", variant, **{"scenario_kwargs": {"n_agents": n_agents}},
        num_envs_per_env_runner=num_envs, **training or SETTING, seed=0,
        model_config=model_config or {},
    )
    algo = config.build_algo()
    algo.train()  # warm-up
    sample, learn, total, cpu = [], [], [], []
    _timed(algo.env_runner, "sample", sample)
    _timed(algo.learner_group, "update", learn)
    for _ in range(iterations):
        sample.append(0.0)
        learn.append(0.0)
        start, start_cpu = time.perf_counter(), time.process_time()
        algo.train()
        total.append(time.perf_counter() - start)
        cpu.append(time.process_time() - start_cpu)
    algo.stop()
    return {"iter": statistics.median(total), "sample": statistics.median(sample),
            "learn": statistics.median(learn), "cpu": statistics.median(cpu)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3, help="timed, after one warm-up")
    parser.add_argument("--short", action="store_true", help="one timed iteration")
    parser.add_argument("--setups", nargs="+", choices=sorted(SETUPS),
                        default=["ippo_mlp", "ippo", "hetgppo", "hetgppo_separate"])
    args = parser.parse_args()
    iterations = 1 if args.short else args.iterations
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    print(f"navigation, {N_AGENTS} agents, {NUM_ENVS} envs, 6000 env steps/iter, minibatch 400, "
          f"45 epochs; median of {iterations}; {load()}")
    print(f"{'setup':>16} {'iter s':>8} {'sample s':>9} {'learn s':>8} {'iter CPU s':>10}")
    for name in args.setups:
        variant, model_config = SETUPS[name]
        t = time_ours(variant, iterations, model_config=model_config)
        print(f"{name:>16} {t['iter']:8.1f} {t['sample']:9.1f} {t['learn']:8.1f} "
              f"{t['cpu']:10.1f}  {load()}", flush=True)
    ray.shutdown()


if __name__ == "__main__":
    main()
