"""The GPU check: one command, under 10 minutes, on a machine with torch and no registry.

    python benchmarks/gpu_check.py --require-cuda      # on the GPU machine (docs/gpu_check.md)
    python benchmarks/gpu_check.py                     # anywhere: on the CPU when no CUDA

Tier 1 (always, no Ray): VMAS batch stepping, the joint HetGPPO forward and backward (Eq. 1,
:func:`rllib_cohet.nn.joint_trunk.joint_trunk`), the CoHet intrinsic reward (Eqs. 3-6) and
the dynamics models' update, and the joint PPO loss
(:func:`rllib_cohet.learners.joint_ppo_terms.joint_ppo_terms`), on 4 navigation agents:

- ``parity``: one fixed batch on the CPU and on the device: forward outputs, intrinsic
  reward, losses and every gradient agree within ``|dev - cpu| <= ATOL + RTOL * |cpu|``
  (float32, ATOL = RTOL = 1e-5; matmuls at "highest" precision, no TF32);
- ``sampling``: env-steps/s of policy + VMAS stepping at 1k, 4k, 16k and 64k sub-envs, host
  syncs per step, peak memory;
- ``update``: seconds of the reference update (60000 rows, minibatch 4096, 40 epochs:
  PPO loss + dynamics models, Adam), host syncs per minibatch, peak memory.

Every tensor a timed section produces is checked to be on the device. Tier 2 (where Ray is
installed, unless ``--skip-ray``): two RLlib iterations of CoHet_team through
``build_ppo_config``. Host syncs on CUDA are ``torch.cuda.set_sync_debug_mode("warn")``
warnings counted; on the CPU, the calls that sync on CUDA (``item``, ``bool``, ``tolist``,
``nonzero``, ``cpu``, ``numpy``, boolean-mask indexing, ...) counted by a TorchFunctionMode.

Without CUDA every check runs on the CPU at ``--quick`` sizes (the default there), the last
line says so and the exit status is 0 when all pass. ``--require-cuda`` makes a missing GPU
an error (exit 2). Any failed check: exit 1.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import importlib.util
import math
import resource
import sys
import time
import warnings
from collections.abc import Iterator
from pathlib import Path

import torch
from torch import nn
from torch.overrides import TorchFunctionMode

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the tree, when not installed

from rllib_cohet.envs.actions import actions_for_env  # noqa: E402
from rllib_cohet.envs.scenario_probe import probe_scenario  # noqa: E402
from rllib_cohet.envs.vmas_batch import VmasBatch, VmasConfig  # noqa: E402
from rllib_cohet.intrinsic import intrinsic_reward, neighbour_mask  # noqa: E402
from rllib_cohet.learners.joint_ppo_terms import diag_gaussian, joint_ppo_terms  # noqa: E402
from rllib_cohet.nn import HetGPPOConv, StackedMLP, make_mlp  # noqa: E402
from rllib_cohet.nn.joint_trunk import Trunk, joint_trunk, make_trunk  # noqa: E402
from rllib_cohet.settings import COMM_RADIUS, HetGPPOSettings, IntrinsicSettings  # noqa: E402

ATOL = RTOL = 1e-5
N_AGENTS = 4
SCENARIO = "navigation"
#: HetGPPO's network defaults (the ``policy.model_config`` section, pure Python) and CoHet's
#: dynamics MLP width (``intrinsic.dynamics_hidden``).
SIZES = {k: v for k, v in HetGPPOSettings.defaults().items()
         if k in ("hidden", "z_dim", "h_dim", "activation")}
SIZES["hidden"] = tuple(SIZES["hidden"])
DYNAMICS_HIDDEN = IntrinsicSettings.defaults()["dynamics_hidden"]
FULL = {"envs": (1024, 4096, 16384, 65536), "steps": 20, "rows": 60000,
        "minibatch": 4096, "epochs": 40}
QUICK = {"envs": (64, 256), "steps": 5, "rows": 2000, "minibatch": 512, "epochs": 2}


class CheckFailed(Exception):
    """A check's assertion; the message says which and by how much."""


