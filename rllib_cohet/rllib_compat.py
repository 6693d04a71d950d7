"""Every use of an RLlib private attribute, each behind one small function.

RLlib has no public accessor for these; each function was checked against RLlib 2.61
(the version ``pyproject.toml`` pins), and ``tests/test_rllib_compat.py`` fails loudly if
an RLlib upgrade renames or removes one. Nothing else in this package reads or writes an
RLlib private attribute.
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
