"""The fixed cost of a minibatch update: the same update on 8-row minibatches, side by side.

    OMP_NUM_THREADS=1 python benchmarks/minibatch_fixed_cost.py [--variants hetgppo ippo]
        [--iterations 3] [--clock cpu]

At BenchMARL's navigation setting (3 agents, 6000 env steps, minibatch 400, 45 epochs: 675
minibatch updates; ``iteration_breakdown.SMALL``) every minibatch runs the same sequence of
ops (HetGPPO's joint forward, PPO's loss, the backward pass, the optimizer step, RLlib's
bookkeeping) whatever its row count. Run on 8-row minibatches (one epoch over the same 6000
steps: 750 updates), that sequence costs almost nothing in arithmetic (1/50 of the rows), so
its seconds per minibatch are the update's fixed cost: dispatch and autograd per op, Python,
RLlib. This script measures both settings in one process, one after the other, with
``iteration_breakdown``'s timers (median of ``--iterations`` after a warm-up each), and prints
per part the seconds per minibatch at 400 and at 8 rows, and what the 675 updates of the
reference setting cost at the fixed rate: the floor of that part for this op sequence,
however fast the arithmetic. Sampling and the learner connectors run once per iteration and
are printed per iteration.
"""

from __future__ import annotations

import argparse
import copy
import os

import ray
import torch

import iteration_breakdown
from iteration_breakdown import CLOCKS, PARTS, SMALL, measure

PER_MINIBATCH = ("forward", "loss", "backward", "optimizer", "other")


def minibatches(setting: dict) -> int:
    t = setting["training"]
    return -(-t["train_batch_size_per_learner"] // t["minibatch_size"]) * t["num_epochs"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", nargs="+", default=["hetgppo", "ippo"])
    parser.add_argument("--iterations", type=int, default=3, help="timed, after one warm-up")
    parser.add_argument("--rows", type=int, default=8, help="rows of the fixed-cost minibatch")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu")
    args = parser.parse_args()
    iteration_breakdown.clock = CLOCKS[args.clock]
    torch.set_num_threads(1)
    fixed = copy.deepcopy(SMALL)
    fixed["training"].update(minibatch_size=args.rows, num_epochs=1)
    n_ref, n_fixed = minibatches(SMALL), minibatches(fixed)
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    t = SMALL["training"]
    print(f"navigation, {SMALL['n_agents']} agents, {SMALL['num_envs']} envs, "
          f"{t['train_batch_size_per_learner']} env steps/iter; {args.clock} seconds; "
          f"reference: minibatch {t['minibatch_size']} x {t['num_epochs']} epochs = {n_ref} "
          f"updates; fixed cost: minibatch {args.rows} x 1 epoch = {n_fixed} updates; "
          f"load {os.getloadavg()[0]:.2f}", flush=True)
    for variant in args.variants:
        ref = measure(variant, args.iterations, SMALL)
        low = measure(variant, args.iterations, fixed)
        print(f"\n{variant}: ms per minibatch update (per iteration for sampling and "
              "connectors), and the reference's updates at the fixed rate (s)")
        print(f"{'part':>16} {'at ' + str(t['minibatch_size']):>9} {'at ' + str(args.rows):>9}"
              f" {'fixed share':>12} {'floor s':>9} {'measured s':>11}")
        floor_total = 0.0
        for part in PARTS:
            if part in PER_MINIBATCH:
                a, b = 1e3 * ref[part] / n_ref, 1e3 * low[part] / n_fixed
                floor = b * n_ref / 1e3
                print(f"{part:>16} {a:>9.2f} {b:>9.2f} {b / a if a else 0:>12.2f} "
                      f"{floor:>9.2f} {ref[part]:>11.2f}")
            else:  # once per iteration: the same work in both settings
                floor = min(ref[part], low[part])
                print(f"{part:>16} {'-':>9} {'-':>9} {'-':>12} {floor:>9.2f} "
                      f"{ref[part]:>11.2f}")
            floor_total += floor
        print(f"{'iteration':>16} {'':>9} {'':>9} {floor_total / ref['iteration']:>12.2f} "
              f"{floor_total:>9.2f} {ref['iteration']:>11.2f}")
    print(f"load {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