# --------------------------------------------------------------------------- host syncs


class _CpuSyncCounter(TorchFunctionMode):
    """Counts the calls that would sync with the host on CUDA (CPU stand-in)."""

    SYNCS = {"item", "tolist", "nonzero", "cpu", "numpy", "__bool__", "__float__", "__int__",
             "masked_select", "unique", "argwhere"}

    def __init__(self) -> None:
        super().__init__()
        self.count = 0

    def __torch_function__(self, func, types, args=(), kwargs=None):
        kwargs = kwargs or {}
        name = getattr(func, "__name__", "")
        caller = sys._getframe(1).f_globals.get("__name__", "")
        if caller.startswith("torch.optim"):
            pass  # the optimizers' step counters stay on the host on CUDA too: no sync
        elif name in self.SYNCS or (name in ("__getitem__", "__setitem__") and _bool_index(args)):
            self.count += 1
        elif name == "repeat_interleave" and "output_size" not in kwargs and len(args) > 1 \
                and isinstance(args[1], torch.Tensor):
            self.count += 1
        return func(*args, **kwargs)


def _bool_index(args) -> bool:
    idx = args[1] if len(args) > 1 else None
    items = idx if isinstance(idx, tuple) else (idx,)
    return any(isinstance(i, torch.Tensor) and i.dtype == torch.bool for i in items)


class SyncCount:
    """``with SyncCount(device) as s: ...``; then ``s.count`` host syncs in the block."""

    def __init__(self, device: torch.device) -> None:
        self.device, self.count = device, 0

    @contextlib.contextmanager
    def __call__(self) -> Iterator[SyncCount]:
        if self.device.type == "cuda":
            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                torch.cuda.set_sync_debug_mode("warn")
                try:
                    yield self
                finally:
                    torch.cuda.set_sync_debug_mode("default")
            self.count += sum("synchronizing" in str(w.message) for w in caught)
        else:
            mode = _CpuSyncCounter()
            with mode:
                yield self
            self.count += mode.count


# --------------------------------------------------------------------------- helpers


def sync(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def reset_peak(device: torch.device) -> None:
    if device.type == "cuda":
        torch.cuda.reset_peak_memory_stats(device)


def peak_memory(device: torch.device) -> str:
    if device.type == "cuda":
        return f"{torch.cuda.max_memory_allocated(device) / 2**20:.0f} MiB allocated (peak)"
    return f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024:.0f} MiB RSS (process peak)"


def expect_device(device: torch.device, what: str, *tensors: torch.Tensor) -> None:
    """Raises CheckFailed unless every tensor is on ``device``'s type."""
    for k, t in enumerate(tensors):
        if t.device.type != device.type:
            raise CheckFailed(f"{what}: tensor {k} {tuple(t.shape)} is on {t.device}, "
                              f"not {device}")


def env_config(device: torch.device, seed: int = 0) -> VmasConfig:
    return VmasConfig.from_dict({"scenario": SCENARIO, "device": str(device), "seed": seed,
                                 "scenario_kwargs": {"n_agents": N_AGENTS}})


# --------------------------------------------------------------------------- networks


