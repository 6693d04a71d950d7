"""One torch thread per process.

On the 2-core machines this project targets, torch's default intra-op thread pool made a PPO
iteration about 10x slower through oversubscription (driver, learner and EnvRunners each
spawning one thread per core). Every process of ours calls :func:`pin_torch_threads`
through :func:`rllib_cohet.process_setup.setup_process` (the CLI, every EnvRunner, env and
Learner we build); importing :mod:`rllib_cohet` does not.
"""

from __future__ import annotations

import os


def pin_torch_threads(num_threads: int = 1) -> None:
    """Pins torch (and OpenMP/MKL in child processes) to ``num_threads`` threads.

    ``OMP_NUM_THREADS`` is only set when the user has not set it, so a benchmark can still
    ask for more threads from the environment.
    """
    os.environ.setdefault("OMP_NUM_THREADS", str(num_threads))
    os.environ.setdefault("MKL_NUM_THREADS", str(num_threads))
    import torch

    wanted = int(os.environ["OMP_NUM_THREADS"])
    if torch.get_num_threads() != wanted:
        torch.set_num_threads(wanted)
