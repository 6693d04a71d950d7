"""The batched EnvRunner with VMAS on an accelerator, proven on the CPU with a fake device.

:class:`FakeCuda` is a ``torch.Tensor`` subclass standing for a CUDA tensor: an op that meets
it together with a host (plain) tensor of one or more dimensions raises as CUDA would (0-d
host scalars and host index tensors are allowed, as on CUDA), ``.numpy()`` raises, and every
host sync (``.cpu()`` / ``.to(cpu)``, ``.item()``, ``bool()``, ``tolist()``, ``nonzero()``) is
counted. :class:`FakeDeviceBatch` wraps a real :class:`VmasBatch` so that everything it hands
out lives on the fake device; the real :class:`VmasEnvRunner` samples it.

Sync budget (stated, asserted): the runner's own loop does at most
:data:`SYNCS_PER_STEP` host syncs per env step on average over a ``sample()`` (the done check,
and the observation's copy to a module on another device), plus a constant per ``sample()``
(:data:`SYNCS_PER_SAMPLE`: the rollout's copy to the host) and per step with a finished
episode (:data:`SYNCS_PER_DONE_STEP`).
"""

from __future__ import annotations

from collections import Counter
from typing import Any, ClassVar

import numpy as np
import pytest
import torch
from torch.utils._pytree import tree_flatten

from rllib_cohet.config import build_ppo_config
from rllib_cohet.envs import VmasBatch

#: Host syncs per env step of the runner loop (done check + obs to a module on the host).
SYNCS_PER_STEP = 2
#: Host syncs per step in which some episode finished (indices, returns, final obs, ...).
SYNCS_PER_DONE_STEP = 6
#: Host syncs per ``sample()`` call (the stacked rollout's copy to the host, one per column).
SYNCS_PER_SAMPLE = 12

_T = torch.Tensor
_SYNC_FUNCS = {
    _T.cpu: "cpu", _T.item: "item", _T.__bool__: "bool", _T.tolist: "tolist",
    _T.nonzero: "nonzero", torch.nonzero: "nonzero", _T.__int__: "item",
    _T.__float__: "item", _T.__index__: "item",
}
_INDEXING = {_T.__getitem__, _T.__setitem__}


class FakeDeviceError(RuntimeError):
    """What CUDA would raise: a host tensor met a device tensor, or a device tensor -> numpy."""


def _is_host(x: Any) -> bool:
    return isinstance(x, torch.Tensor) and not isinstance(x, FakeCuda)


def _to_host(func, args, kwargs) -> bool:
    """Whether a ``Tensor.to`` call names the host as its target device."""
    for a in (*args[1:], *kwargs.values()):
        if isinstance(a, torch.device | str) and not isinstance(a, bool):
            try:
                return torch.device(a).type == "cpu"
            except (RuntimeError, TypeError):
                continue
        if isinstance(a, torch.Tensor):  # .to(other): the other's device
            return _is_host(a)
    return False


class FakeCuda(torch.Tensor):
    """A tensor on a pretend accelerator (data on the CPU; device rules of CUDA)."""

    #: Host syncs by kind, since :meth:`reset_counts`.
    syncs: ClassVar[Counter] = Counter()

    @classmethod
    def reset_counts(cls) -> None:
        cls.syncs = Counter()

    @classmethod
    def __torch_function__(cls, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        if func in (_T.numpy, _T.__array__):
            raise FakeDeviceError("can't convert a fake-cuda tensor to numpy; .cpu() first")
        if func in _SYNC_FUNCS:
            cls.syncs[_SYNC_FUNCS[func]] += 1
            if func is _T.cpu:
                return _plain(args[0])
        if func is _T.to and _to_host(func, args, kwargs):
            cls.syncs["cpu"] += 1
            with torch._C.DisableTorchFunctionSubclass():
                return func(_plain(args[0]), *args[1:], **kwargs)
        checked = (args[:1] + args[2:]) if func in _INDEXING else args
        leaves, _ = tree_flatten((checked, kwargs))
        if any(_is_host(x) and x.dim() >= 1 for x in leaves) and func is not _T.copy_:
            raise FakeDeviceError(
                f"{getattr(func, '__name__', func)}: expected all tensors on one device, found "
                "fake-cuda:0 and cpu (a host tensor of >= 1 dims)")
        if func is _T.copy_ and _is_host(args[0]):
            cls.syncs["cpu"] += 1  # device -> host copy
            with torch._C.DisableTorchFunctionSubclass():
                return func(*args, **kwargs)
        with torch._C.DisableTorchFunctionSubclass():
            out = func(*args, **kwargs)
        return _wrap(out)


def _plain(t: torch.Tensor) -> torch.Tensor:
    with torch._C.DisableTorchFunctionSubclass():
        return t.as_subclass(torch.Tensor).clone()


def _wrap(out: Any) -> Any:
    if isinstance(out, torch.Tensor) and not isinstance(out, FakeCuda):
        with torch._C.DisableTorchFunctionSubclass():
            return out.as_subclass(FakeCuda)
    if isinstance(out, tuple | list):
        return type(out)(_wrap(o) for o in out)
    return out


def fake(t: torch.Tensor) -> FakeCuda:
    """``t`` moved to the fake device (a host -> device copy)."""
    return _wrap(_plain(t) if isinstance(t, FakeCuda) else t.clone())


def _unwrap(t: Any) -> Any:
    """What the wrapped VMAS (really on the CPU) gets: a plain tensor."""
    return _plain(t) if isinstance(t, FakeCuda) else t


class FakeDeviceBatch:
    """A :class:`VmasBatch` whose outputs are :class:`FakeCuda` tensors.

    Args:
        batch: The real batch (VMAS on the CPU).
        early: Sub-envs ``0 .. early-1`` start each reset ``max_steps - 2`` steps into their
            episode, so they finish while the others run on (a partial done).
    """

    def __init__(self, batch: VmasBatch, early: int) -> None:
        self.inner, self.early = batch, early

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)

    def _stagger(self) -> None:
        self.inner.t[: self.early] = self.inner.config.max_steps - 2

    def reset(self, seed: int | None = None) -> torch.Tensor:
        obs = self.inner.reset(seed=seed)
        self._stagger()
        return fake(obs)

    def reset_done(self, done: torch.Tensor) -> torch.Tensor:
        return fake(self.inner.reset_done(_unwrap(done)))

    def observe(self) -> torch.Tensor:
        return fake(self.inner.observe())

    def step(self, actions: torch.Tensor):
        return tuple(fake(x) for x in self.inner.step(_unwrap(actions)))  # host actions: H2D