class JointNets(nn.Module):
    """4 agents' HetGPPO networks (omega, psi, phi, Omega, Gamma) and CoHet's f_i, built
    as :class:`~rllib_cohet.rl_modules.HetGPPOAgentModule` and
    :class:`~rllib_cohet.rl_modules.dynamics_module.CoHetDynamicsModule` build them."""

    def __init__(self, layout, act_dim: int, comm_radius: float) -> None:
        super().__init__()
        self.layout, self.comm_radius, self.act_dim = layout, comm_radius, act_dim
        self.omega, self.psi, self.phi = nn.ModuleList(), nn.ModuleList(), nn.ModuleList()
        self.pi, self.vf, self.f = nn.ModuleList(), nn.ModuleList(), nn.ModuleList()
        hidden, act, h_dim = SIZES["hidden"], SIZES["activation"], SIZES["h_dim"]
        for _ in range(N_AGENTS):
            trunk = make_trunk(layout, **SIZES, node_velocity=False, edge_distance=False)
            self.omega.append(trunk.omega)
            self.psi.append(trunk.psi)
            self.phi.append(trunk.phi)
            self.pi.append(make_mlp(h_dim, hidden, 2 * act_dim, act))  # Omega_i
            self.vf.append(make_mlp(h_dim, hidden, 1, act))  # Gamma_i
        d = layout.obs_dim
        for _ in range(N_AGENTS):  # f_i: Linear-ReLU-Linear-ReLU-Linear (paper Sec. 4.1)
            self.f.append(make_mlp(d + act_dim, (DYNAMICS_HIDDEN,) * 2, d, "relu"))
        self.conv = HetGPPOConv(edge_distance=False)

    def policy_parameters(self) -> list[nn.Parameter]:
        return [p for name, p in self.named_parameters() if not name.startswith("f.")]

    def embeddings(self, obs: torch.Tensor) -> torch.Tensor:
        """``h``: ``[B, n, S] -> [B, n, H]`` (Eq. 1, the policy's trunk)."""
        trunks = [Trunk(o, p, f) for o, p, f in zip(self.omega, self.psi, self.phi, strict=True)]
        return joint_trunk(trunks, self.conv, self.layout, obs, node_velocity=False,
                           comm_radius=self.comm_radius)

    def policy(self, obs: torch.Tensor) -> torch.Tensor:
        """``[B, n, S] -> logits [B, n, 2A]`` (the EnvRunner's forward: no value head)."""
        return StackedMLP.from_mlps(list(self.pi))(self.embeddings(obs))

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``[B, n, S] -> (logits [B, n, 2A], values [B, n])`` (the joint train forward)."""
        h = self.embeddings(obs)
        logits = StackedMLP.from_mlps(list(self.pi))(h)
        return logits, StackedMLP.from_mlps(list(self.vf))(h).squeeze(-1)

    def dynamics_input(self, obs: torch.Tensor, a_env: torch.Tensor) -> torch.Tensor:
        return torch.cat([self.layout.scenario_obs(obs), a_env], dim=-1)  # o_i^t || a_i^t

    def predict_pairs(self, x: torch.Tensor, pairs: torch.Tensor) -> torch.Tensor:
        """``CoHetDynamicsModule.predict_pairs``: f_j(o_i, a_i) where ``pairs[b, j, i]``."""
        b, j, i = pairs.nonzero(as_tuple=True)
        out = x.new_zeros(*pairs.shape, self.layout.obs_dim)
        out[b, j, i] = StackedMLP.from_mlps(list(self.f)).forward_indexed(x[b, i], j)
        return out

    def intrinsic(self, obs, next_obs, a_env) -> tuple[torch.Tensor, torch.Tensor]:
        """CoHet_team's r_int ``[B, n]`` (Eqs. 3-6) as the connector computes it, and x."""
        x, layout = self.dynamics_input(obs, a_env), self.layout
        pos, next_pos = layout.position(obs), layout.position(next_obs)
        with torch.no_grad():
            n_i = neighbour_mask(pos, self.comm_radius) & neighbour_mask(next_pos,
                                                                         self.comm_radius)
            predictions = self.predict_pairs(x, n_i.transpose(1, 2))
            r_int = intrinsic_reward(layout.scenario_obs(next_obs), predictions, pos, next_pos,
                                     comm_radius=self.comm_radius, variant="team", error="l2")
        return r_int, x

    def dynamics_loss(self, x: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Sum over agents of f_i's MSE on its own transitions (the dynamics module's loss)."""
        pred = StackedMLP.from_mlps(list(self.f))(x)
        return (pred - target).square().mean(dim=-1).mean(dim=0).sum()


def act(nets: JointNets, obs: torch.Tensor, low, high):
    """The runner's exploration step: sample a ~ pi(.|o), its log-prob, the env's action."""
    with torch.no_grad():
        logits = nets.policy(obs)
        dist = diag_gaussian(logits)
        a = dist.sample()
        return a, dist.log_prob(a).sum(-1), actions_for_env(a, low, high, normalize=True,
                                                            clip=False), logits


# --------------------------------------------------------------------------- batch


def collect(nets: JointNets, device: torch.device, rows: int) -> dict[str, torch.Tensor]:
    """``rows`` transitions (``[rows, n, ...]``) of VMAS navigation under the policy, with
    CoHet's intrinsic reward added and one-step TD targets (the update's cost does not
    depend on how advantages were estimated)."""
    num_envs = min(1000, rows)
    steps = math.ceil(rows / num_envs)
    batch = VmasBatch(env_config(device), num_envs)
    low = torch.as_tensor(batch.action_space.low, device=device)
    high = torch.as_tensor(batch.action_space.high, device=device)
    obs = batch.reset()
    cols: dict[str, list[torch.Tensor]] = {k: [] for k in (
        "obs", "next_obs", "actions", "a_env", "logp", "logits", "rewards")}
    for _ in range(steps):
        a, logp, a_env, logits = act(nets, obs, low, high)
        next_obs, r, term, trunc = batch.step(a_env)
        for k, v in zip(cols, (obs, next_obs, a, a_env, logp, logits, r), strict=True):
            cols[k].append(v)
        done = term | trunc
        obs = batch.reset_done(done) if bool(done.any()) else next_obs
    out = {k: torch.cat(v)[:rows] for k, v in cols.items()}
    r_int, x = nets.intrinsic(out["obs"], out["next_obs"], out["a_env"])
    with torch.no_grad():
        _, out["values"] = nets(out["obs"])
        _, next_values = nets(out["next_obs"])
    out["rewards"] = out["rewards"] + 0.1 * r_int  # CoHet: r_ext + beta r_int, beta 0.1
    out["targets"] = out["rewards"] + 0.99 * next_values
    adv = out["targets"] - out["values"]
    out["advantages"] = (adv - adv.mean()) / (adv.std() + 1e-8)
    out["dyn_input"], out["dyn_target"] = x, nets.layout.scenario_obs(out["next_obs"])
    out["loss_mask"] = torch.ones(rows, dtype=torch.bool, device=device)
    out["loss_mask"][-1] = False  # a bootstrap row, as RLlib's batches have
    out["r_int"] = r_int
    return out


def losses(nets: JointNets, mb: dict[str, torch.Tensor], kl_coeff: torch.Tensor):
    """The train step's losses on one minibatch: joint PPO ``[n]`` and the dynamics loss."""
    logits, values = nets(mb["obs"])
    n = logits.shape[1]
    terms = joint_ppo_terms(
        curr_logits=logits.transpose(0, 1), prev_logits=mb["logits"].transpose(0, 1),
        actions=mb["actions"].transpose(0, 1), action_logp=mb["logp"].transpose(0, 1),
        advantages=mb["advantages"].transpose(0, 1), values=values.transpose(0, 1),
        value_targets=mb["targets"].transpose(0, 1), loss_mask=mb["loss_mask"],
        clip_param=0.2, vf_clip_param=10.0, vf_loss_coeff=1.0,
        entropy_coeff=torch.zeros(n, 1, device=logits.device), kl_coeff=kl_coeff,
    )
    return logits, values, terms, nets.dynamics_loss(mb["dyn_input"], mb["dyn_target"])


