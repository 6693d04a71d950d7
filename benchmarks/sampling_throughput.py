"""Sampling throughput: raw VMAS, a bare torch loop, the stock RLlib path, our batched path.

Navigation with 4 agents, at num_envs 32 / 128 / 512 / 2048, env-steps per second of:

1. raw VMAS stepping with zero actions (the simulator's own limit);
2. a bare torch loop, no RLlib: VMAS step + each agent's policy MLP (2x256, tanh) + Gaussian
   action sampling (the practical limit of sampling);
3. the stock path: RLlib's MultiAgentEnvRunner over ``num_envs`` VmasMultiAgentEnv copies;
4. the fast path: VmasEnvRunner over one VMAS env holding ``num_envs`` sub-envs.

Both RLlib paths use RLlib's default PPO module per agent (MLP 2x256, tanh) and include
building the episode objects. The bare loop and the fast path are measured ``--repeats``
times in turns (each after a 2-step warm-up); prints the medians, the median of the rounds'
fast/bare ratios with their range, and fast/stock.

    OMP_NUM_THREADS=1 python benchmarks/sampling_throughput.py [--num-envs 32 128 512 2048]
        [--repeats 3] [--clock cpu]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import torch

from rllib_cohet.config import build_ppo_config
from rllib_cohet.envs import VmasBatch, VmasConfig

#: This process's CPU seconds (robust to other jobs on the machine; everything here runs in
#: this process on one torch thread) or wall seconds (``--clock wall``).
CLOCKS = {"cpu": time.process_time, "wall": time.perf_counter}
CLOCK = [CLOCKS["cpu"]]
N_AGENTS = 4
ENV = {"scenario": "navigation", "max_steps": 200}


def raw_vmas(num_envs: int, steps: int) -> float:
    batch = VmasBatch(VmasConfig(**ENV), num_envs)
    env = batch.env
    env.reset()
    zeros = [torch.zeros(num_envs, 2) for _ in range(N_AGENTS)]
    start = CLOCK[0]()
    for _ in range(steps):
        env.step(zeros)
    return num_envs * steps / (CLOCK[0]() - start)


def bare_loop(num_envs: int, steps: int) -> float:
    batch = VmasBatch(VmasConfig(**ENV), num_envs)
    obs_dim = batch.layout.size
    policies = [
        torch.nn.Sequential(
            torch.nn.Linear(obs_dim, 256), torch.nn.Tanh(),
            torch.nn.Linear(256, 256), torch.nn.Tanh(),
            torch.nn.Linear(256, 4),
        )
        for _ in range(N_AGENTS)
    ]
    obs = batch.reset(seed=0)

    def loop(n_steps: int, obs: torch.Tensor) -> torch.Tensor:
        with torch.no_grad():
            for _ in range(n_steps):
                outs = [policies[k](obs[:, k]) for k in range(N_AGENTS)]
                loc, log_std = torch.stack(outs, dim=1).chunk(2, dim=-1)
                a = torch.distributions.Normal(loc, log_std.exp()).sample().clamp(-1, 1)
                obs, _, term, trunc = batch.step(a)
                if bool((term | trunc).any()):
                    obs = batch.reset_done(term | trunc)
        return obs

    obs = loop(2, obs)  # warm-up, as the RLlib paths get
    start = CLOCK[0]()
    loop(steps, obs)
    return num_envs * steps / (CLOCK[0]() - start)


def rllib_path(kind: str, num_envs: int, steps: int) -> float:
    config = build_ppo_config(  # "ippo_mlp": RLlib's default PPO module, as in the bare loop
        ENV["scenario"], "ippo_mlp", **{"max_steps": ENV["max_steps"]}, env_runner=kind,
        num_envs_per_env_runner=num_envs, seed=0,
    )
    runner = config.env_runner_cls(config=config)
    runner.sample(num_timesteps=num_envs * 2, explore=True)  # warm-up (and first reset)
    start = CLOCK[0]()
    runner.sample(num_timesteps=num_envs * steps, explore=True)
    return num_envs * steps / (CLOCK[0]() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--num-envs", type=int, nargs="+", default=[32, 128, 512, 2048])
    parser.add_argument("--steps", type=int, default=100, help="steps per sub-env (fast paths)")
    parser.add_argument("--stock-env-steps", type=int, default=3000,
                        help="total env steps measured on the stock path (it is slow)")
    parser.add_argument("--clock", choices=sorted(CLOCKS), default="cpu")
    parser.add_argument("--repeats", type=int, default=3,
                        help="rounds of bare loop and fast path, in turns (medians printed)")
    args = parser.parse_args()
    CLOCK[0] = CLOCKS[args.clock]
    torch.set_num_threads(1)
    print(f"navigation, {N_AGENTS} agents, torch threads {torch.get_num_threads()}; env-steps "
          f"per {args.clock} second; "
          "load %.2f %.2f %.2f" % os.getloadavg())
    header = f"{'num_envs':>8} {'raw VMAS':>10} {'bare loop':>10} {'stock':>9} {'fast':>9}"
    print(header + f" {'fast/bare':>9} {'fast/stock':>10}")
    for n in args.num_envs:
        raw = raw_vmas(n, args.steps)
        stock = rllib_path("stock", n, max(2, args.stock_env_steps // n))
        bares, fasts = [], []
        for _ in range(args.repeats):  # in turns, so that a slow minute hits both
            bares.append(bare_loop(n, args.steps))
            fasts.append(rllib_path("batched", n, args.steps))
        bare, fast = statistics.median(bares), statistics.median(fasts)
        ratio = statistics.median(f / b for f, b in zip(fasts, bares, strict=True))
        spread = f"{min(f / b for f, b in zip(fasts, bares, strict=True)):.2f}-" \
                 f"{max(f / b for f, b in zip(fasts, bares, strict=True)):.2f}"
        print(f"{n:8d} {raw:10.0f} {bare:10.0f} {stock:9.0f} {fast:9.0f} "
              f"{ratio:9.2f} {fast / stock:10.1f}  (fast/bare per round {spread}) "
              "load %.2f" % os.getloadavg()[0], flush=True)


if __name__ == "__main__":
    main()
