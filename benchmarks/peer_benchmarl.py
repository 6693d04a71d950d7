"""This project's training iteration beside BenchMARL 1.5.2's, measured in the same invocation.

BenchMARL (TorchRL) is the peer library for MARL on VMAS. Its pinned dependencies clash with
ours, so it lives in its own virtual environment outside the repository (``--venv``), created
on first use in this order: torch 2.13.0 (first, so nothing pulls another build), then
torchrl < 0.12, tqdm, hydra-core, av < 14, vmas 1.5.2 and torch-geometric, then benchmarl
1.5.2 with ``--no-deps`` (its own requirements would pull torchvision and another torch).

Setting (BenchMARL's navigation defaults, which ``training_iteration.py`` copies): 3 agents,
100-step episodes, 60 vectorised envs, 6000 frames per iteration, minibatch 400, 45 epochs,
one torch thread everywhere. Pairs, each BenchMARL run followed right away by ours:

- ``ippo``: BenchMARL IPPO, MLP 2x256 actor and critic (its default model; one network
  shared by the agents, BenchMARL's default) beside our ``ippo`` (the HetGPPO network with
  communication off, one RLModule per agent);
- ``mlp``: the same BenchMARL run beside our ``ippo_mlp`` (RLlib's default MLP module per
  agent);
- ``gnn``: BenchMARL IPPO with a GNN actor (GraphConv over the full agent graph, then an MLP
  2x256; 256 features in between) beside our ``hetgppo``.

BenchMARL runs ``1 + iterations`` iterations (the first is a warm-up) with evaluation,
rendering and checkpoints off; its per-iteration timers (``timers/collection_time``,
``timers/training_time``, ``timers/iteration_time``) are read from its CSV logger's output.
Prints the medians (wall seconds), the ratios ours / BenchMARL and the load average before
each run (other processes on the machine skew both sides; compare only figures from one
invocation). ``CPU`` is the iteration in CPU seconds, less skewed by other jobs: ours is this
process's CPU time per iteration; BenchMARL's is its iteration's wall time times the share of
a core its whole run got (its CPU seconds over its wall seconds), an approximation.

    OMP_NUM_THREADS=1 python benchmarks/peer_benchmarl.py [--iterations 3] [--short]
        [--pairs ippo mlp gnn] [--venv DIR]
"""

from __future__ import annotations

import argparse
import csv
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import ray
from training_iteration import load, time_ours

DEFAULT_VENV = Path.home() / ".cache" / "rllib-cohet" / "benchmarl-venv"
#: pip install steps, in order (see the module docstring for why).
INSTALL_STEPS: tuple[tuple[str, ...], ...] = (
    ("torch==2.13.0",),
    ("torchrl<0.12", "tqdm", "hydra-core", "av<14", "vmas==1.5.2", "torch-geometric"),
    ("--no-deps", "benchmarl==1.5.2"),
)
#: Hydra overrides shared by every BenchMARL run.
COMMON = (
    "algorithm=ippo", "task=vmas/navigation", "task.n_agents=3", "task.max_steps=100",
    "experiment.on_policy_collected_frames_per_batch=6000",
    "experiment.on_policy_n_envs_per_worker=60", "experiment.on_policy_minibatch_size=400",
    "experiment.on_policy_n_minibatch_iters=45", "experiment.sampling_device=cpu",
    "experiment.train_device=cpu", "experiment.evaluation=False", "experiment.render=False",
    "experiment.loggers=[csv]", "experiment.create_json=False",
    "experiment.checkpoint_interval=0", "experiment.checkpoint_at_end=False",
)
#: pair -> (BenchMARL model overrides, our variant).
PAIRS: dict[str, tuple[tuple[str, ...], str]] = {
    "ippo": (("model=layers/mlp",), "ippo"),
    "mlp": (("model=layers/mlp",), "ippo_mlp"),
    "gnn": (("model=sequence", "model/layers@model.layers.l1=gnn",
             "model/layers@model.layers.l2=mlp", "model.intermediate_sizes=[256]"), "hetgppo"),
}
TIMERS = {"iter": "timers_iteration_time.csv", "sample": "timers_collection_time.csv",
          "learn": "timers_training_time.csv"}


def _peer_env() -> dict[str, str]:
    """This environment for BenchMARL's processes: one thread, its venv's packages only."""
    env = {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}
    env.pop("PYTHONPATH", None)
    return env


