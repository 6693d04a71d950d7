"""Training time until a per-agent return is reached: this project beside BenchMARL 1.5.2.

    OMP_NUM_THREADS=1 python benchmarks/time_to_return.py [--target 0.4] [--seeds 0 1 2]
        [--setups benchmarl_ippo benchmarl_gnn hetgppo ippo homgppo ippo_shared]
        [--max-iterations 30]

BenchMARL's navigation task with its own settings on both sides (3 agents, 100-step
episodes, ``shared_rew`` false, lidar range 0.35, agent radius 0.1, no heterogeneity; lr 5e-5,
6000 frames per iteration on 60 envs, minibatch 400, 45 epochs; one torch thread). Setups:

- ``benchmarl_ippo``: BenchMARL IPPO with its default MLP (one network shared by the agents);
- ``benchmarl_gnn``: BenchMARL IPPO with the GNN actor of ``peer_benchmarl.py``;
- ``hetgppo``, ``ippo``: ours (one RLModule per agent; ``ippo`` is HetGPPO's network without
  messages);
- ``homgppo``, ``ippo_shared``: the same two with ``policy.sharing: all`` (one network for
  every agent, as BenchMARL's IPPO shares one; ``homgppo`` is the HetGPPO paper's HomGPPO).

Each (setup, seed) trains up to ``--max-iterations`` iterations, one run at a time. The time
to the target is the sum of the iterations' wall seconds up to and including the first whose
mean per-agent episode return (BenchMARL: ``collection/agents/reward/episode_reward_mean``;
ours: ``env_runners/agent_mean_episode_return_mean``) reaches ``--target``; set-up time is not
counted. BenchMARL cannot stop at a return, so its runs always take ``--max-iterations``.
Prints one line per run (iterations and seconds to the target, or ``not reached``) and the
median per setup, with the ratios against ``benchmarl_ippo``. Compare only figures from one
invocation (the load is printed before each run).

The BenchMARL side needs the virtual environment that ``peer_benchmarl.py`` creates.
"""

from __future__ import annotations

import argparse
import math
import statistics
import subprocess
import tempfile
import time
from pathlib import Path

import ray
import torch
from peer_benchmarl import COMMON, DEFAULT_VENV, PAIRS, _column, _peer_env, ensure_venv
from training_iteration import load

from rllib_cohet.config import build_ppo_config

#: BenchMARL's navigation task defaults (its task config), as VMAS scenario kwargs for ours.
TASK = {"n_agents": 3, "shared_rew": False, "lidar_range": 0.35, "agent_radius": 0.1,
        "collisions": True, "agents_with_same_goal": 1, "observe_all_goals": False,
        "split_goals": False}
SETUPS = {"benchmarl_ippo": PAIRS["ippo"][0], "benchmarl_gnn": PAIRS["gnn"][0],
          "hetgppo": ("hetgppo", "none"), "ippo": ("ippo", "none"),
          "homgppo": ("hetgppo", "all"), "ippo_shared": ("ippo", "all")}


def first_reaching(returns: list[float], seconds: list[float], target: float) -> tuple:
    """(iterations, seconds) up to the first return >= ``target``; (None, None) if none."""
    total = 0.0
    for i, (ret, sec) in enumerate(zip(returns, seconds, strict=True), start=1):
        total += sec
        if ret == ret and ret >= target:
            return i, total
    return None, None


def run_benchmarl(python: Path, model: tuple[str, ...], seed: int, iterations: int,
                  folder: Path) -> tuple[list[float], list[float]]:
    """(per-agent return, wall seconds) of each of BenchMARL's iterations."""
    folder.mkdir(parents=True, exist_ok=True)
    cmd = [python, "-m", "benchmarl.run", *COMMON, *model, f"seed={seed}",
           f"experiment.max_n_iters={iterations}", f"experiment.save_folder={folder}",
           f"hydra.run.dir={folder / 'hydra'}"]
    done = subprocess.run(cmd, env=_peer_env(), cwd=folder, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"BenchMARL failed ({done.returncode}):\n{done.stderr[-3000:]}")
    (scalars,) = folder.glob("*/*/scalars")
    return (_column(scalars / "collection_agents_reward_episode_reward_mean.csv"),
            _column(scalars / "timers_iteration_time.csv"))


def run_ours(setup: tuple[str, str], seed: int, iterations: int, target: float
             ) -> tuple[list, list]:
    """(per-agent return, wall seconds) of each iteration of ``(variant, policy.sharing)``,
    stopping at ``target``."""
    variant, sharing = setup
    algo = build_ppo_config(
        "navigation", variant, sharing=sharing, scenario_kwargs=TASK, max_steps=100,
        heterogeneity="none",
        num_envs_per_env_runner=60, train_batch_size_per_learner=6000, minibatch_size=400,
        num_epochs=45, lr=5e-5, seed=seed,
    ).build_algo()
    returns, seconds = [], []
    for _ in range(iterations):
        start = time.perf_counter()
        result = algo.train()
        seconds.append(time.perf_counter() - start)
        returns.append(result["env_runners"].get("agent_mean_episode_return_mean", math.nan))
        if returns[-1] == returns[-1] and returns[-1] >= target:
            break
    algo.stop()
    return returns, seconds


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--target", type=float, default=0.4)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--setups", nargs="+", choices=sorted(SETUPS), default=list(SETUPS))
    parser.add_argument("--max-iterations", type=int, default=30)
    parser.add_argument("--venv", type=Path, default=DEFAULT_VENV)
    args = parser.parse_args()
    torch.set_num_threads(1)
    python = ensure_venv(args.venv) if any(s.startswith("benchmarl") for s in args.setups) else None
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False)
    print(f"navigation, BenchMARL's task settings; target per-agent return {args.target}; "
          f"at most {args.max_iterations} iterations of 6000 frames; wall seconds")
    times: dict[str, list[float]] = {s: [] for s in args.setups}
    with tempfile.TemporaryDirectory(prefix="benchmarl-") as tmp:
        for seed in args.seeds:
            for setup in args.setups:
                before = load()
                if setup.startswith("benchmarl"):
                    returns, seconds = run_benchmarl(python, SETUPS[setup], seed,
                                                     args.max_iterations,
                                                     Path(tmp) / f"{setup}_{seed}")
                else:
                    returns, seconds = run_ours(SETUPS[setup], seed, args.max_iterations,
                                                args.target)
                n, sec = first_reaching(returns, seconds, args.target)
                best = max((r for r in returns if r == r), default=math.nan)
                times[setup].append(math.inf if sec is None else sec)
                what = (f"{n:3d} iterations {sec:7.1f} s" if sec is not None
                        else f"not reached in {len(returns)} iterations (best {best:.3f})")
                print(f"{setup:>15} seed {seed}: {what}  ({before})", flush=True)
    ray.shutdown()
    base = statistics.median(times.get("benchmarl_ippo", [math.nan]))
    print(f"\n{'setup':>15} {'median s':>9} {'/ benchmarl_ippo':>16}")
    for setup, values in times.items():
        med = statistics.median(values)
        print(f"{setup:>15} {med:9.1f} {med / base:16.2f}")
    print(load())


if __name__ == "__main__":
    main()
