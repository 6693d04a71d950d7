"""What a process of ours sets once: glibc's malloc keeps freed memory, torch one thread.

Importing :mod:`rllib_cohet` changes nothing in the importing process. The two settings are
made where a process is ours: the ``rllib`` command's entry (:func:`rllib_cohet.cli.main`),
the beta-search script's, and, in every Ray worker, where our EnvRunners, envs and Learners
are set up (:class:`~rllib_cohet.envs.vmas_env_runner.VmasEnvRunner`,
:class:`~rllib_cohet.envs.vmas_multi_agent_env.VmasMultiAgentEnv`,
:class:`~rllib_cohet.learners.fast_torch_learner.FastPPOTorchLearner`, the base of every
learner here). A driver that builds an algorithm sets them through its local EnvRunner and
Learner.
"""

from __future__ import annotations

from rllib_cohet.allocator import keep_freed_memory
from rllib_cohet.threads import pin_torch_threads


def setup_process() -> None:
    """:func:`~rllib_cohet.allocator.keep_freed_memory` and
    :func:`~rllib_cohet.threads.pin_torch_threads` (both idempotent; each has its opt-out:
    ``RLLIB_COHET_MALLOC=default``, ``OMP_NUM_THREADS``)."""
    keep_freed_memory()
    pin_torch_threads()
