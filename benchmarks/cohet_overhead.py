"""Overhead of CoHet (cohet_team, cohet_self) over HetGPPO per training iteration.

    OMP_NUM_THREADS=1 python benchmarks/cohet_overhead.py [--agents 4 16] [--iterations 2]

Navigation with 4 and 16 agents, 60 envs, 6000 env steps per iteration, minibatch 1000,
10 epochs. Prints the median seconds per iteration (after one warm-up) of each variant and
the overhead against hetgppo measured in the same run. CoHet_team predicts every agent's
next observation with every agent's model (Eq. 5 over all pairs), so its connector cost
grows with n^2; the dynamics models' training grows with n.
"""

from __future__ import annotations

import argparse
import statistics
import time

import ray

from rllib_cohet.config import build_ppo_config


def seconds_per_iteration(variant: str, n_agents: int, iterations: int) -> float:
    config = build_ppo_config(
        "navigation", variant, env_config={"scenario_kwargs": {"n_agents": n_agents}},
        num_envs_per_env_runner=60, seed=0,
        training={"train_batch_size_per_learner": 6000, "minibatch_size": 1000,
                  "num_epochs": 10},
    )
    algo = config.build_algo()
    algo.train()  # warm-up
    times = []
    for _ in range(iterations):
        start = time.perf_counter()
        algo.train()
        times.append(time.perf_counter() - start)
    algo.stop()
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[4, 16])
    parser.add_argument("--iterations", type=int, default=2)
    args = parser.parse_args()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    print("navigation, 60 envs, 6000 env steps/iter, minibatch 1000, 10 epochs; s/iteration")
    print(f"{'agents':>6} {'hetgppo':>8} {'cohet_team':>10} {'cohet_self':>10} "
          f"{'team overhead':>13} {'self overhead':>13}")
    for n in args.agents:
        base = seconds_per_iteration("hetgppo", n, args.iterations)
        team = seconds_per_iteration("cohet_team", n, args.iterations)
        self_ = seconds_per_iteration("cohet_self", n, args.iterations)
        print(f"{n:6d} {base:8.2f} {team:10.2f} {self_:10.2f} "
              f"{team / base - 1:13.1%} {self_ / base - 1:13.1%}", flush=True)
    ray.shutdown()


if __name__ == "__main__":
    main()
