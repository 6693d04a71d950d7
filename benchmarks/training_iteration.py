"""Seconds per PPO training iteration, IPPO vs HetGPPO, on navigation.

The setting in which BenchMARL 1.5.2 (TorchRL) took about 19 s per iteration for IPPO (an
MLP) and about 36 s with a GNN (GraphConv) actor on this machine kind (DESIGN.md section 5):
3 agents, 60 envs, 6000 env steps per iteration, minibatch 400, 45 epochs. Target: at most
0.7x those.

    OMP_NUM_THREADS=1 python benchmarks/training_iteration.py [--iterations 3] [--setups ...]

Setups (:data:`SETUPS`): ``ippo_mlp`` (RLlib's MLP module), ``ippo`` (the HetGPPO network
with communication off), ``hetgppo``, and ``*_separate`` (``critic: separate``). Prints, per
setup, the median over iterations (after one warm-up iteration) of the whole iteration, of
sampling and of the learner update, the ratio to BenchMARL's figure for the same kind of
model, and the load average before and after (the figures are only comparable within a run).
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import ray

from rllib_cohet.config import build_ppo_config

BENCHMARL_SECONDS = {"ippo_mlp": 19.0, "ippo": 19.0, "hetgppo": 36.0}
SETTING = {"train_batch_size_per_learner": 6000, "minibatch_size": 400, "num_epochs": 45}
#: name -> (variant, model_config)
SETUPS: dict[str, tuple[str, dict]] = {
    "ippo_mlp": ("ippo_mlp", {}),
    "ippo": ("ippo", {}),
    "ippo_separate": ("ippo", {"critic": "separate"}),
    "hetgppo": ("hetgppo", {}),
    "hetgppo_separate": ("hetgppo", {"critic": "separate"}),
}


def _load() -> str:
    return " ".join(f"{x:.1f}" for x in os.getloadavg())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3, help="timed, after one warm-up")
    parser.add_argument("--setups", nargs="+", choices=sorted(SETUPS),
                        default=["ippo_mlp", "ippo", "hetgppo", "hetgppo_separate"])
    args = parser.parse_args()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    print("navigation, 3 agents, 60 envs, 6000 env steps/iter, minibatch 400, 45 epochs")
    print(f"load average (1, 5, 15 min) at start: {_load()}")
    print(f"{'setup':>16} {'iter s':>8} {'sample s':>9} {'learn s':>8} "
          f"{'BenchMARL s':>11} {'ratio':>6}")
    for name in args.setups:
        variant, model_config = SETUPS[name]
        config = build_ppo_config(
            "navigation", variant, env_config={"scenario_kwargs": {"n_agents": 3}},
            num_envs_per_env_runner=60, training=SETTING, seed=0, model_config=model_config,
        )
        algo = config.build_algo()
        algo.train()  # warm-up
        total, sample, learn = [], [], []
        for _ in range(args.iterations):
            start = time.perf_counter()
            result = algo.train()
            total.append(time.perf_counter() - start)
            timers = result["timers"]
            sample.append(timers["env_runner_sampling_timer"])
            learn.append(timers["learner_update_timer"])
        algo.stop()
        t = statistics.median(total)
        print(f"{name:>16} {t:8.1f} {statistics.median(sample):9.1f} "
              f"{statistics.median(learn):8.1f} {BENCHMARL_SECONDS[variant]:11.0f} "
              f"{t / BENCHMARL_SECONDS[variant]:6.2f}", flush=True)
    print(f"load average (1, 5, 15 min) at end: {_load()}")
    ray.shutdown()


if __name__ == "__main__":
    main()
