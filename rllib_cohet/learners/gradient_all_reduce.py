"""Several learners without DDP: every gradient averaged by one all-reduce before each step.

With ``num_learners >= 2`` RLlib wraps each sub-module of the MultiRLModule in torch's
``DistributedDataParallel``, whose gradient hooks fire only when a module is called through
its wrapper. HetGPPO's joint forward calls every agent's networks from one place (stacked,
:class:`~rllib_cohet.nn.StackedMLP`), and CoHet's connector calls the dynamics models
directly, so DDP would miss those gradients or refuse to run. :class:`AllReduceGradientsMixin`
leaves the modules unwrapped and, after each minibatch's backward pass, averages the
gradients of all parameters (every agent module and the dynamics models) across learners
with one ``all_reduce`` of a flat buffer, before clipping and the optimizer steps. Each
learner computes its loss as the mean over its own rows, so with equally many rows per
learner the averaged gradient is the gradient of the mean over the union of their rows:
the same step one learner would take on all of them.

RLlib gives each learner whole episodes (all agents' rows of a sub-env together), and
:meth:`Learner._sync_update_plan` makes every learner run the same number of minibatches,
so every learner calls the all-reduce equally often. A parameter without a gradient on every
learner (e.g. the dynamics models after ``dynamics_epochs``) keeps ``None`` and its optimizer
skips it, as with one learner.
"""

from __future__ import annotations

from typing import Any

import torch
import torch.distributed as dist

from rllib_cohet.rllib_compat import learner_params


def data_parallel() -> bool:
    """Whether this process is one of several learners (a torch process group is up)."""
    return dist.is_available() and dist.is_initialized() and dist.get_world_size() > 1


def average_gradients(params: dict[Any, torch.Tensor]) -> None:
    """Sets each parameter's ``grad`` to its mean over all learners (in place).

    Args:
        params: The learner's parameters, in the same order on every learner.
    """
    ps = list(params.values())
    if not ps:
        return
    device = ps[0].device
    has = torch.tensor([p.grad is not None for p in ps], dtype=torch.int32, device=device)
    flat = torch.cat([(p.grad if p.grad is not None else torch.zeros_like(p)).reshape(-1)
                      for p in ps])
    dist.all_reduce(has)
    dist.all_reduce(flat)
    flat /= dist.get_world_size()
    offset = 0
    for p, any_grad in zip(ps, has.tolist(), strict=True):
        n = p.numel()
        p.grad = flat[offset : offset + n].view_as(p).clone() if any_grad else None
        offset += n


class AllReduceGradientsMixin:
    """Mixed in before a ``TorchLearner`` subclass: data-parallel without DDP wrappers."""

    def _make_modules_ddp_if_necessary(self) -> None:
        """Leaves the modules unwrapped (see the module docstring)."""

    def _uncompiled_update(self, batch: dict, **kwargs) -> tuple[Any, Any, Any]:
        # TorchLearner's update, without entering the DDP wrappers' no_sync().
        self._compute_off_policyness(batch)
        fwd_out = self.module.forward_train(batch)
        loss_per_module = self.compute_losses(fwd_out=fwd_out, batch=batch)
        gradients = self.compute_gradients(loss_per_module)
        self.apply_gradients(self.postprocess_gradients(gradients))
        return fwd_out, loss_per_module, {}

    def compute_gradients(self, loss_per_module: dict, **kwargs) -> dict:
        """The local backward pass, then (several learners) the gradients' mean."""
        grads = super().compute_gradients(loss_per_module, **kwargs)
        if not data_parallel():
            return grads
        params = learner_params(self)
        average_gradients(params)  # every learner calls it, with or without a loss
        return {pid: p.grad for pid, p in params.items() if p.grad is not None}


__all__ = ["AllReduceGradientsMixin", "average_gradients", "data_parallel"]
