"""Reading runs back (runs.py), learning-curve figures (plots.py) and the beta-search table.

Trial folders are written here in Tune's format (progress.csv + params.json) with values
chosen so that every figure can be checked by hand.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from trial_files import write_trial

from rllib_cohet.beta_search import BetaResult, check_betas, param_space, summary, write_csv
from rllib_cohet.plots import plot_learning_curves, plot_metric, seed_band
from rllib_cohet.runs import (
    AGENT_RETURN,
    DYNAMICS_LOSS,
    INTRINSIC_REWARD,
    INTRINSIC_REWARD_ADDED,
    ITERATION,
    TEAM_RETURN,
    find_runs,
    read_run,
)
from rllib_cohet.settings import ExperimentError

NAN = math.nan
ROOT = Path(__file__).resolve().parent.parent


def test_read_run_labels_and_final_values(tmp_path: Path):
    trial = write_trial(tmp_path / "exp" / "t0", "cohet_team", 3,
                        [NAN, 1.0, NAN, 2.0, 4.0, NAN, 9.0],
                        ([-1.0, -0.5, NAN, -0.2, -0.2, -0.1, -0.1],
                         [-3.0, -0.5, NAN, NAN, -0.4, -0.1, -0.3]))
    run = read_run(trial)
    assert (run.experiment, run.scenario, run.variant, run.seed, run.n_agents) == (
        "exp", "sampling", "cohet_team", 3, 2)
    assert run.iterations == 7 and run.label == "cohet_team seed 3"
    # Final = mean of the last three finite values: (2 + 4 + 9) / 3; agent = team / 2.
    assert run.final(TEAM_RETURN) == pytest.approx(5.0)
    assert run.final(AGENT_RETURN) == pytest.approx(2.5)
    assert run.final(TEAM_RETURN, last=1) == 9.0
    # Agent mean of r_int per row, ignoring an agent's NaN; all-NaN rows stay NaN.
    r_int = run.metric(INTRINSIC_REWARD)
    np.testing.assert_allclose(r_int, [-2.0, -0.5, NAN, -0.2, -0.3, -0.1, -0.2])
    assert run.final(INTRINSIC_REWARD) == pytest.approx((-0.3 - 0.1 - 0.2) / 3)
    # The added term (here beta * r_int).
    np.testing.assert_allclose(run.metric(INTRINSIC_REWARD_ADDED), 0.05 * r_int)
    assert run.cohet == {"beta": 0.05, "beta_mode": "plain"}
    # Only agent_0 logs a dynamics loss here; __all_modules__ is not an agent.
    np.testing.assert_allclose(run.metric(DYNAMICS_LOSS), 1.0 / np.arange(1, 8))
    assert "config/lr" not in run.columns


def test_returns_come_from_result_json_where_progress_csv_lacks_them(tmp_path: Path):
    """Tune fixes progress.csv's columns at iteration 1, before any episode has ended."""
    trial = write_trial(tmp_path / "e" / "t", "hetgppo", 0, [NAN, 4.0, NAN, 6.0])
    with (trial / "progress.csv").open() as f:
        assert TEAM_RETURN not in next(csv.reader(f))
    np.testing.assert_allclose(read_run(trial).metric(TEAM_RETURN), [NAN, 4.0, NAN, 6.0])
    (trial / "result.json").unlink()  # the fallback: progress.csv, as far as it goes
    fallback = read_run(trial)
    assert fallback.iterations == 4 and np.isnan(fallback.metric(TEAM_RETURN)).all()


def test_a_resumed_trials_redone_iterations_count_once_with_their_later_row(tmp_path: Path):
    """Killed after 3 iterations, resumed from iteration 2's checkpoint: Tune appends 3, 4."""
    trial = write_trial(tmp_path / "e" / "t", "hetgppo", 0, [1.0, 2.0, 3.0])
    resumed = write_trial(tmp_path / "e" / "r", "hetgppo", 0, [1.0, 2.0, 30.0, 40.0])
    for name, first in (("result.json", 2), ("progress.csv", 3)):  # iteration 3's line
        lines = (resumed / name).read_text().splitlines(keepends=True)
        with (trial / name).open("a") as f:
            f.writelines(lines[first:])
    run = read_run(trial)
    np.testing.assert_array_equal(run.columns[ITERATION], [1, 2, 3, 4])
    np.testing.assert_allclose(run.metric(TEAM_RETURN), [1.0, 2.0, 30.0, 40.0])
    (trial / "result.json").unlink()  # the progress.csv fallback does the same
    np.testing.assert_array_equal(read_run(trial).columns[ITERATION], [1, 2, 3, 4])


