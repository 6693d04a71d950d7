"""A short GPU check (under 5 minutes): VMAS and the Learner on CUDA, a few iterations.

    OMP_NUM_THREADS=1 python benchmarks/gpu_check.py [--variant hetgppo] [--num-envs 4096]

Samples with VMAS on the GPU (``device="cuda"``, the EnvRunner's module stays on the
CPU unless ``--module-on-gpu``), trains on the GPU (``num_gpus_per_learner=1``), and prints
per iteration the env steps/s of sampling and the seconds of the learner update. Exits with a
clear message where no CUDA device is visible.
"""

from __future__ import annotations

import argparse
import sys
import time

import ray
import torch

from rllib_cohet.config import build_ppo_config


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", default="hetgppo")
    parser.add_argument("--scenario", default="navigation")
    parser.add_argument("--num-envs", type=int, default=4096)
    parser.add_argument("--iterations", type=int, default=4)
    parser.add_argument("--module-on-gpu", action="store_true")
    args = parser.parse_args()
    if not torch.cuda.is_available():
        sys.exit("gpu_check: no CUDA device visible (torch.cuda.is_available() is False).")
    print(f"device: {torch.cuda.get_device_name(0)}")
    ray.init(num_cpus=4, num_gpus=1, include_dashboard=False, log_to_driver=False)
    config = build_ppo_config(
        args.scenario, args.variant, num_envs_per_env_runner=args.num_envs,
        device="cuda", num_gpus_per_learner=1,
        **{"train_batch_size_per_learner": args.num_envs * 100,
                  "minibatch_size": 8192, "num_epochs": 5},
        seed=0,
    )
    if args.module_on_gpu:
        config.env_runners(num_gpus_per_env_runner=1)
    algo = config.build_algo()
    for i in range(1, args.iterations + 1):
        start = time.perf_counter()
        result = algo.train()
        timers = result["timers"]
        steps = result["env_runners"]["num_env_steps_sampled"]
        print(f"iter {i}: {time.perf_counter() - start:6.1f}s  sampling "
              f"{steps / timers['env_runner_sampling_timer']:9.0f} env-steps/s  "
              f"learner update {timers['learner_update_timer']:6.1f}s", flush=True)
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