# --------------------------------------------------------------------------- checks


def check_parity(nets: JointNets, device: torch.device, data: dict[str, torch.Tensor]) -> str:
    """CPU vs ``device`` on one fixed batch: outputs, losses and gradients."""
    cpu = torch.device("cpu")
    mb = {k: v[:256].to(cpu) for k, v in data.items()}
    results = {}
    for key, where in (("ref", cpu), ("dev", device)):
        net = copy.deepcopy(nets).to(where)
        b = {k: v.to(where) for k, v in mb.items()}
        kl = torch.full((N_AGENTS,), 0.2, device=where)
        r_int, _ = net.intrinsic(b["obs"], b["next_obs"], b["a_env"])
        logits, values, terms, dyn = losses(net, b, kl)
        (terms.total.sum() + dyn).backward()
        out = {"logits": logits, "values": values, "r_int": r_int, "ppo_loss": terms.total,
               "dynamics_loss": dyn, "kl": terms.mean_kl}
        out.update({f"grad {name}": p.grad for name, p in net.named_parameters()})
        if where == device:
            expect_device(device, "parity", *out.values())
        results[key] = {k: v.detach().to(cpu) for k, v in out.items()}
    worst, worst_key = 0.0, ""
    for key, ref in results["ref"].items():
        got = results["dev"][key]
        excess = ((got - ref).abs() - (ATOL + RTOL * ref.abs())).max().item()
        if excess > worst or not worst_key:
            worst, worst_key = excess, key
        if not excess <= 0:
            err = (got - ref).abs().max().item()
            raise CheckFailed(f"parity: {key} differs by {err:.3g} (> {ATOL:g} + {RTOL:g}|cpu|)")
    n_grads = sum(k.startswith("grad ") for k in results["ref"])
    return (f"parity: logits, values, r_int, PPO and dynamics losses, KL and {n_grads} "
            f"gradients agree (|dev - cpu| <= {ATOL:g} + {RTOL:g}|cpu|; tightest: {worst_key})")