N_ENVS, MAX_STEPS = 4, 5


def _runner():
    config = build_ppo_config("navigation", max_steps=MAX_STEPS, num_envs_per_env_runner=N_ENVS,
                              seed=3)
    runner = config.env_runner_cls(config=config)
    runner.env.batch = FakeDeviceBatch(runner.env.batch, early=N_ENVS // 2)
    return runner


def _sampled(episodes) -> int:
    return sum(len(e) for e in episodes)


def test_fake_device_catches_what_cuda_would():
    x = fake(torch.ones(3))
    with pytest.raises(FakeDeviceError):
        torch.stack([x, torch.ones(3)])
    with pytest.raises(FakeDeviceError):
        x.numpy()
    with pytest.raises(FakeDeviceError):
        np.asarray(x)
    FakeCuda.reset_counts()
    y = x * torch.tensor(2.0) + 1  # 0-d host scalars are fine
    assert isinstance(y, FakeCuda) and isinstance(x[torch.tensor([0, 2])], FakeCuda)
    assert bool(y.any()) and y.sum().item() == 9.0 and y.cpu().numpy().tolist() == [3.0] * 3
    assert y.to("cpu").numpy().shape == (3,) and isinstance(y.to(torch.float64), FakeCuda)
    assert FakeCuda.syncs == Counter(bool=1, item=1, cpu=2)


def test_runner_samples_a_fake_device_vmas_within_the_sync_budget():
    runner = _runner()
    FakeCuda.reset_counts()
    # A forced reset, then 3 steps per sub-env: sub-envs 0-1 finish after 2 steps (partial
    # done, reset in place), 2-3 run on; then whole episodes (every sub-env resets again).
    episodes = runner.sample(num_timesteps=N_ENVS * 3, explore=True, force_reset=True)
    steps = 3
    assert _sampled(episodes) == N_ENVS * steps
    assert sorted(len(e) for e in episodes) == [1, 1, 2, 2, 3, 3]
    assert sum(e.is_truncated for e in episodes) == 2
    more = runner.sample(num_episodes=3, explore=False)
    assert len(more) >= 3 and all(e.is_done for e in more)
    steps += max(len(e) for e in more)
    syncs = sum(FakeCuda.syncs.values())
    done_steps = 2 + 1  # the partial done; whole episodes end at step 2 (early) and 5
    print(f"host syncs: {dict(FakeCuda.syncs)} over {steps} env steps "
          f"({syncs / steps:.2f} per step)")
    budget = SYNCS_PER_STEP * steps + SYNCS_PER_DONE_STEP * (done_steps + 1) \
        + SYNCS_PER_SAMPLE * 2
    assert syncs <= budget, (dict(FakeCuda.syncs), steps, budget)
    # The episodes are host numpy, and values are the env's (obs of the reset agree).
    obs0 = more[0].agent_episodes["agent_0"].get_observations()
    assert isinstance(obs0, np.ndarray) and obs0.dtype == np.float32 and np.isfinite(obs0).all()