def test_missing_metric_is_nan_and_missing_folders_are_errors(tmp_path: Path):
    run = read_run(write_trial(tmp_path / "e" / "t", "hetgppo", 0, [1.0, 2.0]))
    assert np.isnan(run.metric(INTRINSIC_REWARD)).all()
    assert math.isnan(run.final(INTRINSIC_REWARD))
    with pytest.raises(FileNotFoundError, match="no result.json or progress.csv"):
        read_run(tmp_path / "e")
    (tmp_path / "empty").mkdir()
    with pytest.raises(FileNotFoundError, match="no Tune trial"):
        find_runs([tmp_path / "empty"])
    with pytest.raises(FileNotFoundError, match="does not exist"):
        find_runs([tmp_path / "nope"])


def test_find_runs_walks_experiments_sorted(tmp_path: Path):
    write_trial(tmp_path / "b" / "t1", "hetgppo", 1, [1.0])
    write_trial(tmp_path / "a" / "t0", "cohet_self", 0, [1.0])
    write_trial(tmp_path / "b" / "t0", "hetgppo", 0, [1.0])
    runs = find_runs([tmp_path])
    assert [(r.variant, r.seed) for r in runs] == [
        ("cohet_self", 0), ("hetgppo", 0), ("hetgppo", 1)]
    assert len(find_runs([tmp_path / "b" / "t1"])) == 1


def test_seed_band_is_the_rowwise_mean_and_std(tmp_path: Path):
    a = read_run(write_trial(tmp_path / "e" / "s0", "hetgppo", 0, [NAN, 1.0, 3.0, 5.0]))
    b = read_run(write_trial(tmp_path / "e" / "s1", "hetgppo", 1, [NAN, 3.0, NAN]))
    x, mean, std = seed_band([a, b], TEAM_RETURN)
    # Rows both runs reached: 3. Row 1 all-NaN: dropped; row 3 only a's 3.0.
    np.testing.assert_allclose(x, [12000, 18000])
    np.testing.assert_allclose(mean, [2.0, 3.0])
    np.testing.assert_allclose(std, [1.0, 0.0])
    assert [len(v) for v in seed_band([], TEAM_RETURN)] == [0, 0, 0]


def test_plots_write_one_png_per_metric_with_data(tmp_path: Path):
    write_trial(tmp_path / "r" / "h0", "hetgppo", 0, [NAN, 1.0, 2.0])
    write_trial(tmp_path / "r" / "h1", "hetgppo", 1, [NAN, 2.0, 2.5])
    runs = find_runs([tmp_path / "r"])
    out = plot_learning_curves(runs, tmp_path / "png", mean_over_seeds=True)
    assert [p.name for p in out] == ["sampling_team_return.png"]  # HetGPPO logs no r_int
    assert out[0].stat().st_size > 5_000
    assert plot_metric(runs, INTRINSIC_REWARD, tmp_path / "none.png") is None
    assert not (tmp_path / "none.png").exists()
    write_trial(tmp_path / "r" / "c0", "cohet_team", 0, [NAN, 1.0, 2.0],
                ([-1.0, -0.5, -0.4], [-1.0, -0.5, -0.4]))
    out = plot_learning_curves(find_runs([tmp_path / "r"]), tmp_path / "png2")
    assert sorted(p.name for p in out) == ["sampling_dynamics_loss.png",
                                           "sampling_intrinsic_reward.png",
                                           "sampling_team_return.png"]


# ---------------------------------------------------------------- beta search


def test_check_betas_names_the_bad_value():
    assert check_betas([0, 0.05]) == [0.0, 0.05]
    for bad, match in (([], "at least one"), ([0.1, -0.5], "-0.5"),
                       ([math.inf], "inf"), ([0.1, 0.1], "repeated")):
        with pytest.raises(ExperimentError, match=match):
            check_betas(bad)


def test_summary_and_csv(tmp_path: Path):
    rows = [BetaResult(0.0, 0, 5, 1.0, 0.5, NAN, "ok"),
            BetaResult(0.0, 1, 5, 3.0, 1.5, NAN, "ok"),
            BetaResult(0.1, 0, 5, NAN, NAN, -0.2, "ok"),
            BetaResult(0.1, 1, 2, 6.0, 3.0, -0.3, "ok")]
    assert summary(rows) == [(0.0, 2.0, pytest.approx(math.sqrt(2)), 2), (0.1, 6.0, 0.0, 1)]
    path = write_csv(rows, tmp_path / "t.csv")
    with path.open() as f:
        back = list(csv.DictReader(f))
    assert list(back[0]) == ["beta", "seed", "iterations", "team_return", "agent_return",
                             "intrinsic_reward", "status"]
    assert [float(r["team_return"]) for r in back][:2] == [1.0, 3.0]


