"""A minibatch update with the agents' parameters shared as one leaf per layer, against
``torch.stack`` of them every call: the same learner, the same batch, interleaved.

``StackedParameters`` (``rllib_cohet/nn/stacked_parameters.py``) computes the same update,
bit for bit (tests/test_fast_learner.py), with fewer ops. This measures what that is worth:
one learner at BenchMARL's setting (navigation, 3 agents, 60 envs, 6000 env steps, minibatch
400), one sampled batch, then ``--reps`` pairs of ``learner.update`` (``--epochs`` epochs
each, from the same state), the two ways alternating inside each pair and the pair's order
alternating too, so that both see the same load. Prints per variant the median CPU
milliseconds per minibatch update both ways (a ``learner.update`` call's CPU time over its
minibatches, so its learner connectors and GAE are in it, the same both ways), the ratio of
the medians and the median of the per-pair ratios.

    OMP_NUM_THREADS=1 python benchmarks/shared_stack_speed.py [--variants ippo hetgppo]
        [--reps 7] [--epochs 4]
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import time

import numpy as np
import ray
import torch

from rllib_cohet.config import build_ppo_config
from rllib_cohet.nn.stacked_parameters import StackedParameters

SETTING = {"train_batch_size_per_learner": 6000, "minibatch_size": 400, "num_epochs": 45}


def measure(variant: str, reps: int, epochs: int) -> dict[bool, list[float]]:
    """CPU ms per minibatch update, per rep, with the shared stack (True) and without."""
    algo = build_ppo_config("navigation", variant, scenario_kwargs={"n_agents": 3},
                            num_envs_per_env_runner=60, **SETTING, seed=0).build_algo()
    learner = algo.learner_group._learner
    episodes = algo.env_runner.sample(num_timesteps=SETTING["train_batch_size_per_learner"])
    state = copy.deepcopy(learner.get_state())
    updates = epochs * SETTING["train_batch_size_per_learner"] // SETTING["minibatch_size"]
    ms: dict[bool, list[float]] = {True: [], False: []}
    try:
        for rep in range(reps + 1):  # the first pair warms up
            for shared in (True, False) if rep % 2 else (False, True):
                StackedParameters.enabled = shared
                learner.set_state(state)
                batch = copy.deepcopy(episodes)
                np.random.seed(rep)
                start = time.process_time()
                learner.update(episodes=batch, num_epochs=epochs,
                               minibatch_size=SETTING["minibatch_size"],
                               shuffle_batch_per_epoch=True)
                if rep:
                    ms[shared].append((time.process_time() - start) / updates * 1e3)
    finally:
        StackedParameters.enabled = True
        algo.stop()
    return ms


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", nargs="+", default=["ippo", "hetgppo"])
    parser.add_argument("--reps", type=int, default=7, help="timed pairs, after one warm-up")
    parser.add_argument("--epochs", type=int, default=4, help="epochs per update call")
    args = parser.parse_args()
    torch.set_num_threads(1)
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    print(f"navigation, 3 agents, 6000 env steps, minibatch 400, {args.epochs} epochs per "
          f"update call, {args.reps} pairs; CPU ms per minibatch update (median)")
    print(f"{'variant':>10} {'shared':>8} {'stack':>8} {'ratio':>7} {'paired':>7}")
    for variant in args.variants:
        before = os.getloadavg()[0]
        ms = measure(variant, args.reps, args.epochs)
        shared, stack = statistics.median(ms[True]), statistics.median(ms[False])
        paired = statistics.median(a / b for a, b in zip(ms[True], ms[False], strict=True))
        print(f"{variant:>10} {shared:8.2f} {stack:8.2f} {shared / stack:7.3f} {paired:7.3f}"
              f"   (load {before:.2f} before, {os.getloadavg()[0]:.2f} after)", flush=True)
    ray.shutdown()


if __name__ == "__main__":
    main()
