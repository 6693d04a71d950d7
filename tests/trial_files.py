"""Tune trial folders written by hand, as Tune writes them, for the run-reading tests.

``result.json`` gets one nested result per iteration; RLlib leaves the episode metrics out of
a result in which no episode ended (a NaN below). ``progress.csv`` gets only the columns of
the first result, as Tune's CSV logger does.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path

from rllib_cohet.runs import (
    AGENT_RETURN,
    DYNAMICS_LOSS,
    ENV_STEPS,
    INTRINSIC_REWARD,
    INTRINSIC_REWARD_ADDED,
    TEAM_RETURN,
)

#: beta of the hand-written CoHet trials: the added term is beta * r_int (plain mode).
BETA = 0.05


def _result(i: int, team: float, r_int: tuple[list[float], list[float]] | None) -> dict:
    result: dict = {"training_iteration": i + 1, ENV_STEPS: 6000 * (i + 1),
                    "config": {"lr": 1.0}, "env_runners": {"num_episodes": 0}}
    if team == team:
        result["env_runners"].update({TEAM_RETURN.split("/")[1]: team,
                                      AGENT_RETURN.split("/")[1]: team / 2})
    if r_int:
        result["learners"] = {
            "agent_0": {INTRINSIC_REWARD: r_int[0][i], INTRINSIC_REWARD_ADDED: BETA * r_int[0][i],
                        DYNAMICS_LOSS: 1.0 / (i + 1)},
            "agent_1": {INTRINSIC_REWARD: r_int[1][i],
                        INTRINSIC_REWARD_ADDED: BETA * r_int[1][i]},
            "__all_modules__": {"x": 99.0},
        }
        for k in (0, 1):  # a NaN r_int: the agent logged nothing that iteration
            if r_int[k][i] != r_int[k][i]:
                del result["learners"][f"agent_{k}"][INTRINSIC_REWARD]
                del result["learners"][f"agent_{k}"][INTRINSIC_REWARD_ADDED]
    return result


def _flat(result: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in result.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}/"))
        else:
            out[f"{prefix}{k}"] = v
    return out


def write_trial(folder: Path, variant: str, seed: int, team: list[float],
                r_int: tuple[list[float], list[float]] | None = None,
                scenario: str = "sampling") -> Path:
    """A Tune trial folder: 2 agents, one result per iteration, 6000 env steps each.

    A CoHet trial (``r_int`` given) also logs the added term ``BETA * r_int``.
    """
    folder.mkdir(parents=True)
    results = [_result(i, t, r_int) for i, t in enumerate(team)]
    (folder / "result.json").write_text("".join(json.dumps(r) + "\n" for r in results))
    flat = [_flat(r) for r in results]
    with (folder / "progress.csv").open("w", newline="") as f:
        writer = csv.DictWriter(f, fieldnames=list(flat[0]), extrasaction="ignore")
        writer.writeheader()
        writer.writerows(flat)
    params = {
        "seed": seed,
        "env_config": {"scenario": scenario},
        "policies": {"agent_0": [None] * 4, "agent_1": [None] * 4},
        "learner_config_dict": {"rllib_cohet": {"variant": variant, "policy": "hetgppo"}},
    }
    if r_int:
        params["learner_config_dict"]["cohet"] = {"beta": BETA, "beta_mode": "plain"}
    (folder / "params.json").write_text(json.dumps(params))
    return folder