def test_param_space_grids_beta_and_seeds():
    from rllib_cohet.experiment import build_config, load_experiment

    exp = load_experiment(ROOT / "configs" / "smoke.yaml", ["runner.seed=7"])
    space = param_space(build_config(exp), exp, [0.0, 0.2], seeds=3)
    assert space["learner_config_dict"]["cohet"]["beta"] == {"grid_search": [0.0, 0.2]}
    assert space["learner_config_dict"]["cohet"]["variant"] == "team"
    assert space["seed"] == {"grid_search": [7, 8, 9]}
    assert param_space(build_config(exp), exp, [0.1], seeds=1)["seed"] == 7
    assert space["learner_config_dict"]["cohet"]["beta_mode"] == "plain"
    pct = load_experiment(ROOT / "configs" / "smoke.yaml", ["intrinsic.beta_mode=percent",
                                                            "intrinsic.dynamics_loss_dims=[0, 6]"])
    cohet = param_space(build_config(pct), pct, [10.0, 20.0], seeds=1)["learner_config_dict"][
        "cohet"]
    assert (cohet["beta_mode"], cohet["dynamics_loss_dims"]) == ("percent", [0, 6])
    assert cohet["beta"] == {"grid_search": [10.0, 20.0]}
    het = load_experiment(ROOT / "configs" / "sampling_hetgppo.yaml")
    with pytest.raises(ExperimentError, match="no beta to search"):
        param_space(build_config(het), het, [0.1], seeds=1)


def _beta_search_script():
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "beta_search_script", ROOT / "tune_experiments" / "beta_search.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("argv, expected", [
    (["--betas", "0", "-1"], "beta must be a finite number >= 0, got -1.0"),
    (["--config", "configs/sampling_hetgppo.yaml"], "no beta to search"),
    (["--config", "configs/nope.yaml"], "nope.yaml"),
    (["--scheduler", "asha", "--iterations", "3", "--grace-period", "5"],
     "--grace-period must be in 1..3"),
])
def test_beta_search_bad_input_exits_2_before_ray(argv, expected, tmp_path, monkeypatch,
                                                   capsys):
    """Run from another folder (as `ray submit` does): configs/ is found in the checkout."""
    script = _beta_search_script()
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr("rllib_cohet.ray_start.init_ray", lambda *a, **k: pytest.fail("Ray"))
    assert script.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("beta_search: error: ") and expected in err[0]


def test_asha_waits_for_a_finite_return_and_then_ranks_it(monkeypatch):
    """No episode ended -> the return is missing or NaN: continue, and do not record it."""
    import os
    import types

    from ray.tune.schedulers import TrialScheduler

    from rllib_cohet.beta_search import asha

    monkeypatch.delenv("TUNE_DISABLE_STRICT_METRIC_CHECKING", raising=False)
    scheduler = asha(iterations=4, grace_period=1)
    assert os.environ["TUNE_DISABLE_STRICT_METRIC_CHECKING"] == "1"
    a, b = types.SimpleNamespace(trial_id="a"), types.SimpleNamespace(trial_id="b")
    for trial in (a, b):
        scheduler.on_trial_add(None, trial)
    go, stop = TrialScheduler.CONTINUE, TrialScheduler.STOP
    assert scheduler.on_trial_result(None, a, {"training_iteration": 1}) == go
    assert scheduler.on_trial_result(None, a, {"training_iteration": 2, TEAM_RETURN: 10.0}) == go
    assert scheduler.on_trial_result(None, b, {"training_iteration": 1, TEAM_RETURN: NAN}) == go
    # b's first finite result is ranked at the rung it passed, against a's 10.
    assert scheduler.on_trial_result(None, b, {"training_iteration": 2, TEAM_RETURN: 5.0}) == stop
    with pytest.raises(ExperimentError, match="--grace-period must be in 1..4"):
        asha(iterations=4, grace_period=0)


def test_beta_plot_shows_the_returns_not_an_offset(tmp_path, monkeypatch):
    import matplotlib.figure

    from rllib_cohet.beta_search import BetaResult, plot_return_vs_beta

    rows = [BetaResult(b, s, 3, -1.26901 + 1e-5 * s + 2e-5 * b, 0.0, 0.0, "ok")
            for b in (0.0, 0.05, 0.2) for s in (0, 1)]
    seen = {}
    savefig = matplotlib.figure.Figure.savefig

    def recording(self, *args, **kwargs):
        self.canvas.draw()
        seen["offset"] = self.axes[0].yaxis.get_major_formatter().get_offset()
        seen["ticks"] = [t.get_text() for t in self.axes[0].get_yticklabels()]
        return savefig(self, *args, **kwargs)

    monkeypatch.setattr(matplotlib.figure.Figure, "savefig", recording)
    plot_return_vs_beta(rows, tmp_path / "b.png", "t")
    assert seen["offset"] == ""
    ticks = [float(t.replace("\N{MINUS SIGN}", "-")) for t in seen["ticks"] if t]
    assert ticks and all(-1.2692 < t < -1.2688 for t in ticks)  # the returns themselves
