"""How many tensor ops one minibatch update runs, by part: a fixed-cost measure load cannot move.

    OMP_NUM_THREADS=1 python benchmarks/op_census.py [--variants ippo hetgppo] [--epochs 2]
        [--paper] [--top 8]

At BenchMARL's setting (minibatch 400) most of an update's time is a fixed cost per op:
dispatch, autograd's bookkeeping, Python (``minibatch_fixed_cost.py`` measures it in
seconds). Seconds move with the load on this 2-core machine; the number of ops does not.
This script counts every ATen op that reaches the dispatcher during one
``algo.train()`` (a ``TorchDispatchMode``: the kernels that really run, composite ops such
as ``linear`` already split into ``t`` and ``addmm``; views such as ``select`` and ``detach``
count too, they cost a dispatch each), sorted into the parts that
``iteration_breakdown.py`` times:

- ``forward``: ``MultiRLModule.forward_train``;
- ``loss``: ``compute_losses``;
- ``backward``: ``compute_gradients`` (zeroing gradients and autograd's backward, which on
  CPU runs in the calling thread);
- ``optimizer``: ``apply_gradients``;
- ``connectors+GAE``: the learner connector pipeline (once per iteration);
- ``other``: the rest of the update (minibatch iterator, gradient postprocessing,
  metrics).

It prints ops per minibatch update for each part (connectors: per iteration) and the
``--top`` ops of each part. Sampling is not counted (it runs outside the learner). The
counts are exact and repeat run to run for the same code and setting, so two commits'
censuses can be compared on a loaded machine; what an op costs is
``minibatch_fixed_cost.py``'s business.
"""

from __future__ import annotations

import argparse
import collections
import copy
import os
from typing import Any

import ray
import torch
from torch.utils._python_dispatch import TorchDispatchMode

from iteration_breakdown import PAPER, SMALL, navigation_algo

PER_MINIBATCH = ("forward", "loss", "backward", "optimizer", "other")


class OpCensus(TorchDispatchMode):
    """Counts ops by (part, op name); ``part`` is set by :func:`_in_part` wrappers."""

    def __init__(self) -> None:
        super().__init__()
        self.part = "other"
        self.counts: collections.Counter[tuple[str, str]] = collections.Counter()

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        self.counts[(self.part, func.overloadpacket.__name__)] += 1
        return func(*args, **(kwargs or {}))


def _in_part(census: OpCensus, fn: Any, part: str, calls: collections.Counter) -> Any:
    """``fn``, with the census's part set to ``part`` while it runs (restored after)."""

    def wrapped(*args, **kwargs):
        outer, census.part = census.part, part
        calls[part] += 1
        try:
            return fn(*args, **kwargs)
        finally:
            census.part = outer

    return wrapped


class _ConnectorInPart:
    """The learner connector pipeline, called within ``part`` (keeps its attributes)."""

    def __init__(self, inner: Any, census: OpCensus, calls: collections.Counter) -> None:
        self._inner, self._call = inner, _in_part(census, inner, "connectors+GAE", calls)

    def __call__(self, *args, **kwargs):
        return self._call(*args, **kwargs)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._inner, name)


def census_of(variant: str, setting: dict[str, Any]) -> tuple[OpCensus, int]:
    """The census of one ``algo.train()`` after a warm-up, and its minibatch updates."""
    algo = navigation_algo(variant, setting)
    algo.train()  # warm-up: optimizer state, PyG's propagate template
    learner = algo.learner_group._learner
    census, calls = OpCensus(), collections.Counter()
    learner.module.forward_train = _in_part(census, learner.module.forward_train, "forward",
                                            calls)
    for method, part in (("compute_losses", "loss"), ("compute_gradients", "backward"),
                         ("apply_gradients", "optimizer")):
        setattr(learner, method, _in_part(census, getattr(learner, method), part, calls))
    learner._learner_connector = _ConnectorInPart(learner._learner_connector, census, calls)
    update = learner.update

    def counted_update(*args, **kwargs):
        with census:
            return update(*args, **kwargs)

    learner.update = counted_update
    algo.train()
    algo.stop()
    return census, calls["backward"]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variants", nargs="+", default=["ippo", "hetgppo"])
    parser.add_argument("--epochs", type=int, default=2,
                        help="epochs of the counted update (each minibatch runs the same ops; "
                             "default 2: quick, and one minibatch spans two epochs)")
    parser.add_argument("--paper", action="store_true", help="the paper-scale setting")
    parser.add_argument("--top", type=int, default=8, help="ops listed per part")
    args = parser.parse_args()
    torch.set_num_threads(1)
    setting = copy.deepcopy(PAPER if args.paper else SMALL)
    setting["variant"] = None
    setting["training"]["num_epochs"] = args.epochs
    ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False)
    t = setting["training"]
    print(f"navigation, {setting['n_agents']} agents, {setting['num_envs']} envs, "
          f"{t['train_batch_size_per_learner']} env steps/iter, minibatch {t['minibatch_size']}, "
          f"{args.epochs} epochs; ATen ops per minibatch update (connectors: per iteration)")
    results = {}
    for variant in args.variants:
        census, minibatches = census_of(variant, setting)
        by_part: collections.Counter[str] = collections.Counter()
        for (part, _), c in census.counts.items():
            by_part[part] += c
        results[variant] = (census, minibatches, by_part)
    parts = (*PER_MINIBATCH, "connectors+GAE")
    print(f"{'variant':>10} {'updates':>8} " + " ".join(f"{p[:10]:>10}" for p in parts)
          + f" {'update':>10}")
    for variant, (_, mb, by_part) in results.items():
        per = [by_part[p] / mb if p in PER_MINIBATCH else by_part[p] for p in parts]
        total = sum(by_part[p] for p in PER_MINIBATCH) / mb
        print(f"{variant:>10} {mb:>8} " + " ".join(f"{x:>10.1f}" for x in per)
              + f" {total:>10.1f}")
    for variant, (census, mb, _) in results.items():
        print(f"\n{variant}: the {args.top} most frequent ops per part, per minibatch update")
        for part in PER_MINIBATCH:
            ops = sorted(((c, op) for (p, op), c in census.counts.items() if p == part),
                         reverse=True)[: args.top]
            print(f"{part:>10}: " + ", ".join(f"{op} {c / mb:.1f}" for c, op in ops))
    print(f"\nload {os.getloadavg()[0]:.2f}")


if __name__ == "__main__":
    main()