def check_sampling(nets: JointNets, device: torch.device, sizes, steps: int) -> list[str]:
    """Policy + VMAS stepping env-steps/s per sub-env count, syncs per step, peak memory."""
    return [sampling_at(nets, device, num_envs, steps) for num_envs in sizes]


def sampling_at(nets: JointNets, device: torch.device, num_envs: int, steps: int) -> str:
    """``steps`` runner steps (policy, VMAS step, resets of finished sub-envs) timed."""
    reset_peak(device)
    batch = VmasBatch(env_config(device), num_envs)
    low = torch.as_tensor(batch.action_space.low, device=device)
    high = torch.as_tensor(batch.action_space.high, device=device)

    def step(obs: torch.Tensor) -> torch.Tensor:
        a, logp, a_env, _ = act(nets, obs, low, high)
        next_obs, r, term, trunc = batch.step(a_env)
        expect_device(device, f"sampling {num_envs}", a, logp, next_obs, r, term, trunc)
        done = term | trunc
        return batch.reset_done(done) if bool(done.any()) else next_obs

    obs = batch.reset()
    for _ in range(3):  # warm-up
        obs = step(obs)
    counter = SyncCount(device)
    sync(device)
    start = time.perf_counter()
    with counter():
        for _ in range(steps):
            obs = step(obs)
    sync(device)
    seconds = time.perf_counter() - start
    # One forced partial reset: the syncs of resetting some finished sub-envs.
    done = torch.zeros(num_envs, dtype=torch.bool, device=device)
    done[::2] = True
    resets = SyncCount(device)
    with resets():
        obs = batch.reset_done(done)
    expect_device(device, f"reset_done {num_envs}", obs)
    return (f"sampling {num_envs:6d} sub-envs x {N_AGENTS} agents: "
            f"{num_envs * steps / seconds:12,.0f} env-steps/s  "
            f"{counter.count / steps:5.1f} host syncs/step  "
            f"{resets.count} syncs/partial reset of {num_envs // 2}  {peak_memory(device)}")


