"""The arithmetic floor of a training iteration: its matmul FLOPs over this core's matmul rate.

    OMP_NUM_THREADS=1 python benchmarks/arithmetic_floor.py [--settings small paper]
        [--variants hetgppo ippo cohet_team]

Per setting (``small``: BenchMARL's navigation setting, 3 agents, 6000 env steps, minibatch
400, 45 epochs; ``paper``: 4 agents, 60000 env steps, minibatch 4096, 40 epochs; both from
``benchmarks/iteration_breakdown.py``) and variant:

1. one ``algo.train()`` under torch's ``FlopCounterMode``, which counts the FLOPs of the
   matmul-like ops (mm, addmm, bmm, baddbmm, their backward) of the whole iteration:
   sampling's forward passes and the learner's forward, backward and dynamics models.
   Elementwise ops (activations, Adam, VMAS's physics) are not counted: the floor is a lower
   bound;
2. one iteration timed without the counter (this process's CPU seconds);
3. two rates measured here: the peak (a 1024 x 1024 x 1024 fp32 matmul) and the rate at
   the learner's own shape, one StackedMLP layer over the agents (``baddbmm`` of
   [agents, minibatch, 128] x [agents, 128, 128]);

and prints the floors FLOPs / rate beside the measured iteration. An iteration cannot be
faster than the floor at the peak rate without computing less, and it is unlikely to be
faster than the floor at its own shapes' rate.
"""

from __future__ import annotations

import argparse
import os
import time

import ray
import torch
from iteration_breakdown import PAPER, SMALL, navigation_algo
from torch.utils.flop_counter import FlopCounterMode


SETTINGS = {"small": SMALL, "paper": PAPER}


def matmul_rate(agents: int, rows: int, width: int = 128, seconds: float = 1.0) -> float:
    """FLOP per CPU second of ``baddbmm`` on [agents, rows, width] x [agents, width, width]."""
    a = torch.randn(agents, rows, width)
    w = torch.randn(agents, width, width)
    bias = torch.randn(agents, 1, width)
    flops = 2 * agents * rows * width * width
    torch.baddbmm(bias, a, w)  # warm-up
    calls, start = 0, time.process_time()
    while time.process_time() - start < seconds:
        torch.baddbmm(bias, a, w)
        calls += 1
    return flops * calls / (time.process_time() - start)


def measure(setting: dict, variant: str) -> tuple[float, float]:
    """(FLOPs counted in one iteration, CPU seconds of the next iteration)."""
    algo = navigation_algo(variant, setting)
    algo.train()  # warm-up
    with FlopCounterMode(display=False) as counter:
        algo.train()
    start = time.process_time()
    algo.train()
    seconds = time.process_time() - start
    algo.stop()
    return float(counter.get_total_flops()), seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--settings", nargs="+", choices=sorted(SETTINGS),
                        default=["small", "paper"])
    parser.add_argument("--variants", nargs="+", default=["hetgppo", "ippo", "cohet_team"])
    args = parser.parse_args()
    torch.set_num_threads(1)
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    peak = matmul_rate(1, 1024, 1024)
    print(f"torch threads {torch.get_num_threads()}; peak fp32 matmul {peak / 1e9:.1f} "
          f"GFLOP/s (1024^3); load {os.getloadavg()[0]:.2f}", flush=True)
    print(f"{'setting':>8} {'variant':>11} {'GFLOP':>8} {'shape GFLOP/s':>14} "
          f"{'measured s':>10} {'floor@peak':>10} {'floor@shape':>11} {'measured/floor@shape':>20}")
    for name in args.settings:
        setting = SETTINGS[name]
        rate = matmul_rate(setting["n_agents"], setting["training"]["minibatch_size"])
        for variant in args.variants:
            flops, seconds = measure(setting, variant)
            print(f"{name:>8} {variant:>11} {flops / 1e9:8.1f} {rate / 1e9:14.1f} "
                  f"{seconds:10.2f} {flops / peak:10.2f} {flops / rate:11.2f} "
                  f"{seconds / (flops / rate):20.2f}", flush=True)
    print(f"load {os.getloadavg()[0]:.2f} at the end")
    ray.shutdown()


if __name__ == "__main__":
    main()
