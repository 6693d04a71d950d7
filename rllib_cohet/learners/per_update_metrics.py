"""RLlib's per-minibatch learner metrics, logged once per update with the same reduced values.

RLlib 2.61's ``Learner.update`` logs, after every minibatch, the steps it trained (per module:
the weights' sequence number, the batch size's mean, module steps as a sum and a lifetime sum,
and the same for all modules and env steps: ``6 n + 2`` ``MetricsLogger.log_value`` calls for
``n`` modules), ``TorchLearner`` logs the minibatch's off-policyness (a masked mean per
module), and PPO's loss logs six loss terms per module. At BenchMARL's navigation setting
(675 minibatches of 3 agents per iteration) that is about 28,000 ``log_value`` calls, each a
key lookup and a push: 0.4 of the 7.8 CPU seconds of a fair-IPPO iteration there (README).

What the reductions keep is known in advance, so :class:`PerUpdateMetricsMixin` records the
minibatches' facts in plain Python and logs them after the last minibatch, before
``after_gradient_based_update`` (PPO's adaptive KL coefficient reads the KL there):

- ``window=1`` metrics (the loss terms, the weights' sequence number, the off-policyness)
  keep only their last value, so only the last minibatch's is logged;
- sums and lifetime sums (module and env steps) of integers: one push of the total gives the
  same sum (throughputs are computed at ``MetricsLogger.reduce()`` from the sums, not from
  the pushes' times);
- the batch size's mean (``reduce="mean"``, no window: the mean of every value pushed in a
  reduce cycle) gets one push per minibatch as before, so its value does not depend on how
  many updates one reduce cycle spans.

The reduced results are RLlib's (``tests/test_per_update_metrics.py`` compares every leaf of
an update's results). ``_per_update_metrics = False`` (a class or instance attribute; tests
only) logs per minibatch, as RLlib does.
"""

from __future__ import annotations

from typing import Any

from ray.rllib.core.learner.learner import Learner
from ray.rllib.utils.annotations import override
from ray.rllib.utils.metrics import (
    ALL_MODULES,
    MODULE_TRAIN_BATCH_SIZE_MEAN,
    NUM_ENV_STEPS_TRAINED,
    NUM_ENV_STEPS_TRAINED_LIFETIME,
    NUM_MODULE_STEPS_TRAINED,
    NUM_MODULE_STEPS_TRAINED_LIFETIME,
    WEIGHTS_SEQ_NO,
)


class PerUpdateMetricsMixin:
    """Mixed in before a ``Learner`` subclass: its per-minibatch metrics, logged per update."""

    _per_update_metrics: bool = True

    def _reset_per_update_metrics(self) -> None:
        self._last_values: dict[tuple, Any] = {}  # window=1 metrics: the last value
        self._module_steps: dict[str, list[int]] = {}  # module id -> minibatch sizes
        self._env_steps: list[int] = []  # env steps per minibatch
        self._last_minibatch: dict | None = None  # for the off-policyness

    def log_last_value(self, key: tuple, value: Any) -> None:
        """``metrics.log_value(key, value, reduce="mean", window=1)``, at the update's end."""
        if not self._per_update_metrics:
            self.metrics.log_value(key, value, reduce="mean", window=1)
            return
        self._last_values[key] = value

    def forget_last_values(self, module_ids) -> None:
        """Drops what :meth:`log_last_value` kept for ``module_ids`` (their metrics are
        being logged by RLlib's own code for this minibatch, and the last value must win)."""
        if self._last_values:
            self._last_values = {
                k: v for k, v in self._last_values.items() if k[0] not in module_ids}

    @override(Learner)
    def build(self) -> None:
        super().build()
        self._reset_per_update_metrics()

    @override(Learner)
    def before_gradient_based_update(self, *, timesteps: dict[str, Any]) -> None:
        self._reset_per_update_metrics()  # also drops what an update cut off left behind
        super().before_gradient_based_update(timesteps=timesteps)

    @override(Learner)
    def _log_steps_trained_metrics(self, batch) -> None:
        if not self._per_update_metrics:
            return super()._log_steps_trained_metrics(batch)
        for mid, module_batch in batch.policy_batches.items():
            self._module_steps.setdefault(mid, []).append(len(module_batch))
        self._env_steps.append(batch.env_steps())
        return None

    def _compute_off_policyness(self, batch) -> None:
        if not self._per_update_metrics:
            return super()._compute_off_policyness(batch)
        self._last_minibatch = batch  # window=1: only the last minibatch's is kept
        return None

    def _log_per_update_metrics(self) -> None:
        """Logs what the minibatches recorded (see the module docstring); then forgets it."""
        log = self.metrics.log_value
        if self._last_minibatch is not None:
            super()._compute_off_policyness(self._last_minibatch)
        for key, value in self._last_values.items():
            log(key, value, reduce="mean", window=1)
        all_modules = 0
        for mid, sizes in self._module_steps.items():
            log((mid, WEIGHTS_SEQ_NO), self._weights_seq_no, window=1)
            for size in sizes:
                log((mid, MODULE_TRAIN_BATCH_SIZE_MEAN), size, reduce="mean")
            total = sum(sizes)
            all_modules += total
            log((mid, NUM_MODULE_STEPS_TRAINED), total, reduce="sum")
            log((mid, NUM_MODULE_STEPS_TRAINED_LIFETIME), total, reduce="lifetime_sum",
                with_throughput=True)
        if self._module_steps:
            log((ALL_MODULES, NUM_MODULE_STEPS_TRAINED), all_modules, reduce="sum",
                with_throughput=True)
            log((ALL_MODULES, NUM_MODULE_STEPS_TRAINED_LIFETIME), all_modules,
                reduce="lifetime_sum", with_throughput=True)
        if self._env_steps:
            env_steps = sum(self._env_steps)
            log((ALL_MODULES, NUM_ENV_STEPS_TRAINED), env_steps, reduce="sum",
                with_throughput=True)
            log((ALL_MODULES, NUM_ENV_STEPS_TRAINED_LIFETIME), env_steps,
                reduce="lifetime_sum", with_throughput=True)
        self._reset_per_update_metrics()

    @override(Learner)
    def after_gradient_based_update(self, *, timesteps: dict[str, Any]) -> None:
        self._log_per_update_metrics()  # first: PPO's KL coefficient update reads the KL
        super().after_gradient_based_update(timesteps=timesteps)


__all__ = ["PerUpdateMetricsMixin"]
