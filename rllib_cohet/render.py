"""``rllib render``: a trained policy's episode as an animated GIF or an MP4, headless.

The checkpoint is restored as by ``rllib evaluate`` (its stored scenario, heterogeneity and
episode length), with one sub-env. Its local :class:`~rllib_cohet.envs.VmasEnvRunner` acts
deterministically (the policy's mean action, ``explore=False``), and VMAS draws every step
(``render(mode="rgb_array")``: pyglet, off-screen where there is no display). Pillow
writes the frames as a GIF (the default); an ``.mp4`` goes through the ffmpeg binary that the
``imageio-ffmpeg`` package bundles (``pip install 'rllib-cohet[video]'``), H.264 in yuv420p,
which every browser and player reads.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from rllib_cohet.settings import ExperimentError


@dataclass
class Rendering:
    """What :func:`render` wrote."""

    path: Path
    frames: int
    team_return: float
    size: tuple[int, int]


#: The formats ``rllib render`` writes, by suffix.
FORMATS = (".gif", ".mp4")


def check_output(out: str | Path) -> Path:
    """``out`` as a ``.gif`` or ``.mp4`` path; an MP4 needs ``imageio-ffmpeg`` installed.

    Raises:
        ExperimentError: Another suffix, or ``.mp4`` without imageio-ffmpeg (the message
            names the fix).
    """
    out = Path(out)
    suffix = out.suffix.lower()
    if suffix not in FORMATS:
        raise ExperimentError(f"render: --out must end in .gif or .mp4, got {out.name!r} "
                              f"(e.g. --out {out.with_suffix('.gif').name})")
    if suffix == ".mp4":
        try:
            import imageio_ffmpeg  # noqa: F401
        except ImportError:
            raise ExperimentError("render: --out .mp4 needs the imageio-ffmpeg package "
                                  "(pip install 'rllib-cohet[video]'), or use --out "
                                  f"{out.with_suffix('.gif').name}") from None
    return out


def write_gif(images: list, out: Path, fps: int) -> None:
    """Writes Pillow ``images`` as a looping GIF at ``fps`` frames per second."""
    images[0].save(out, save_all=True, append_images=images[1:], duration=int(1000 / fps),
                   loop=0, optimize=True)


def write_mp4(images: list, out: Path, fps: int) -> None:
    """Writes Pillow ``images`` (even width and height) as an H.264 MP4 through ffmpeg."""
    import imageio_ffmpeg

    writer = imageio_ffmpeg.write_frames(str(out), images[0].size, fps=fps,
                                         macro_block_size=2, ffmpeg_log_level="error")
    writer.send(None)  # starts ffmpeg
    try:
        for image in images:
            writer.send(np.ascontiguousarray(image.convert("RGB"), dtype=np.uint8))
    finally:
        writer.close()


def render(checkpoint: str | Path, out: str | Path, *, max_steps: int | None = None,
           fps: int = 20, seed: int = 0, size: int = 400) -> Rendering:
    """Renders one deterministic episode of ``checkpoint`` into ``out`` (Ray running).

    Args:
        checkpoint: A checkpoint folder, or a folder with checkpoints below it (the newest).
        out: The ``.gif`` or ``.mp4`` to write.
        max_steps: Steps to draw (default: the episode length the run was trained with).
        fps: Frames per second of the animation.
        seed: Seed of the episode's initial state.
        size: Width and height in pixels (VMAS draws 700 x 700); an MP4 rounds it down to
            an even number (yuv420p halves the chroma planes).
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
            _, to_env, _ = runner.act(obs, explore=False, random_actions=False, t=t)
            obs, rewards, terminated, truncated = batch.step(to_env)
            team_return += float(rewards[0].sum())
            frames.append(batch.env.render(mode="rgb_array", env_index=0))
            if bool(terminated[0] | truncated[0]):
                break
    finally:
        algo.stop()
    mp4 = out.suffix.lower() == ".mp4"
    if mp4:
        size -= size % 2
    images = [Image.fromarray(np.ascontiguousarray(f, dtype=np.uint8)).resize(
        (size, size), Image.Resampling.LANCZOS) for f in frames]
    out.parent.mkdir(parents=True, exist_ok=True)
    (write_mp4 if mp4 else write_gif)(images, out, fps)
    return Rendering(out, len(images), team_return, images[0].size)
