"""The agents' same-shaped parameters as rows of one leaf tensor, without giving up ownership.

Each agent's RLModule owns its own ``nn.Parameter`` s (RLlib builds one optimizer per module
from ``module.parameters()``), and a joint forward runs all agents at once on their
parameters stacked on an agent axis. ``torch.stack`` of the live parameters per call is
differentiable, but it costs, per stacked tensor and per minibatch update, a ``stack`` in
the forward and, in the backward, a ``select`` per agent (``StackBackward``), an
``AccumulateGrad`` per agent and a layout copy per agent (the stacked weight is used
transposed, so each agent's slice of its gradient is not contiguous): about ten autograd
ops per agent and layer that compute nothing.

:class:`StackedParameters` keeps the stack instead. Its :meth:`~StackedParameters.leaf` is
one leaf tensor ``[n, *shape]`` that requires grad, and each agent's parameter is re-pointed
(``param.data = leaf[k]``) to be a view of row ``k`` of it. The parameter objects stay the
agents' own (their optimizers, their optimizer state, ``state_dict`` and checkpoints see no
change); they only share one storage. The forward reads the leaf, so the backward
accumulates one gradient ``[n, *shape]``; a post-accumulate-grad hook on the leaf then hands
row ``k`` of it to agent ``k``'s parameter as its ``.grad`` (or adds it to a ``.grad``
already there, as ``AccumulateGrad`` would) and clears the leaf's own. The gradients are the
same numbers as with ``torch.stack`` (the same backward kernels write them; only the copies
between are gone), so an update is bitwise the same.

Anything that replaces a parameter's storage instead of writing into it (``module.to`` to
another device or dtype, ``load_state_dict(..., assign=True)``, ``param.data = ...``) ends
the sharing; :meth:`~StackedParameters.leaf` sees that (a parameter no longer at its row's
address) and stacks again from the parameters' current values. Writes into the storage
(the optimizer's step, ``load_state_dict``, RLlib's ``set_state``) keep it. A parameter
that does not require grad (frozen) makes the leaf a plain ``torch.stack``, as before. A
parameter in two different stacks (e.g. agents ``(a, b, c)`` in one forward, ``(a, b)`` in
another) stays correct but is stacked again, a copy, each time the other stack is used.
"""

from __future__ import annotations

import weakref
from collections.abc import Sequence

import torch
from torch import nn


class StackedParameters:
    """``n`` agents' parameters of one name and shape, shared as the rows of one leaf tensor.

    Build it once per tuple of modules and call :meth:`leaf` in every forward; it reads the
    modules' parameters each call, so a parameter object that was replaced is picked up.

    Args:
        modules: One module per agent, in agent order (e.g. each agent's ``nn.Linear``).
        name: The parameter of each module to stack (e.g. ``"weight"``); all of one shape,
            dtype and device.

    Class attributes:
        enabled: ``False`` (tests and benchmarks only) makes :meth:`leaf` a ``torch.stack``
            of the parameters every call, the reference the shared stack is tested against.
    """

    enabled: bool = True

    def __init__(self, modules: Sequence[nn.Module], name: str) -> None:
        self._modules = tuple(weakref.ref(m) for m in modules)
        self._name = name
        self._leaf: torch.Tensor | None = None
        self._params: tuple[weakref.ref, ...] = ()  # those sharing the leaf's storage
        self._row_bytes = 0

    def parameters(self) -> list[nn.Parameter]:
        """The agents' parameters now, in agent order."""
        modules = [ref() for ref in self._modules]
        if any(m is None for m in modules):
            raise RuntimeError(f"a module whose {self._name!r} was stacked has been freed")
        return [getattr(m, self._name) for m in modules]

    def _shared(self, leaf: torch.Tensor) -> bool:
        """Whether every agent's parameter still is its row of ``leaf`` (the same object, at
        its row's address, requiring grad). Runs on every :meth:`leaf` call: plain loops."""
        address, step, name = leaf.data_ptr(), self._row_bytes, self._name
        for module_ref, param_ref in zip(self._modules, self._params, strict=True):
            module = module_ref()
            p = None if module is None else module._parameters.get(name)
            if p is None or p is not param_ref() or p.data_ptr() != address or (
                not p.requires_grad
            ):
                return False
            address += step
        return True

    def leaf(self) -> torch.Tensor:
        """``[n, *shape]``: row ``k`` is agent ``k``'s parameter; gradients reach each agent's.

        Stacks again (copying the parameters' current values) when a parameter stopped
        sharing its storage or was replaced. It is a plain ``torch.stack`` when one of them
        is frozen or empty, in inference mode (no leaf is made there), or when
        :attr:`enabled` is off.
        """
        if self._leaf is not None and self._shared(self._leaf):
            return self._leaf
        params = self.parameters()
        self._leaf, self._params = None, ()
        if not self.enabled or torch.is_inference_mode_enabled() or any(
            not p.requires_grad or p.numel() == 0 for p in params
        ):
            return torch.stack(params)
        with torch.no_grad():
            leaf = torch.stack([p.detach() for p in params])
        leaf.requires_grad_(True)
        rows = leaf.detach()
        for k, p in enumerate(params):
            p.data = rows[k]
        self._params = tuple(weakref.ref(p) for p in params)
        leaf.register_post_accumulate_grad_hook(self._hand_out_gradient(self._params))
        self._leaf = leaf
        self._row_bytes = rows[0].numel() * rows.element_size()
        return leaf

    @staticmethod
    def _hand_out_gradient(refs: tuple[weakref.ref, ...]):
        """The leaf's hook: row ``k`` of its gradient becomes (or is added to) that of the
        parameter ``refs[k]`` refers to.

        Weak references: a leaf kept alive by a graph does not keep the modules alive.
        """

        def hook(leaf: torch.Tensor) -> None:
            grad, leaf.grad = leaf.grad, None
            if grad is None:
                return
            with torch.no_grad():
                for ref, row in zip(refs, grad.unbind(0), strict=True):
                    p = ref()
                    if p is None:
                        continue
                    if p.grad is None:
                        p.grad = row
                    else:
                        p.grad += row

        return hook
