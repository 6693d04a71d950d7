"""Overhead of CoHet (cohet_team, cohet_self) over HetGPPO per training iteration.

    OMP_NUM_THREADS=1 python benchmarks/cohet_overhead.py [--agents 4 16] [--repeats 3]
        [--clock cpu]

Navigation with 4 and 16 agents, 60 envs, 6000 env steps per iteration, minibatch 1000,
10 epochs. A controlled comparison: the same sampled episodes and the same policy weights
go through each variant's learner update (CoHet adds nothing to sampling, and the cost of
HetGPPO's message passing depends on how many agents are within range, so comparing whole
training runs would mix in behaviour). Each learner's first update is an untimed warm-up;
then the variants' updates are timed in turn, ``--repeats`` rounds (so a change in the
machine's load hits all of them). Per variant it prints the median update seconds, the
iteration seconds (sampling + update) and the overhead against hetgppo. CoHet_team
predicts every agent's next observation with every agent's model (Eq. 5 over all pairs), so
its connector grows with n^2; the dynamics models' training grows with n.
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import time

import ray

from rllib_cohet.config import build_ppo_config

TRAINING = {"train_batch_size_per_learner": 6000, "minibatch_size": 1000, "num_epochs": 10}
#: This process's CPU seconds (robust to other jobs on the machine; sampling and the update
#: run here on one torch thread) or wall seconds (``--clock wall``).
CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}
CLOCK = [CLOCKS["cpu"]]


def _algo(variant: str, n_agents: int):
    return build_ppo_config(
        "navigation", variant, **{"scenario_kwargs": {"n_agents": n_agents}},
        num_envs_per_env_runner=60, seed=0, **TRAINING,
    ).build_algo()


def _update_seconds(algo, episodes, weights) -> float:
    algo.learner_group._learner.module.set_state(weights)  # same start every time
    eps = copy.deepcopy(episodes)
    start = CLOCK[0]()
    algo.learner_group.update(
        episodes=eps, num_epochs=TRAINING["num_epochs"],
        minibatch_size=TRAINING["minibatch_size"], shuffle_batch_per_epoch=True,
    )
    return CLOCK[0]() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--agents", type=int, nargs="+", default=[4, 16])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu")
    args = parser.parse_args()
    CLOCK[0] = CLOCKS[args.clock]
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    print("navigation, 60 envs, 6000 env steps/iter, minibatch 1000, 10 epochs; the same "
          f"episodes and weights through each learner; {args.clock} seconds; "
          "load %.2f %.2f %.2f" % os.getloadavg())
    print(f"{'agents':>6} {'variant':>10} {'sample s':>8} {'update s':>8} {'iter s':>7} "
          f"{'overhead':>8}")
    for n in args.agents:
        base = _algo("hetgppo", n)
        base.train()  # warm-up: sampler and learner
        start = CLOCK[0]()
        episodes = base.env_runner.sample(num_timesteps=TRAINING["train_batch_size_per_learner"])
        sample_s = CLOCK[0]() - start
        weights = base.learner_group._learner.module.get_state()
        algos = {"hetgppo": base, "cohet_team": _algo("cohet_team", n),
                 "cohet_self": _algo("cohet_self", n)}
        times: dict[str, list[float]] = {v: [] for v in algos}
        for algo in algos.values():  # warm-up: each learner's first update
            _update_seconds(algo, episodes, weights)
        for _ in range(args.repeats):  # interleaved, so load changes hit every variant
            for variant, algo in algos.items():
                times[variant].append(_update_seconds(algo, episodes, weights))
        base_iter = sample_s + statistics.median(times["hetgppo"])
        for variant, algo in algos.items():
            update_s = statistics.median(times[variant])
            iter_s = sample_s + update_s
            print(f"{n:6d} {variant:>10} {sample_s:8.2f} {update_s:8.2f} {iter_s:7.2f} "
                  f"{iter_s / base_iter - 1:8.1%}", flush=True)
            algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
