"""A learning curve: team return vs env steps, for a budget that runs in minutes here.

    OMP_NUM_THREADS=1 python benchmarks/learning_curve.py [--variant hetgppo] [--minutes 14]

Trains ``--variant`` on ``--scenario`` (navigation, 3 heterogeneous agents by default) until
``--iterations`` or ``--minutes`` run out, printing one line per iteration: env steps, the
team return (summed over agents) and the agent-mean return of the episodes that ended in it.
Ends with the mean agent return of the first and the last five reporting iterations.
"""

from __future__ import annotations

import argparse
import math
import time

import ray

from rllib_cohet.config import build_ppo_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", default="hetgppo")
    parser.add_argument("--scenario", default="navigation")
    parser.add_argument("--n-agents", type=int, default=3)
    parser.add_argument("--iterations", type=int, default=200)
    parser.add_argument("--minutes", type=float, default=14.0)
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    config = build_ppo_config(
        args.scenario, args.variant,
        **{"scenario_kwargs": {"n_agents": args.n_agents}},
        num_envs_per_env_runner=60,
        **{"train_batch_size_per_learner": 6000, "minibatch_size": 1000,
                  "num_epochs": 10, "lr": args.lr},
        seed=args.seed,
    )
    algo = config.build_algo()
    print(f"{args.variant} on {args.scenario} ({args.n_agents} agents), lr {args.lr}, "
          f"seed {args.seed}, 6000 env steps/iteration")
    start, curve = time.perf_counter(), []
    for i in range(1, args.iterations + 1):
        runners = algo.train()["env_runners"]
        steps = int(runners["num_env_steps_sampled_lifetime"])
        team = runners.get("team_episode_return_mean", math.nan)
        if team == team:
            curve.append(runners["agent_mean_episode_return_mean"])
            print(f"iter {i:4d}  env_steps {steps:8d}  team_return {team:8.3f}  "
                  f"agent_return {curve[-1]:7.3f}  {time.perf_counter() - start:6.0f}s",
                  flush=True)
        if time.perf_counter() - start > 60 * args.minutes:
            break
    algo.stop()
    ray.shutdown()
    if len(curve) >= 10:
        first, last = sum(curve[:5]) / 5, sum(curve[-5:]) / 5
        print(f"agent return: first 5 reports {first:.3f}, last 5 reports {last:.3f}, "
              f"change {last - first:+.3f} after {steps} env steps")


if __name__ == "__main__":
    main()
