"""``rllib render``: a trained policy's episode as an animated GIF, headless.

The checkpoint is restored as by ``rllib evaluate`` (its stored scenario, heterogeneity and
episode length), with one sub-env. Its local :class:`~rllib_cohet.envs.VmasEnvRunner` acts
deterministically (the policy's mean action, ``explore=False``), and VMAS draws every step
(``render(mode="rgb_array")``: pyglet, off-screen where there is no display). Pillow
writes the frames as a GIF.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rllib_cohet.experiment import ExperimentError


@dataclass
class Rendering:
    """What :func:`render` wrote."""

    path: Path
    frames: int
    team_return: float
    size: tuple[int, int]


def check_output(out: str | Path) -> Path:
    """``out`` as a ``.gif`` path whose folder exists or can be made.

    Raises:
        ExperimentError: Another suffix (the message names the fix).
    """
    out = Path(out)
    if out.suffix.lower() != ".gif":
        raise ExperimentError(f"render: --out must end in .gif, got {out.name!r} "
                              f"(e.g. --out {out.with_suffix('.gif').name})")
    return out


def render(checkpoint: str | Path, out: str | Path, *, max_steps: int | None = None,
           fps: int = 20, seed: int = 0, size: int = 400) -> Rendering:
    """Renders one deterministic episode of ``checkpoint`` into the GIF ``out`` (Ray running).

    Args:
        checkpoint: A checkpoint folder, or a folder with checkpoints below it (the newest).
        out: The ``.gif`` to write.
        max_steps: Steps to draw (default: the episode length the run was trained with).
        fps: Frames per second of the animation.
        seed: Seed of the episode's initial state.
        size: Width and height of the GIF in pixels (VMAS draws 700 x 700).
    """
    from PIL import Image

    from rllib_cohet.envs.vmas_env_runner import VmasEnvRunner
    from rllib_cohet.evaluate import find_checkpoint, restore_for_rollouts

    out = check_output(out)
    algo = restore_for_rollouts(find_checkpoint(checkpoint), num_envs=1)
    try:
        runner = algo.env_runner
        if not isinstance(runner, VmasEnvRunner):
            raise ExperimentError("render: needs a run with env_runner 'batched' (the default)")
        batch = runner.env.batch
        steps = max_steps or batch.config.max_steps
        obs = batch.reset(seed=seed)
        frames = [batch.env.render(mode="rgb_array", env_index=0)]
        team_return = 0.0
        for t in range(steps):
            # The runner's own acting step (this package's VmasEnvRunner): one joint forward,
            # the deterministic action, mapped to the env's action bounds.
            _, to_env, _ = runner._act(obs, explore=False, random_actions=False, t=t)
            obs, rewards, terminated, truncated = batch.step(to_env)
            team_return += float(rewards[0].sum())
            frames.append(batch.env.render(mode="rgb_array", env_index=0))
            if bool(terminated[0] | truncated[0]):
                break
    finally:
        algo.stop()
    images = [Image.fromarray(np.ascontiguousarray(f, dtype=np.uint8)).resize(
        (size, size), Image.Resampling.LANCZOS) for f in frames]
    out.parent.mkdir(parents=True, exist_ok=True)
    images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 / fps),
                   loop=0, optimize=True)
    return Rendering(out, len(images), team_return, images[0].size)
