"""Tune trial folders written by hand (progress.csv + params.json) for the run-reading tests."""

from __future__ import annotations

import csv
import json
from pathlib import Path

from rllib_cohet.runs import AGENT_RETURN, DYNAMICS_LOSS, ENV_STEPS, INTRINSIC_REWARD, TEAM_RETURN


def write_trial(folder: Path, variant: str, seed: int, team: list[float],
                r_int: tuple[list[float], list[float]] | None = None,
                scenario: str = "sampling") -> Path:
    """A Tune trial folder: 2 agents, one row per iteration, 6000 env steps each."""
    folder.mkdir(parents=True)
    names = ["training_iteration", ENV_STEPS, TEAM_RETURN, AGENT_RETURN]
    if r_int:
        names += [f"learners/agent_{k}/{INTRINSIC_REWARD}" for k in (0, 1)]
        names += [f"learners/agent_0/{DYNAMICS_LOSS}", "learners/__all_modules__/x"]
    with (folder / "progress.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(names)
        for i, t in enumerate(team):
            row = [i + 1, 6000 * (i + 1), "" if t != t else t, "" if t != t else t / 2]
            if r_int:
                row += [r_int[0][i], r_int[1][i], 1.0 / (i + 1), 99.0]
            w.writerow(row)
    params = {
        "seed": seed,
        "env_config": {"scenario": scenario},
        "policies": {"agent_0": [None] * 4, "agent_1": [None] * 4},
        "learner_config_dict": {"rllib_cohet": {"variant": variant, "policy": "hetgppo"}},
    }
    (folder / "params.json").write_text(json.dumps(params))
    return folder
