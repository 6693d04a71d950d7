"""One VMAS joint passage step: VMAS's own scenario beside JointPassageScenario (same numbers).

    OMP_NUM_THREADS=1 python benchmarks/joint_passage_step.py [--num-envs 30 300] [--steps 100]

The reference profile's joint passage (collision penalty on), random actions, this process's
CPU seconds per ``env.step`` (the whole step: physics, rewards, observations), VMAS's class
and ours timed in turns of 20 steps in one process, so both see the same load. Prints the
milliseconds per step of each and the ratio ours / VMAS's.
"""

from __future__ import annotations

import argparse
import os
import time

import torch
import vmas
from vmas.scenarios.joint_passage import Scenario

from rllib_cohet.envs.joint_passage_scenario import JointPassageScenario
from rllib_cohet.experiment.settings import load_experiment

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def reference_kwargs() -> dict:
    """The reference profile's joint passage kwargs (configs/reference/joint_passage_*.yaml)."""
    exp = load_experiment(os.path.join(ROOT, "configs", "reference", "joint_passage_team.yaml"))
    return dict(exp.settings.environment.scenario_kwargs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, nargs="+", default=[30, 300])
    parser.add_argument("--steps", type=int, default=100, help="timed steps per scenario")
    args = parser.parse_args()
    torch.set_num_threads(1)
    kwargs = reference_kwargs()
    print(f"joint passage (reference profile kwargs), cpu ms per env.step, torch threads "
          f"{torch.get_num_threads()}, load {os.getloadavg()[0]:.2f}")
    print(f"{'num_envs':>8} {'VMAS':>8} {'ours':>8} {'ours/VMAS':>9}")
    for n in args.num_envs:
        envs = {name: vmas.make_env(cls(), num_envs=n, seed=0, continuous_actions=True,
                                    **kwargs)
                for name, cls in (("vmas", Scenario), ("ours", JointPassageScenario))}
        seconds = dict.fromkeys(envs, 0.0)
        for turn in range(-1, args.steps // 20):  # turn -1: warm-up, not timed
            for name, env in envs.items():
                start = time.process_time()
                for _ in range(20):
                    env.step([torch.rand(n, 2) * 2 - 1 for _ in env.agents])
                if turn >= 0:
                    seconds[name] += time.process_time() - start
        ms = {k: 1000 * v / (args.steps // 20 * 20) for k, v in seconds.items()}
        print(f"{n:8d} {ms['vmas']:8.1f} {ms['ours']:8.1f} {ms['ours'] / ms['vmas']:9.2f}")


if __name__ == "__main__":
    main()
