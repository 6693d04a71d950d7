"""``rllib export``: one trained agent as a self-contained TorchScript file, for a robot.

HetGPPO runs decentralised: at each step agent i computes the message it broadcasts,
``z_i = omega_i(x_i)``, receives its neighbours' messages z_j and measures their position and
velocity relative to itself, ``e_ij = (p_j - p_i) || (v_j - v_i)`` (with the module's
``edge_distance`` option ``(p_j - p_i) || ||p_j - p_i|| || (v_j - v_i)``), and acts on
``h_i = psi_i(z_i) + sum_{j in N_i} phi_i(z_j || e_ij)`` (Eq. 1) with its own Omega_i. The file
holds only agent i's networks (omega_i, psi_i, phi_i, Omega_i; no critic, no other agent) and
two methods, traced from the agent module's public pieces (:meth:`embed`, :meth:`aggregate`,
``pi``) so they follow whatever those compute:

``message(obs [B, S]) -> z_i [B, Z]``
    The message to broadcast this step.
``forward(obs [B, S], z_j [B, K, Z], e_ij [B, K, E], mask [B, K] bool)``
    ``-> (action [B, A], z_i [B, Z])``
    The deterministic action (the Gaussian's mean, mapped to the env's bounds as RLlib does:
    ``normalize_actions`` / ``clip_actions``) and the message. ``K`` may be any number,
    including 0; ``mask`` says which of the K are neighbours (within ``comm_radius``).

``obs`` is the observation the agent was trained on: the scenario's own observation followed by
its absolute position and velocity (:class:`~rllib_cohet.envs.obs_layout.ObsLayout`). The file's
``meta.json`` (a TorchScript extra file) records the agent id, ``comm_radius``, the layout
offsets, the sizes and the action bounds. Loading needs only torch::

    extra = {"meta.json": ""}
    agent = torch.jit.load("agent_0.pt", _extra_files=extra)
    z_i = agent.message(obs)                      # broadcast z_i, receive z_j
    action, _ = agent(obs, z_j, e_ij, mask)
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import nn

from rllib_cohet.nn.comm_graph import edge_dim as edge_size
from rllib_cohet.settings import ExperimentError

#: Where a checkpoint keeps the learner's per-module states.
MODULES_DIR = Path("learner_group") / "learner" / "rl_module"


@dataclass
class Export:
    """What :func:`export_agent` wrote."""

    path: Path
    agent: str
    meta: dict[str, Any]


def checkpoint_agents(checkpoint: Path) -> list[str]:
    """The agent module ids stored in ``checkpoint`` (``agent_0``, ...), sorted by index."""
    folder = checkpoint / MODULES_DIR
    ids = [p.name for p in folder.iterdir() if p.is_dir() and p.name.startswith("agent_")] \
        if folder.is_dir() else []
    return sorted(ids, key=lambda a: int(a.rpartition("_")[2]) if a[6:].isdigit() else 1 << 30)


def check_request(checkpoint: Path, agent: str, out: str | Path) -> Path:
    """Validates ``--agent`` against the checkpoint's agents and ``--out`` (``.pt``); no Ray.

    Raises:
        ExperimentError: An agent the run does not have, or another suffix.
    """
    agents = checkpoint_agents(checkpoint)
    if agent not in agents:
        raise ExperimentError(f"export: --agent {agent!r} is not an agent of {checkpoint} "
                              f"(it has {agents})")
    out = Path(out)
    if out.suffix != ".pt":
        raise ExperimentError(f"export: --out must end in .pt, got {out.name!r}")
    return out


class DeployedAgent(nn.Module):
    """Agent i alone: its message and its deterministic action (traced into the file)."""

    def __init__(self, module: nn.Module, low: torch.Tensor, high: torch.Tensor, *,
                 normalize: bool, clip: bool) -> None:
        super().__init__()
        self.agent = module
        self.register_buffer("low", low)
        self.register_buffer("high", high)
        self.normalize, self.clip = normalize, clip

    def message(self, obs: torch.Tensor) -> torch.Tensor:
        """``z_i = omega_i(x_i)``: ``[B, S] -> [B, Z]``."""
        return self.agent.embed(obs)

    def forward(self, obs: torch.Tensor, z_j: torch.Tensor, e_ij: torch.Tensor,
                mask: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """``(action [B, A], z_i [B, Z])`` from the own obs and the K messages received."""
        from rllib_cohet.envs.actions import actions_for_env

        z_i = self.agent.embed(obs)
        h_i = self.agent.aggregate(z_i, z_j, e_ij, mask)  # Eq. 1
        dist_cls = self.agent.get_inference_action_dist_cls()
        a = dist_cls.from_logits(self.agent.pi(h_i)).to_deterministic().sample()
        return actions_for_env(a, self.low, self.high, normalize=self.normalize,
                               clip=self.clip), z_i


def load_agent_module(checkpoint: Path, agent: str) -> nn.Module:
    """Agent ``agent``'s RLModule from the checkpoint's learner state (no Ray needed)."""
    from ray.rllib.core.rl_module.rl_module import RLModule

    module = RLModule.from_checkpoint(str(checkpoint / MODULES_DIR / agent))
    if not (hasattr(module, "embed") and hasattr(module, "aggregate") and hasattr(module, "pi")):
        raise ExperimentError(
            f"export: {agent}'s module {type(module).__name__} has no embed / aggregate / pi "
            f"(a HetGPPO agent module); export supports the HetGPPO policy")
    return module.eval()


def _action_settings(checkpoint: Path) -> tuple[bool, bool]:
    """(normalize_actions, clip_actions) of the run (RLlib's defaults: True, False)."""
    import pickle

    from ray.rllib.algorithms.algorithm import Algorithm

    with open(checkpoint / Algorithm.CLASS_AND_CTOR_ARGS_FILE_NAME, "rb") as f:
        args, kwargs = pickle.load(f)["ctor_args_and_kwargs"]
    config = kwargs.get("config", args[0] if args else None)
    get = config.get if isinstance(config, dict) else lambda k, d: getattr(config, k, d)
    return bool(get("normalize_actions", True)), bool(get("clip_actions", False))


def export_agent(checkpoint: str | Path, agent: str, out: str | Path) -> Export:
    """Writes ``agent``'s policy from ``checkpoint`` as TorchScript to ``out`` (see module doc).

    Args:
        checkpoint: A checkpoint folder, or a folder with checkpoints below it (the newest).
        agent: The agent id (``agent_0``, ...).
        out: The ``.pt`` file to write.
    """
    from rllib_cohet.evaluate import find_checkpoint

    path = find_checkpoint(checkpoint)
    out = check_request(path, agent, out)
    module = load_agent_module(path, agent)
    layout = module.layout
    space = module.action_space
    normalize, clip = _action_settings(path)
    deployed = DeployedAgent(module, torch.as_tensor(space.low, dtype=torch.float32),
                             torch.as_tensor(space.high, dtype=torch.float32),
                             normalize=normalize, clip=clip).eval()
    B, K = 2, 3
    obs = torch.randn(B, layout.size)
    z_dim = deployed.message(obs).shape[-1]
    distance = bool(getattr(module, "edge_distance", False))
    edge_dim = edge_size(layout.pos_dim, layout.vel_dim, distance)
    example = (obs, torch.randn(B, K, z_dim), torch.randn(B, K, edge_dim),
               torch.tensor([[True, False, True], [False, False, False]]))
    with torch.no_grad():
        traced = torch.jit.trace_module(deployed, {"forward": example, "message": (obs,)},
                                        check_trace=False)
    meta = {
        "agent": agent,
        "signature": {
            "message": "obs [B, S] -> z_i [B, Z]",
            "forward": f"obs [B, S], z_j [B, K, Z], e_ij [B, K, {edge_dim}] = (p_j - p_i) || "
                       f"{'||p_j - p_i|| || ' if distance else ''}(v_j - v_i), mask [B, K] "
                       "bool -> action [B, A], z_i [B, Z]",
        },
        "obs_size": layout.size, "z_dim": int(z_dim), "edge_dim": edge_dim,
        "edge_distance": distance,
        "action_dim": int(space.shape[0]),
        "position": [layout.obs_dim, layout.obs_dim + layout.pos_dim],
        "velocity": [layout.obs_dim + layout.pos_dim, layout.size],
        "comm_radius": None if module.comm_radius is None else float(module.comm_radius),
        "action_low": space.low.tolist(), "action_high": space.high.tolist(),
        "normalize_actions": normalize, "clip_actions": clip,
        "checkpoint": path.name,
    }
    out.parent.mkdir(parents=True, exist_ok=True)
    traced.save(str(out), _extra_files={"meta.json": json.dumps(meta, indent=1)})
    return Export(out, agent, meta)