def check_update(nets: JointNets, device: torch.device, data, minibatch: int,
                 epochs: int) -> list[str]:
    """The reference update: PPO + dynamics, Adam, ``epochs`` passes of minibatches."""
    rows = data["obs"].shape[0]
    policy_opt = torch.optim.Adam(nets.policy_parameters(), lr=5e-5)
    dynamics_opt = torch.optim.Adam(nets.f.parameters(), lr=1e-3)
    kl = torch.full((N_AGENTS,), 0.2, device=device)

    def train_step(idx: torch.Tensor) -> torch.Tensor:
        mb = {k: v[idx] for k, v in data.items()}
        _, _, terms, dyn = losses(nets, mb, kl)
        loss = terms.total.sum() + dyn
        policy_opt.zero_grad(set_to_none=True)
        dynamics_opt.zero_grad(set_to_none=True)
        loss.backward()
        policy_opt.step()
        dynamics_opt.step()
        return loss

    train_step(torch.arange(minibatch, device=device))  # warm-up (kernels, Adam state)
    reset_peak(device)
    counter, n_mb = SyncCount(device), 0
    sync(device)
    start = time.perf_counter()
    with counter():
        for _ in range(epochs):
            perm = torch.randperm(rows, device=device)
            for idx in perm.split(minibatch):
                loss = train_step(idx)
                n_mb += 1
    sync(device)
    seconds = time.perf_counter() - start
    expect_device(device, "update", loss, *nets.parameters())
    if not torch.isfinite(loss).item():
        raise CheckFailed(f"update: the loss is {loss.item()} after {n_mb} minibatches")
    return [f"update {rows} rows, minibatch {minibatch}, {epochs} epochs, {N_AGENTS} agents "
            f"(PPO + dynamics): {seconds:.2f} s  ({n_mb} minibatches, "
            f"{seconds / n_mb * 1e3:.1f} ms each)  {counter.count / n_mb:.1f} host "
            f"syncs/minibatch  {peak_memory(device)}"]


def check_rllib(device: torch.device, quick: bool) -> list[str]:
    """Tier 2: two RLlib iterations of CoHet_team through ``build_ppo_config``."""
    import ray

    from rllib_cohet.config import build_ppo_config
    from rllib_cohet.ray_start import ray_init
    cuda = device.type == "cuda"
    size = ({"num_envs_per_env_runner": 4, "train_batch_size_per_learner": 200,
             "minibatch_size": 200, "num_epochs": 1, "max_steps": 50,
             "model_config": {"hidden": [32], "z_dim": 16, "h_dim": 16},
             "dynamics_hidden": 32} if quick else
            {"num_envs_per_env_runner": 4096, "train_batch_size_per_learner": 4096 * 100,
             "minibatch_size": 8192, "num_epochs": 5})
    ray_init(num_cpus=2, num_gpus=1 if cuda else 0, include_dashboard=False,
             log_to_driver=False)
    try:
        config = build_ppo_config(SCENARIO, "cohet_team", device=str(device),
                                  num_gpus_per_learner=1 if cuda else 0, seed=0, **size)
        algo = config.build_algo()
        lines = []
        for i in (1, 2):
            start = time.perf_counter()
            result = algo.train()
            timers = result["timers"]
            steps = result["env_runners"]["num_env_steps_sampled"]
            lines.append(
                f"rllib iteration {i}: {time.perf_counter() - start:6.1f} s  sampling "
                f"{steps / timers['env_runner_sampling_timer']:9.0f} env-steps/s  learner "
                f"update {timers['learner_update_timer']:6.2f} s")
        algo.stop()
    finally:
        ray.shutdown()
    return lines