def ensure_venv(venv: Path) -> Path:
    """``venv``'s python with BenchMARL 1.5.2 importable, creating the venv if needed."""
    python = venv / "bin" / "python"
    probe = "import benchmarl, torchrl, vmas; assert benchmarl.__version__ == '1.5.2'"
    if python.exists():
        for _ in range(2):  # twice: a busy machine can kill one import (memory)
            found = subprocess.run([python, "-c", probe], env=_peer_env(), capture_output=True,
                                   text=True)
            if found.returncode == 0:
                return python
        why = (found.stderr.strip().splitlines() or ["?"])[-1]
        print(f"{venv} has no working BenchMARL 1.5.2 ({why}); reinstalling", flush=True)
    print(f"installing BenchMARL 1.5.2 into {venv} (minutes)", flush=True)
    subprocess.run([sys.executable, "-m", "venv", "--clear", venv], check=True)
    for step in INSTALL_STEPS:
        subprocess.run([python, "-m", "pip", "install", "-q", *step], check=True)
    subprocess.run([python, "-c", probe], check=True)
    return python


def _column(path: Path) -> list[float]:
    with path.open() as f:
        return [float(row[1]) for row in csv.reader(f) if row]


def time_benchmarl(python: Path, model: tuple[str, ...], iterations: int, folder: Path) -> dict:
    """Median seconds of BenchMARL's timers over ``iterations`` iterations after a warm-up."""
    folder.mkdir(parents=True, exist_ok=True)
    env = _peer_env()
    cmd = [python, "-m", "benchmarl.run", *COMMON, *model,
           f"experiment.max_n_iters={iterations + 1}", f"experiment.save_folder={folder}",
           f"hydra.run.dir={folder / 'hydra'}"]
    cpu0, wall0 = _children_cpu(), time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=folder, capture_output=True, text=True)
    share = (_children_cpu() - cpu0) / (time.perf_counter() - wall0)
    if done.returncode != 0:
        raise RuntimeError(f"BenchMARL failed ({done.returncode}):\n{done.stderr[-3000:]}")
    (scalars,) = folder.glob("*/*/scalars")
    out = {key: statistics.median(_column(scalars / name)[1:]) for key, name in TIMERS.items()}
    out["cpu"] = out["iter"] * share  # its iteration in CPU seconds, approximately
    return out


def _children_cpu() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=3, help="timed, after one warm-up")
    parser.add_argument("--short", action="store_true", help="one timed iteration")
    parser.add_argument("--pairs", nargs="+", choices=sorted(PAIRS),
                        default=["ippo", "mlp", "gnn"])
    parser.add_argument("--venv", type=Path, default=DEFAULT_VENV,
                        help="BenchMARL's virtual environment (created if missing)")
    args = parser.parse_args()
    iterations = 1 if args.short else args.iterations
    python = ensure_venv(args.venv)
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    print(f"navigation, 3 agents, 60 envs, 6000 frames/iter, minibatch 400, 45 epochs; median "
          f"of {iterations} iteration(s) after a warm-up; seconds")
    print(f"{'pair':>5} {'side':>16} {'iter':>6} {'sample':>7} {'learn':>6} {'CPU':>6}  "
          "load before")
    rows, peers = [], {}
    with tempfile.TemporaryDirectory(prefix="benchmarl-") as tmp:
        for pair in args.pairs:
            model, variant = PAIRS[pair]
            before = load()
            if model not in peers:  # one BenchMARL run per model
                peers[model] = time_benchmarl(python, model, iterations, Path(tmp) / pair)
            peer = peers[model]
            print(f"{pair:>5} {'BenchMARL':>16} {peer['iter']:6.1f} {peer['sample']:7.1f} "
                  f"{peer['learn']:6.1f} {peer['cpu']:6.1f}  {before}", flush=True)
            before = load()
            ours = time_ours(variant, iterations)
            print(f"{pair:>5} {'ours ' + variant:>16} {ours['iter']:6.1f} {ours['sample']:7.1f} "
                  f"{ours['learn']:6.1f} {ours['cpu']:6.1f}  {before}", flush=True)
            rows.append((pair, variant, ours, peer))
    ray.shutdown()
    print(f"\n{'pair':>5} {'ours':>8} {'iter ratio':>10} {'learn ratio':>11} {'CPU ratio':>9}"
          "  (ours / BenchMARL)")
    for pair, variant, ours, peer in rows:
        print(f"{pair:>5} {variant:>8} {ours['iter'] / peer['iter']:10.2f} "
              f"{ours['learn'] / peer['learn']:11.2f} {ours['cpu'] / peer['cpu']:9.2f}")
    print(load())


if __name__ == "__main__":
    main()
