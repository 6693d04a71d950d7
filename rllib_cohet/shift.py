"""Evaluation under shift: a trained team's return when one thing about its world changes.

``rllib evaluate RUN --shift KEY=VALUE[,VALUE...]`` evaluates the checkpoint once per value
(each on a freshly restored algorithm) and reports, per value, the team return's mean with a
95% interval over the episodes (Student's t) and the team's SND
(:mod:`rllib_cohet.diversity`). The keys:

``obs_noise=<std>@<agent_id|all>``
    Gaussian noise ``N(0, std^2)`` added to the chosen agents' observations, independently
    per entry and step (HetGPPO's resilience test). It perturbs the scenario's own
    observation ``o_i``, what the agent senses; the noise-free position and velocity the
    env appends (:class:`~rllib_cohet.envs.obs_layout.ObsLayout`), which place the agent in
    the communication graph, stay exact.
``comm_radius=<r>``
    The GNN's neighbourhood radius (the agents that exchange messages) set to ``r``. CoHet's
    neighbourhoods use the same radius but only enter the intrinsic reward, which is not
    part of an evaluation's return.
``drop=<agent_id>``
    The agent acts zero (its Gaussian's mean is set to 0: the centre of VMAS's symmetric
    action box) and sends no messages (its position in the communication graph is moved out
    of every radius, so it has no edges); it stays in the scenario as a body.
``environment.scenario_kwargs.<key>=<value>`` (or ``scenario_kwargs.<key>``)
    Any kwarg the scenario reads (e.g. ``lidar_range``, ``agent_u_multiplier``), values as
    YAML; the env is rebuilt with it.

The SND of each row is that of the policies on the states of that row's episodes (the true
observations; for ``comm_radius`` with the shifted neighbourhoods). Every shift is checked
against the checkpoint (its agents, its scenario's kwargs, whether it communicates) before
Ray starts: :func:`parse_shift` raises :class:`~rllib_cohet.settings.ExperimentError`.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from rllib_cohet.settings import ExperimentError

#: The shift keys besides ``environment.scenario_kwargs.<key>``.
SHIFT_KEYS: tuple[str, ...] = ("obs_noise", "comm_radius", "drop")
#: The prefixes of a scenario-kwarg shift.
KWARG_PREFIXES: tuple[str, ...] = ("environment.scenario_kwargs.", "scenario_kwargs.")
#: Where a dropped agent is moved in the communication graph (out of every radius).
FAR = 1.0e6
#: The CSV columns of :func:`write_csv`, one row per shift value.
CSV_COLUMNS = ("run", "shift", "value", "x", "episodes", "team_return_mean", "team_return_ci95_low",
               "team_return_ci95_high", "agent_return_mean", "snd")


@dataclass(frozen=True)
class Shift:
    """One shifted setting.

    Attributes:
        key: ``obs_noise``, ``comm_radius``, ``drop`` or ``environment.scenario_kwargs.<k>``.
        text: The value as given (``0.1@agent_0``).
        value: The parsed value: ``(std, [agent ids])``, a radius, an agent id, or the
            scenario kwarg's value.
        x: The number plotted for this value (the std, the radius; the kwarg if a number;
            the agent's index for ``drop``).
    """

    key: str
    text: str
    value: Any
    x: float

    @property
    def kwarg(self) -> str | None:
        """The scenario kwarg this shift sets (``None`` for the other keys)."""
        for prefix in KWARG_PREFIXES:
            if self.key.startswith(prefix):
                return self.key[len(prefix):]
        return None


@dataclass(frozen=True)
class CheckpointFacts:
    """What :func:`parse_shift` checks a shift against, read from the checkpoint (no Ray)."""

    agents: list[str]
    scenario: str
    communicates: bool


def _bad(spec: str, why: str) -> ExperimentError:
    return ExperimentError(f"--shift {spec}: {why}")


def _number(spec: str, text: str, what: str, lo_ok) -> float:
    try:
        v = float(text)
    except ValueError:
        raise _bad(spec, f"{what} must be a number, got {text!r}") from None
    if not (math.isfinite(v) and lo_ok(v)):
        raise _bad(spec, f"{what} must be a finite number {lo_ok.__doc__}, got {text!r}")
    return v


def _nonnegative(v: float) -> bool:
    """>= 0"""
    return v >= 0


def _positive(v: float) -> bool:
    """> 0"""
    return v > 0


def parse_shift(spec: str, facts: CheckpointFacts) -> list[Shift]:
    """``KEY=VALUE[,VALUE...]`` -> one :class:`Shift` per value, checked.

    Raises:
        ExperimentError: An unknown key, a missing value, a bad number or agent id, a kwarg
            the scenario does not read, or ``comm_radius`` on a policy without messages;
            the message names the key and the valid choices.
    """
    key, eq, values = spec.partition("=")
    key = key.strip()
    valid = [*SHIFT_KEYS, "environment.scenario_kwargs.<key>"]
    if not eq or not key:
        raise _bad(spec, f"expected KEY=VALUE[,VALUE...] with KEY one of {valid}")
    texts = [v.strip() for v in values.split(",")]
    if not values.strip() or any(not t for t in texts):
        raise _bad(spec, "an empty value; give KEY=VALUE[,VALUE...]")
    agents = facts.agents
    out = []
    if key == "obs_noise":
        targets = [*agents, "all"]
        for t in texts:
            std_text, at, who = t.partition("@")
            if not at:
                raise _bad(spec, f"obs_noise values are <std>@<agent_id|all>, got {t!r}")
            std = _number(spec, std_text, "the obs_noise std", _nonnegative)
            if who not in targets:
                raise _bad(spec, f"no agent {who!r} to add noise to; valid: {targets}")
            out.append(Shift(key, t, (std, list(agents) if who == "all" else [who]), std))
    elif key == "comm_radius":
        if not facts.communicates:
            raise _bad(spec, "this checkpoint's agents do not communicate (no comm_radius); "
                       f"valid keys here: {[k for k in valid if k != 'comm_radius']}")
        out = [Shift(key, t, r, r) for t in texts
               for r in [_number(spec, t, "comm_radius", _positive)]]
    elif key == "drop":
        for t in texts:
            if t not in agents:
                raise _bad(spec, f"no agent {t!r} in this checkpoint; valid: {agents}")
            out.append(Shift(key, t, t, float(agents.index(t))))
    elif key.startswith(KWARG_PREFIXES):
        import yaml

        from rllib_cohet.envs.scenarios import check_scenario_kwargs

        kwarg = next(key[len(p):] for p in KWARG_PREFIXES if key.startswith(p))
        try:
            check_scenario_kwargs(facts.scenario, {kwarg: None})
        except ValueError as e:
            raise _bad(spec, str(e)) from None
        for t in texts:
            v = yaml.safe_load(t)
            x = float(v) if isinstance(v, int | float) and not isinstance(v, bool) else math.nan
            out.append(Shift(f"environment.scenario_kwargs.{kwarg}", t, v, x))
    else:
        raise _bad(spec, f"unknown shift key {key!r}; valid: {valid}")
    return out


def checkpoint_facts(checkpoint: Path) -> CheckpointFacts:
    """The agents, scenario and communication of ``checkpoint``'s stored config (no Ray)."""
    import logging

    from rllib_cohet.evaluate import stored_config
    from rllib_cohet.export import checkpoint_agents

    logging.disable(logging.WARNING)  # unpickling imports RLlib: its deprecation notices
    try:  # would precede the one line of a bad --shift
        config = stored_config(checkpoint)  # an AlgorithmConfig, or its to_dict()
    finally:
        logging.disable(logging.NOTSET)

    def field(name: str) -> Any:
        return config.get(name) if isinstance(config, dict) else getattr(config, name, None)

    env_config = dict(field("env_config") or {})
    specs = getattr(field("_rl_module_spec"), "rl_module_specs", None) or {}
    agents = checkpoint_agents(checkpoint)
    communicates = any("comm_radius" in (getattr(specs.get(a), "model_config", None) or {})
                       for a in agents)
    return CheckpointFacts(agents, str(env_config.get("scenario", "?")), communicates)


def install_shift(module: Any, shift: Shift, seed: int = 0) -> None:
    """Makes ``module`` (an EnvRunner's MultiRLModule) act under ``shift``.

    Wraps the module's ``_forward_inference`` (what a deterministic rollout calls): noise on
    the chosen agents' observations, or the dropped agent's graph position moved away and
    its action mean zeroed; ``comm_radius`` sets the module's radius. Scenario kwargs are
    not the module's (see :func:`shifted_env_config`).
    """
    import torch
    from ray.rllib.core.columns import Columns

    if shift.key == "comm_radius":
        module.comm_radius = float(shift.value)
        return
    if shift.key not in ("obs_noise", "drop"):
        return
    layout = getattr(module, "layout", None)
    inner = module._forward_inference
    generator = torch.Generator().manual_seed(seed)

    def forward(batch: dict[str, Any], **kwargs: Any) -> dict[str, Any]:
        batch = {mid: dict(b) for mid, b in batch.items()}
        if shift.key == "obs_noise":
            std, targets = shift.value
            for aid in targets:
                obs = batch[aid][Columns.OBS]
                noise = torch.randn(obs.shape, generator=generator) * std
                if layout is not None:  # o_i only; the appended p_i, v_i stay exact
                    noise[..., layout.obs_dim:] = 0
                batch[aid][Columns.OBS] = obs + noise.to(obs.device, obs.dtype)
        elif layout is not None:  # drop: out of every neighbourhood (no messages either way)
            obs = batch[shift.value][Columns.OBS].clone()
            obs[..., layout.obs_dim: layout.obs_dim + layout.pos_dim] = FAR
            batch[shift.value][Columns.OBS] = obs
        out = inner(batch, **kwargs)
        if shift.key == "drop":
            aid = shift.value
            inputs = out[aid][Columns.ACTION_DIST_INPUTS].clone()
            inputs[..., : inputs.shape[-1] // 2] = 0  # the Gaussian's mean: zero action
            out[aid] = {**out[aid], Columns.ACTION_DIST_INPUTS: inputs}
        return out

    module._forward_inference = forward


def shifted_env_config(env_config: dict[str, Any], shift: Shift) -> dict[str, Any]:
    """``env_config`` with the shift's scenario kwarg set (unchanged for the other keys)."""
    if shift.kwarg is None:
        return env_config
    kwargs = {**(env_config.get("scenario_kwargs") or {}), shift.kwarg: shift.value}
    return {**env_config, "scenario_kwargs": kwargs}


def interval95(x: Sequence[float]) -> tuple[float, float, float]:
    """(mean, low, high): Student's t 95% interval of the mean (``nan`` bounds for n < 2)."""
    from scipy import stats

    x = np.asarray(x, dtype=float)
    mean = float(x.mean())
    if len(x) < 2:
        return mean, math.nan, math.nan
    half = float(stats.t.ppf(0.975, len(x) - 1) * x.std(ddof=1) / math.sqrt(len(x)))
    return mean, mean - half, mean + half


@dataclass(frozen=True)
class ShiftRow:
    """One shift value's evaluation."""

    run: str
    shift: Shift
    team_returns: list[float]
    n_agents: int
    snd: float

    def as_dict(self) -> dict[str, Any]:
        mean, low, high = interval95(self.team_returns)
        return {"run": self.run, "shift": self.shift.key, "value": self.shift.text,
                "x": self.shift.x, "episodes": len(self.team_returns), "team_return_mean": mean,
                "team_return_ci95_low": low, "team_return_ci95_high": high,
                "agent_return_mean": mean / self.n_agents, "snd": self.snd}


def evaluate_shift(checkpoint: str | Path, shifts: Sequence[Shift],
                   episodes: int = 10) -> list[ShiftRow]:
    """One row per shift: ``episodes`` deterministic episodes of a freshly restored
    algorithm under it (Ray initialised)."""
    from rllib_cohet.evaluate import find_checkpoint, restore_for_rollouts, team_snd

    path = find_checkpoint(checkpoint)
    rows = []
    for shift in shifts:
        algo = restore_for_rollouts(path, env_config=lambda c, s=shift: shifted_env_config(c, s))
        try:
            runner = algo.env_runner
            install_shift(runner.module, shift)
            done: list = []
            while len(done) < episodes:
                done += runner.sample(num_episodes=episodes - len(done), explore=False)
            done = done[:episodes]
            agents = sorted(done[0].agent_episodes)
            team = [float(sum(ep.agent_episodes[a].get_return() for a in agents)) for ep in done]
            snd, _ = team_snd(runner.module, done)
            rows.append(ShiftRow(_run_label(path), shift, team, len(agents), snd))
        finally:
            algo.stop()
    return rows


def _run_label(checkpoint: Path) -> str:
    """The trial folder's name (the checkpoint's parent), else the checkpoint's."""
    return (checkpoint.parent if checkpoint.name.startswith("checkpoint_") else checkpoint).name


def report(rows: Sequence[ShiftRow]) -> str:
    """The rows as a small table."""
    lines = [f"{'shift':<32} {'value':>14} {'eps':>4} {'team return':>12} "
             f"{'95% interval':>22} {'SND':>8}"]
    for row in rows:
        d = row.as_dict()
        lines.append(
            f"{d['shift']:<32} {d['value']:>14} {d['episodes']:>4d} "
            f"{d['team_return_mean']:12.4f} [{d['team_return_ci95_low']:9.4f}, "
            f"{d['team_return_ci95_high']:9.4f}] {d['snd']:8.4f}")
    return "\n".join(lines)


def write_csv(rows: Sequence[ShiftRow], path: str | Path) -> Path:
    """Writes :data:`CSV_COLUMNS`, one row per shift value."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=CSV_COLUMNS)
        writer.writeheader()
        for row in rows:
            writer.writerow(row.as_dict())
    return path


def read_csv(path: str | Path) -> list[dict[str, str]]:
    """The rows :func:`write_csv` wrote.

    Raises:
        ExperimentError: Not such a file.
    """
    path = Path(path)
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        raise ExperimentError(f"plot --shift: cannot read {path}: {e.strerror}") from None
    if not rows or set(CSV_COLUMNS) - set(rows[0]):
        raise ExperimentError(f"plot --shift: {path} is not a CSV of rllib evaluate --shift "
                              f"(columns {list(CSV_COLUMNS)})")
    return rows