# --------------------------------------------------------------------------- main


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--require-cuda", action="store_true",
                        help="a missing CUDA device is an error (the GPU machine's command)")
    size = parser.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true", default=None,
                      help="small sizes (the default without CUDA)")
    size.add_argument("--full", dest="quick", action="store_false",
                      help="the reference sizes (the default with CUDA)")
    parser.add_argument("--skip-ray", action="store_true", help="tier 1 only")
    args = parser.parse_args(argv)

    cuda = torch.cuda.is_available()
    if args.require_cuda and not cuda:
        print(f"gpu_check: FAILED: --require-cuda but torch {torch.__version__} sees no CUDA "
              f"device (torch.cuda.is_available() is False; built for CUDA "
              f"{torch.version.cuda or 'none'})", flush=True)
        return 2
    device = torch.device("cuda", torch.cuda.current_device()) if cuda else torch.device("cpu")
    quick = (not cuda) if args.quick is None else args.quick
    sizes = QUICK if quick else FULL
    torch.set_float32_matmul_precision("highest")  # no TF32: the parity tolerance is fp32's
    torch.manual_seed(0)
    name = torch.cuda.get_device_name(device) if cuda else "CPU (no CUDA device visible)"
    print(f"gpu_check: torch {torch.__version__}, device {device} ({name}), "
          f"{'quick' if quick else 'full'} sizes", flush=True)

    info = probe_scenario(env_config(torch.device("cpu")))
    if info.n_agents != N_AGENTS:
        print(f"gpu_check: FAILED: {SCENARIO} built {info.n_agents} agents, not {N_AGENTS}")
        return 1
    probe = VmasBatch(env_config(torch.device("cpu")), 1)
    nets = JointNets(info.layout, probe.act_dim, COMM_RADIUS).to(device)
    del probe
    failed, passed = [], 0
    checks = [
        ("batch", None),
        ("parity", lambda: [check_parity(nets, device, data)]),
        ("sampling", lambda: check_sampling(nets, device, sizes["envs"], sizes["steps"])),
        ("update", lambda: check_update(nets, device, data, sizes["minibatch"],
                                        sizes["epochs"])),
    ]
    ray_spec = importlib.util.find_spec("ray")  # a bare "ray" folder (Ray's temp dir) is not Ray
    ray_ok = ray_spec is not None and str(ray_spec.origin).endswith("__init__.py")
    if ray_ok and not args.skip_ray:
        checks.append(("rllib", lambda: check_rllib(device, quick)))
    data: dict[str, torch.Tensor] = {}
    for check, run in checks:
        start = time.perf_counter()
        try:
            if check == "batch":
                reset_peak(device)
                data.update(collect(nets, device, sizes["rows"]))
                expect_device(device, "batch", *data.values())
                lines = [f"batch: {sizes['rows']} rows of {SCENARIO} under the policy, CoHet_team "
                         f"r_int mean {data['r_int'].mean().item():.4f}  {peak_memory(device)}"]
            else:
                lines = run()
        except CheckFailed as e:
            failed.append(check)
            print(f"FAIL {e}", flush=True)
            continue
        except Exception as e:  # an unexpected crash is a failed check too, with its cause
            failed.append(check)
            print(f"FAIL {check}: {type(e).__name__}: {e}", flush=True)
            if check == "batch":
                break
            continue
        passed += 1
        for line in lines:
            print(f"ok   {line}", flush=True)
        print(f"     ({check}: {time.perf_counter() - start:.1f} s)", flush=True)
    if not ray_ok:
        print("skip rllib: Ray is not installed (tier 2 runs where it is)", flush=True)
    if failed:
        print(f"gpu_check: FAILED {len(failed)} check(s): {', '.join(failed)} "
              f"(on {device})", flush=True)
        return 1
    if cuda:
        print(f"gpu_check: all {passed} checks passed on {device} ({name})", flush=True)
    else:
        print(f"gpu_check: all {passed} checks passed ON THE CPU, not a GPU: no CUDA device "
              f"visible, {'quick' if quick else 'full'} sizes; on a GPU machine run it with "
              f"--require-cuda", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
