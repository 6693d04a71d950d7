"""``rllib evaluate --shift`` and ``rllib plot --shift`` on one tiny trained checkpoint."""

from __future__ import annotations

import csv
import math

import pytest

import rllib_cohet.ray_start
from rllib_cohet import cli
from rllib_cohet.config import build_ppo_config
from rllib_cohet.shift import CheckpointFacts, parse_shift

#: The smoke run's settings (configs/smoke.yaml): CoHet_team on HetGPPO, 4 agents.
SMOKE = {"max_steps": 50, "num_envs_per_env_runner": 4, "train_batch_size_per_learner": 200,
         "minibatch_size": 200, "num_epochs": 1, "dynamics_hidden": 32,
         "model_config": {"hidden": [32], "z_dim": 16, "h_dim": 16}, "seed": 0}


@pytest.fixture(scope="module")
def checkpoint(ray_session, tmp_path_factory):
    """One training iteration of the smoke run, saved."""
    algo = build_ppo_config("navigation", "cohet_team", **SMOKE).build_algo()
    algo.train()
    path = tmp_path_factory.mktemp("smoke") / "checkpoint_000000"
    algo.save_to_path(str(path))
    algo.stop()
    return path


def _no_ray(monkeypatch):
    def ray_must_not_start(*args, **kwargs):
        raise AssertionError("Ray was started for a bad input")

    monkeypatch.setattr(rllib_cohet.ray_start, "init_ray", ray_must_not_start)


@pytest.mark.parametrize("shift, expected", [
    ("obs_noise=-1@agent_0", "--shift obs_noise=-1@agent_0: the obs_noise std must be a "
                             "finite number >= 0, got '-1'"),
    ("obs_noise=0.1@agent_7", "no agent 'agent_7' to add noise to; valid: ['agent_0', "
                              "'agent_1', 'agent_2', 'agent_3', 'all']"),
    ("obs_noise=0.1", "obs_noise values are <std>@<agent_id|all>"),
    ("drop=agent_9", "--shift drop=agent_9: no agent 'agent_9' in this checkpoint; valid: "
                     "['agent_0', 'agent_1', 'agent_2', 'agent_3']"),
    ("comm_radius=0", "comm_radius must be a finite number > 0, got '0'"),
    ("noise=0.1", "unknown shift key 'noise'; valid: ['obs_noise', 'comm_radius', 'drop', "
                  "'environment.scenario_kwargs.<key>']"),
    ("environment.scenario_kwargs.lidar_rnge=0.2", "Unknown kwarg 'lidar_rnge' for scenario "
                                                  "'navigation'. Did you mean 'lidar_range'?"),
    ("drop", "expected KEY=VALUE[,VALUE...]"),
    ("drop=", "an empty value"),
])
def test_bad_shift_exits_2_before_ray(checkpoint, shift, expected, capsys, monkeypatch):
    _no_ray(monkeypatch)
    assert cli.main(["evaluate", str(checkpoint), "--shift", shift]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rllib: error: ")
    assert expected in err[0]


def test_comm_radius_needs_a_communicating_policy():
    facts = CheckpointFacts(["agent_0", "agent_1"], "navigation", communicates=False)
    with pytest.raises(ValueError, match="do not communicate"):
        parse_shift("comm_radius=0.3", facts)
    (s,) = parse_shift("scenario_kwargs.lidar_range=0.2", facts)
    assert (s.key, s.kwarg, s.value, s.x) == ("environment.scenario_kwargs.lidar_range",
                                              "lidar_range", 0.2, 0.2)
    noise = parse_shift("obs_noise=0.5@all,0@agent_1", facts)
    assert [n.value for n in noise] == [(0.5, ["agent_0", "agent_1"]), (0.0, ["agent_1"])]


def test_evaluate_shift_every_kind_and_plot(checkpoint, tmp_path, capsys):
    table = tmp_path / "shift.csv"
    assert cli.main(["evaluate", str(checkpoint), "--episodes", "4",
                     "--shift", "obs_noise=0@all,2.0@agent_0", "--shift", "comm_radius=0.05",
                     "--shift", "drop=agent_1",
                     "--shift", "environment.scenario_kwargs.agent_radius=0.2",
                     "--shift-csv", str(table)]) == 0
    out = capsys.readouterr().out
    assert f"wrote {table}" in out
    with table.open() as f:
        rows = list(csv.DictReader(f))
    assert [(r["shift"], r["value"]) for r in rows] == [
        ("obs_noise", "0@all"), ("obs_noise", "2.0@agent_0"), ("comm_radius", "0.05"),
        ("drop", "agent_1"), ("environment.scenario_kwargs.agent_radius", "0.2")]
    assert all(r["episodes"] == "4" and r["run"] == checkpoint.parent.name for r in rows)
    means = [float(r["team_return_mean"]) for r in rows]
    for r in rows:
        lo, mean, hi = (float(r[k]) for k in ("team_return_ci95_low", "team_return_mean",
                                              "team_return_ci95_high"))
        assert lo <= mean <= hi
        assert math.isclose(float(r["agent_return_mean"]), mean / 4)
        assert float(r["snd"]) > 0  # four unshared agents behave differently
    # Noise 0 is the unshifted evaluation (same restored env seeds, deterministic actions).
    assert cli.main(["evaluate", str(checkpoint), "--episodes", "4"]) == 0
    plain = capsys.readouterr().out
    team = next(line for line in plain.splitlines() if "team (sum)" in line)
    assert math.isclose(float(team.split("return")[1].split("+-")[0]), means[0], abs_tol=1e-3)
    assert "SND (System Neural Diversity)" in plain
    # The other shifts change what the team does.
    assert all(m != means[0] for m in means[1:])

    assert cli.main(["plot", "--shift", str(table), "--out", str(tmp_path / "plots")]) == 0
    written = sorted(p.name for p in (tmp_path / "plots").iterdir())
    assert written == ["shift_comm_radius.png", "shift_drop.png",
                       "shift_environment_scenario_kwargs_agent_radius.png",
                       "shift_obs_noise.png"]
    assert all((tmp_path / "plots" / name).stat().st_size > 1000 for name in written)
