"""RLlib private attributes, each behind one small function.

RLlib has no public accessor for these; each function was checked against RLlib 2.61
(the version ``pyproject.toml`` pins), and ``tests/test_rllib_compat.py`` fails loudly if
an RLlib upgrade renames or removes one.

What stays in its class, and why: a subclass that overrides an RLlib private method (the
override must be a method of the class RLlib calls it on) or that runs on its base class's
own state (reading it through a function here would hide nothing: the subclass is bound
to that base's internals either way). Each is a test of RLlib 2.61's behaviour
(tests/test_env_runner_equivalence.py, test_aligned_minibatches.py, test_data_parallel.py,
test_per_update_metrics.py, test_kl_coeff_state.py):

- ``envs/vmas_env_runner.py`` ``VmasEnvRunner(MultiAgentEnvRunner)``: overrides ``_sample``;
  uses the runner's ``_seed``, ``_needs_initial_reset``, ``_device``, ``_callbacks``,
  ``_weights_seq_no`` and ``_log_episode_metrics`` as ``MultiAgentEnvRunner._sample`` does;
- ``learners/aligned_ppo_learner.py`` and ``learners/cohet_learner.py``: override
  ``_create_iterator_if_necessary`` (and call RLlib's);
- ``learners/per_update_metrics.py``: overrides ``_log_steps_trained_metrics`` and
  ``_compute_off_policyness``, reads the learner's ``_weights_seq_no``;
- ``learners/gradient_all_reduce.py``: overrides ``_make_modules_ddp_if_necessary`` and
  ``_uncompiled_update`` (which calls ``_compute_off_policyness``, as RLlib's does);
- ``learners/kl_coeff_state.py``: calls ``Checkpointable._check_component`` in its
  ``get_state`` override, as RLlib's own ``get_state`` methods do.

Nothing else in this package reads or writes an RLlib private attribute.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ray.rllib.policy.sample_batch import MultiAgentBatch


@dataclass(frozen=True)
class CyclicIteratorArgs:
    """What a built ``MiniBatchCyclicIterator`` was made with (RLlib 2.61)."""

    batch: MultiAgentBatch
    minibatch_size: int
    num_total_minibatches: int


def cyclic_iterator_args(iterator: Any) -> CyclicIteratorArgs:
    """The batch and sizes of RLlib's ``MiniBatchCyclicIterator`` (RLlib 2.61: ``_batch``,
    ``_minibatch_size``, ``_num_total_minibatches``), to rebuild it as another iterator."""
    return CyclicIteratorArgs(iterator._batch, iterator._minibatch_size,
                              iterator._num_total_minibatches)


def iterator_batch(iterator: Any) -> MultiAgentBatch:
    """The whole batch a minibatch iterator cycles through (RLlib 2.61: ``_batch``)."""
    return iterator._batch


def learner_connector(learner: Any) -> Any:
    """A Learner's learner-connector pipeline (RLlib 2.61: ``Learner._learner_connector``),
    to insert pieces into it in ``build()``."""
    return learner._learner_connector


def learner_module_spec(learner: Any) -> Any:
    """The ``MultiRLModuleSpec`` a Learner builds its module from, before ``build()``
    (RLlib 2.61: ``Learner._module_spec``)."""
    return learner._module_spec


def custom_env_connectors(config: Any) -> tuple[Any, Any]:
    """The user's env-to-module and module-to-env connector builders, ``None`` if unset
    (RLlib 2.61: ``AlgorithmConfig._env_to_module_connector`` /
    ``_module_to_env_connector``)."""
    return config._env_to_module_connector, config._module_to_env_connector


def learner_params(learner: Any) -> dict[Any, Any]:
    """A Learner's parameters by parameter id (RLlib 2.61: ``Learner._params``), the keys of
    its gradient dicts."""
    return learner._params


def learner_optimizer_names(learner: Any) -> dict[Any, list[str]]:
    """Module id -> the names of its optimizers (RLlib 2.61: ``Learner._module_optimizers``)."""
    return learner._module_optimizers


def plain_optimizer_step(learner: Any) -> bool:
    """Whether a TorchLearner steps its optimizers with neither AMP grad scalers nor torch
    learning-rate schedulers (RLlib 2.61: ``_grad_scalers``, ``_lr_scheduler_classes``)."""
    return learner._grad_scalers is None and learner._lr_scheduler_classes is None


def env_runner_callbacks(runner: Any) -> list[Any]:
    """An EnvRunner's callback objects (RLlib 2.61: ``EnvRunner._callbacks``)."""
    return runner._callbacks


def set_custom_data(episode: Any, data: dict[str, Any]) -> None:
    """Makes ``data`` an episode's ``custom_data`` (RLlib 2.61: ``_custom_data``; the public
    property has no setter), so the chunks of one episode share it."""
    episode._custom_data = data


def set_episode_clock(episode: Any, now: float) -> None:
    """Starts a hand-built episode's wall clock at ``now`` (RLlib 2.61: ``_start_time``,
    ``_last_step_time``; its duration metrics read them)."""
    episode._start_time = episode._last_step_time = now
