"""Learning comparison: hetgppo vs cohet_team vs cohet_self, several seeds, one budget.

    OMP_NUM_THREADS=1 python benchmarks/cohet_comparison.py [--jobs 2] [--iterations 20]

Scenario: VMAS sampling (3 agents, heterogeneous lidar ranges), whose reward is one-time:
an agent is rewarded for the first visit of a grid cell, by the cell's value, with no shaping
term, the sparse setting in which the paper reports its clearest gain (Table 1: 17.81 for
HetGPPO vs 34.86 for CoHet_team). Each run trains ``--iterations`` x 6000 env steps; the
figure is the mean agent return (per-agent episode return, averaged over agents) of the
episodes of the last three iterations. Prints every run, then mean +- std over seeds.
``--jobs 2`` runs two trainings at a time (one per core), each a subprocess of this script.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time

VARIANTS = ("hetgppo", "cohet_team", "cohet_self")


def run_one(variant: str, seed: int, iterations: int, beta: float, scenario: str) -> float:
    import ray

    from rllib_cohet.config import build_ppo_config

    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    config = build_ppo_config(
        scenario, variant, num_envs_per_env_runner=60, seed=seed,
        **{"train_batch_size_per_learner": 6000, "minibatch_size": 1000,
                  "num_epochs": 10, "lr": 3e-4},
        **({"beta": beta} if variant != "hetgppo" else {}),
    )
    algo = config.build_algo()
    returns = []
    for _ in range(iterations):
        runners = algo.train()["env_runners"]
        value = runners.get("agent_mean_episode_return_mean", float("nan"))
        if value == value:
            returns.append(value)
    algo.stop()
    ray.shutdown()
    return statistics.mean(returns[-3:])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", nargs="+", default=list(VARIANTS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--iterations", type=int, default=20)
    parser.add_argument("--beta", type=float, default=0.05)
    parser.add_argument("--scenario", default="sampling")
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--one", nargs=2, metavar=("VARIANT", "SEED"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.one:
        value = run_one(args.one[0], int(args.one[1]), args.iterations, args.beta, args.scenario)
        print(f"RESULT {value}")
        return
    runs = [(v, s) for s in args.seeds for v in args.variants]
    print(f"{args.scenario}: {args.iterations} x 6000 env steps per run, beta {args.beta}, "
          f"lr 3e-4; mean agent return of the last 3 iterations")
    start, results, pending = time.perf_counter(), {}, list(runs)
    running: list[tuple[tuple[str, int], subprocess.Popen]] = []
    while pending or running:
        while pending and len(running) < args.jobs:
            v, s = pending.pop(0)
            cmd = [sys.executable, __file__, "--one", v, str(s), "--iterations",
                   str(args.iterations), "--beta", str(args.beta), "--scenario", args.scenario]
            running.append(((v, s), subprocess.Popen(cmd, stdout=subprocess.PIPE,
                                                     stderr=subprocess.DEVNULL, text=True)))
        (key, proc) = running.pop(0)
        out = proc.communicate()[0]
        lines = [line for line in out.splitlines() if line.startswith("RESULT ")]
        results[key] = float(lines[-1].split()[1]) if lines else float("nan")
        print(f"  {key[0]:>10} seed {key[1]}: {results[key]:8.3f}   "
              f"({time.perf_counter() - start:5.0f}s)", flush=True)
    print(f"{'variant':>10}  mean +- std over seeds {args.seeds}")
    for v in args.variants:
        values = [results[(v, s)] for s in args.seeds]
        std = statistics.stdev(values) if len(values) > 1 else 0.0
        print(f"{v:>10}  {statistics.mean(values):8.3f} +- {std:.3f}")


if __name__ == "__main__":
    main()
