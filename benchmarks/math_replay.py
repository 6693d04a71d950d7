"""A learner update's math alone: its matmuls and activations replayed at the shapes it ran.

    OMP_NUM_THREADS=1 python benchmarks/math_replay.py [--paper] [--variant cohet_team]

:mod:`arithmetic_floor` counts matmul FLOPs and divides by a matmul rate; that floor leaves out
the elementwise work that the networks cannot skip (tanh and its backward on every hidden
unit, the bias broadcast inside ``baddbmm``): at the paper's scale tanh and its backward
alone cost about a fifth of the matmuls. This script measures that floor directly:

1. one warm-up ``algo.train()``; then the next iteration's ``Learner.update`` (the learner
   connector with GAE, every minibatch's forward, loss, backward and optimizer step) is timed
   (this process's CPU seconds, no profiler);
2. in the update of the iteration after, a dispatch mode (:class:`MathCalls`) counts every
   call of the math ops (``mm``, ``addmm``, ``bmm``, ``baddbmm``, ``tanh``,
   ``tanh_backward``, ``relu``/``clamp_min``, ``threshold_backward``) with its shapes;
3. each (op, shapes) is replayed on fresh random contiguous tensors as many times as the
   update called it, and timed.

It prints the replayed ops (the costliest first), their total (the math floor: what the
update costs if everything else took no time) and the update's time, with the ratio. The
floor is optimistic: the replay reuses the same tensors (warm caches) and contiguous layouts,
and it leaves out the rest of the math too (bias-gradient sums, log-probabilities, Adam).

Settings are :mod:`iteration_breakdown`'s (default: BenchMARL's, 3 agents, 6000 env steps,
minibatch 400, 45 epochs; ``--paper``: 4 agents, 60000 env steps, minibatch 4096, 40 epochs).
"""

from __future__ import annotations

import argparse
import collections
import os
import time
from collections.abc import Callable

import ray
import torch
from iteration_breakdown import PAPER, SMALL, navigation_algo
from torch.utils._python_dispatch import TorchDispatchMode


#: aten op -> a call of it on tensors of the recorded shapes (``None``: not a tensor).
REPLAY: dict[str, Callable[..., torch.Tensor]] = {
    "aten::mm": lambda a, b: torch.mm(a, b),
    "aten::addmm": lambda c, a, b, *_: torch.addmm(c, a, b),
    "aten::bmm": lambda a, b: torch.bmm(a, b),
    "aten::baddbmm": lambda c, a, b, *_: torch.baddbmm(c, a, b),
    "aten::tanh": lambda x: torch.tanh(x),
    "aten::tanh_backward": lambda g, y: torch.ops.aten.tanh_backward(g, y),
    "aten::relu": lambda x: torch.relu(x),
    "aten::clamp_min": lambda x, *_: torch.clamp_min(x, 0.0),
    "aten::threshold_backward": lambda g, x, *_: torch.ops.aten.threshold_backward(g, x, 0.0),
}


class MathCalls(TorchDispatchMode):
    """Counts the calls of the :data:`REPLAY` ops by input shapes (forward and backward).

    A dispatch mode, like torch's ``FlopCounterMode``: it sees every aten op, the autograd
    engine's included, and keeps only a counter (torch's profiler keeps every event, many GB
    for one paper-scale update).
    """

    def __init__(self) -> None:
        super().__init__()
        self.calls: collections.Counter = collections.Counter()

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        name = f"aten::{func.overloadpacket.__name__}"
        if name in REPLAY:
            shapes = tuple(tuple(a.shape) if isinstance(a, torch.Tensor) else None
                           for a in args)
            self.calls[name, shapes] += 1
        return func(*args, **(kwargs or {}))


def counted_update(algo) -> tuple[float, collections.Counter]:
    """(CPU seconds of one ``Learner.update``, math-op calls of the next one by shapes)."""
    learner = algo.learner_group._learner
    update = learner.update
    seconds: list[float] = []
    counter = MathCalls()

    def timed(*args, **kwargs):
        start = time.process_time()
        try:
            return update(*args, **kwargs)
        finally:
            seconds.append(time.process_time() - start)

    def counted(*args, **kwargs):
        with counter:
            return update(*args, **kwargs)

    learner.update = timed
    algo.train()
    learner.update = counted
    algo.train()
    learner.update = update
    return seconds[0], counter.calls


def replay(name: str, shapes: tuple[tuple[int, ...], ...], count: int) -> float:
    """CPU seconds of ``count`` calls of ``name`` on random tensors of ``shapes``."""
    args = [1.0 if s is None else torch.randn(s) for s in shapes]
    if name == "aten::tanh_backward":  # y = tanh(.) lies in (-1, 1)
        args[1] = torch.tanh(args[1])
    REPLAY[name](*args)  # warm-up (allocator, kernels)
    start = time.process_time()
    for _ in range(count):
        REPLAY[name](*args)
    return time.process_time() - start


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--paper", action="store_true", help="the paper-scale iteration")
    parser.add_argument("--variant", default=None, help="default: hetgppo (--paper: cohet_team)")
    parser.add_argument("--top", type=int, default=12, help="replayed (op, shapes) to list")
    args = parser.parse_args()
    torch.set_num_threads(1)
    setting = PAPER if args.paper else SMALL
    variant = args.variant or setting["variant"] or "hetgppo"
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    load = os.getloadavg()[0]
    algo = navigation_algo(variant, setting)
    algo.train()  # warm-up
    update_s, calls = counted_update(algo)
    algo.stop()
    ray.shutdown()
    rows = sorted(((replay(name, shapes, n), name, shapes, n)
                   for (name, shapes), n in calls.items()), key=lambda r: -r[0])
    math_s = sum(r[0] for r in rows)
    training = setting["training"]
    print(f"navigation, {variant}, {setting['n_agents']} agents, "
          f"{training['train_batch_size_per_learner']} env steps/iter, minibatch "
          f"{training['minibatch_size']}, {training['num_epochs']} epochs; cpu seconds, "
          f"torch threads {torch.get_num_threads()}")
    print(f"{'replayed s':>10} {'calls':>6}  op and input shapes")
    for seconds, name, shapes, n in rows[:args.top]:
        print(f"{seconds:10.3f} {n:6d}  {name} {[s and list(s) for s in shapes]}")
    by_op = collections.Counter()
    for seconds, name, _, _ in rows:
        by_op[name] += seconds
    print("per op: " + ", ".join(f"{k.removeprefix('aten::')} {v:.2f}"
                                 for k, v in by_op.most_common()))
    print(f"learner update {update_s:.2f} s; its math replayed {math_s:.2f} s "
          f"(matmuls {sum(v for k, v in by_op.items() if 'mm' in k):.2f}); "
          f"update / math {update_s / math_s:.2f}; everything else "
          f"{update_s - math_s:.2f} s ({(update_s - math_s) / update_s:.0%})")
    print(f"load {load:.2f} at the start, {os.getloadavg()[0]:.2f} at the end")


if __name__ == "__main__":
    main()
