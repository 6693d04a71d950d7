"""rliable aggregates by hand, marl-eval's layout, and ``rllib report`` (files and bad input)."""

import csv
import json

import numpy as np
import pytest
from rliable import metrics as rly_metrics

from rllib_cohet.cli import main
from rllib_cohet.evaluation import aggregates
from rllib_cohet.evaluation.marl_eval_layout import (
    EvalRun,
    EvalStep,
    MarlEvalLayoutError,
    read_marl_eval,
    to_marl_eval,
    validate_marl_eval,
    write_marl_eval,
)

# 4 runs x 2 tasks (X) and 3 runs x 2 tasks (Y), normalised scores.
X = np.array([[0.1, 0.5],
              [0.3, 0.7],
              [0.5, 0.9],
              [0.7, 1.3]])
Y = np.array([[0.2, 0.5],
              [0.4, 0.6],
              [0.6, 0.9]])


def test_aggregates_by_hand_and_rliable_agrees():
    # IQM: the 8 scores sorted: 0.1 0.3 0.5 0.5 0.7 0.7 0.9 1.3; cut 25% = 2 at each end:
    # mean(0.5, 0.5, 0.7, 0.7) = 2.4 / 4 = 0.6.
    assert aggregates.iqm(X) == pytest.approx(0.6)
    # mean: task means (0.1+0.3+0.5+0.7)/4 = 0.4 and (0.5+0.7+0.9+1.3)/4 = 0.85;
    # mean of them 1.25 / 2 = 0.625; median of two = their mean = 0.625.
    assert aggregates.mean(X) == pytest.approx(0.625)
    assert aggregates.median(X) == pytest.approx(0.625)
    # optimality gap (gamma 1): min(s, 1) sums to 0.1+0.3+0.5+0.7+0.5+0.7+0.9+1.0 = 4.7;
    # 1 - 4.7 / 8 = 1 - 0.5875 = 0.4125.
    assert aggregates.optimality_gap(X) == pytest.approx(0.4125)
    # P(X > Y), task 0: X 0.1 beats none, 0.3 beats 0.2, 0.5 beats 0.2 and 0.4, 0.7 beats all
    # three: 0 + 1 + 2 + 3 = 6 of 4 * 3 = 12 pairs -> 0.5.
    # Task 1: 0.5 ties 0.5 (1/2), 0.7 beats 0.5 and 0.6 (2), 0.9 beats 0.5, 0.6 and ties 0.9
    # (2.5), 1.3 beats all (3): 8 / 12 = 2/3. Mean over tasks (1/2 + 2/3) / 2 = 7/12.
    assert aggregates.probability_of_improvement(X, Y) == pytest.approx(7 / 12)
    assert aggregates.probability_of_improvement(Y, X) == pytest.approx(1 - 7 / 12)
    # rliable's own functions give the same numbers.
    assert rly_metrics.aggregate_iqm(X) == pytest.approx(0.6)
    assert rly_metrics.aggregate_optimality_gap(X, 1) == pytest.approx(0.4125)
    assert rly_metrics.probability_of_improvement(X, Y) == pytest.approx(7 / 12)


def test_intervals_hold_the_estimate_and_repeat_with_the_seed():
    agg = aggregates.aggregate_intervals({"x": X, "y": Y}, reps=200, seed=3)
    assert agg["x"]["IQM"].estimate == pytest.approx(0.6)
    assert agg["x"]["optimality gap"].estimate == pytest.approx(0.4125)
    for stats in agg.values():
        for i in stats.values():
            assert i.low <= i.estimate <= i.high
    assert agg["x"]["IQM"].low < agg["x"]["IQM"].high  # runs differ: a real interval
    again = aggregates.aggregate_intervals({"x": X, "y": Y}, reps=200, seed=3)
    assert again == agg
    poi = aggregates.improvement_intervals({"x": X, "y": Y}, [("x", "y")], reps=200, seed=3)
    assert poi[("x", "y")].estimate == pytest.approx(7 / 12)
    assert 0.0 <= poi[("x", "y")].low <= 7 / 12 <= poi[("x", "y")].high <= 1.0
    prof = aggregates.performance_profiles({"x": X}, np.array([0.0, 0.6, 1.0]), reps=50)
    # fraction of the 8 scores above tau: 8/8, 4/8 (0.7 0.7 0.9 1.3), 1/8 (1.3).
    np.testing.assert_allclose(prof["x"][0], [1.0, 0.5, 0.125])


def _runs(algorithms=("cohet_team", "hetgppo"), seeds=(0, 1)):
    """Two tasks; run return = offset + (seed + 1) per episode; a handful of episodes."""
    out = []
    for t, task in enumerate(("navigation", "sampling")):
        for a, alg in enumerate(algorithms):
            for s in seeds:
                value = 10.0 * t + 2.0 * a + s
                steps = [EvalStep(100 * k, {"return": [value - 1.0 + k * 0.5] * 2})
                         for k in range(3)]
                out.append(EvalRun("vmas", task, alg, s, steps,
                                   {"return": [value, value + 1.0, value - 1.0]}))
    return out


def test_writer_round_trip(tmp_path):
    path = write_marl_eval(_runs(), tmp_path / "results.json")
    data = json.loads(path.read_text())
    rec = data["vmas"]["navigation"]["hetgppo"]["seed_1"]
    assert sorted(rec) == ["absolute_metrics", "step_0", "step_1", "step_2"]
    assert rec["step_2"] == {"step_count": 200, "return": [3.0, 3.0]}
    assert rec["absolute_metrics"] == {"return": [3.0, 4.0, 2.0]}
    back = read_marl_eval(path)
    assert len(back) == 8
    one = next(r for r in back if (r.task, r.algorithm, r.seed) == ("navigation", "hetgppo",
                                                                      "seed_1"))
    assert [s.step_count for s in one.steps] == [0, 100, 200]
    assert one.absolute == {"return": [3.0, 4.0, 2.0]}


@pytest.mark.parametrize("mutate, message", [
    (lambda d: d["vmas"]["navigation"]["hetgppo"]["seed_0"].pop("absolute_metrics"),
     "vmas/navigation/hetgppo/seed_0: no 'absolute_metrics'"),
    (lambda d: d["vmas"]["navigation"]["hetgppo"]["seed_0"]["step_1"].pop("step_count"),
     "vmas/navigation/hetgppo/seed_0/step_1: step_count must be an int"),
    (lambda d: d["vmas"]["navigation"]["hetgppo"]["seed_0"].update(final={}),
     "unknown key 'final'"),
    (lambda d: d["vmas"]["navigation"]["hetgppo"]["seed_0"]["step_0"].update(
        {"return": "high"}), "step_0/return: expected a non-empty list"),
    (lambda d: d["vmas"]["navigation"]["hetgppo"]["seed_0"]["step_0"].update(
        {"return": []}), "step_0/return: expected a non-empty list"),
    (lambda d: d["vmas"]["navigation"].update({"HetGPPO": {}}), "differ only by case"),
    (lambda d: d["vmas"]["navigation"].update({"a,b": d["vmas"]["navigation"]["hetgppo"]}),
     "has a comma"),
    (lambda d: d["vmas"]["navigation"]["hetgppo"]["seed_0"]["step_2"].update(step_count=50),
     "step_count 50 is below"),
    (lambda d: d["vmas"]["navigation"]["hetgppo"]["seed_0"]["step_1"].update(win=[1.0]),
     "differ from absolute_metrics"),
    (lambda d: d.update(vmas=[1, 2]), "vmas: expected a non-empty mapping of tasks"),
])
def test_validator_names_the_file_and_the_key(mutate, message):
    data = to_marl_eval(_runs())
    mutate(data)
    with pytest.raises(MarlEvalLayoutError, match="^results.json: ") as e:
        validate_marl_eval(data, "results.json")
    assert message in str(e.value)
    assert "marl-eval's layout is" in str(e.value)


def test_rllib_report_writes_plots_and_tables(tmp_path, capsys):
    path = write_marl_eval(_runs(), tmp_path / "results.json")
    out = tmp_path / "report"
    code = main(["report", str(path), "--out", str(out), "--pair", "cohet_team:hetgppo",
                 "--reps", "100"])
    assert code == 0
    for name in ("aggregates.png", "performance_profile.png",
                 "probability_of_improvement.png", "sample_efficiency.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    rows = list(csv.DictReader((out / "report.csv").open()))
    # Min-max per task over every per-episode value: navigation values run from
    # cohet_team seed 0 step 0 (0 - 1 = -1) to hetgppo seed 1 absolute (3 + 1 = 4):
    # lo -1, hi 4. Run scores (absolute means) cohet_team 0, 1 -> (0+1)/5, (1+1)/5 = 0.2, 0.4;
    # hetgppo 2, 3 -> 0.6, 0.8. Sampling is the same shifted by 10: same normalised scores.
    # IQM of cohet_team's 4 scores 0.2 0.2 0.4 0.4: the middle two, 0.3; hetgppo 0.7.
    iqm = {r["algorithm"]: float(r["estimate"]) for r in rows if r["statistic"] == "IQM"}
    assert iqm == pytest.approx({"cohet_team": 0.3, "hetgppo": 0.7})
    poi = [r for r in rows if r["statistic"] == "P(X > Y)"]
    assert [(r["algorithm"], r["versus"]) for r in poi] == [("cohet_team", "hetgppo")]
    assert float(poi[0]["estimate"]) == 0.0  # every hetgppo run beats every cohet_team run
    assert {r["normalisation"] for r in rows} == {
        "normalised per task: min-max over all per-episode values of the runs given"}
    md = (out / "report.md").read_text()
    assert "| cohet_team | 2 | 0.300 [" in md
    assert "min-max over all per-episode values" in md
    assert "navigation: (-1, 4)" in md
    assert "wrote " in capsys.readouterr().out


def test_rllib_report_with_bounds(tmp_path):
    path = write_marl_eval(_runs(), tmp_path / "results.json")
    bounds = tmp_path / "bounds.yaml"
    bounds.write_text("navigation: [0, 10]\nvmas/sampling: [10, 20]\n")
    out = tmp_path / "report"
    assert main(["report", str(path), "--out", str(out), "--bounds", str(bounds),
                 "--reps", "50"]) == 0
    rows = list(csv.DictReader((out / "report.csv").open()))
    # cohet_team absolute means 0, 1 (navigation) and 10, 11 (sampling) -> 0, 0.1 on both.
    mean = {r["algorithm"]: float(r["estimate"]) for r in rows if r["statistic"] == "mean"}
    assert mean == pytest.approx({"cohet_team": 0.05, "hetgppo": 0.25})
    assert "bounds of bounds.yaml" in rows[0]["normalisation"]
    assert not (out / "probability_of_improvement.png").exists()  # no --pair


def _bad(args, tmp_path, capsys, needle):
    code = main(["report", *args])
    err = capsys.readouterr().err.strip()
    assert code == 2
    assert len(err.splitlines()) == 1 and err.startswith("rllib: error: ")
    assert needle in err
    return err


def test_rllib_report_bad_input(tmp_path, capsys):
    good = str(write_marl_eval(_runs(), tmp_path / "results.json"))
    out = tmp_path / "out"
    _bad([good, "--out", str(tmp_path / "x.txt")], tmp_path, capsys, "x.txt")
    assert not (tmp_path / "x.txt").exists()
    a_file = tmp_path / "a_file"
    a_file.write_text("")
    _bad([good, "--out", str(a_file)], tmp_path, capsys, "is not a folder")
    broken = tmp_path / "broken.json"
    broken.write_text(json.dumps({"vmas": {"navigation": {"hetgppo": {"seed_0": {
        "step_0": {"step_count": 0, "return": [1.0]}}}}}}))
    _bad([good, str(broken), "--out", str(out)], tmp_path, capsys,
         "broken.json: vmas/navigation/hetgppo/seed_0: no 'absolute_metrics'")
    (tmp_path / "nojson.json").write_text("{")
    _bad([str(tmp_path / "nojson.json"), "--out", str(out)], tmp_path, capsys, "not a JSON")
    _bad([good, "--out", str(out), "--pair", "cohet_team:hetgpo"], tmp_path, capsys,
         "algorithm 'hetgpo' is not in the results files; did you mean 'hetgppo'?")
    _bad([good, "--out", str(out), "--pair", "cohet_team"], tmp_path, capsys, "expected X:Y")
    _bad([good, "--out", str(out), "--metric", "win_rate"], tmp_path, capsys,
         "--metric win_rate")
    bounds = tmp_path / "b.json"
    bounds.write_text(json.dumps({"navigation": [0, 1]}))
    _bad([good, "--out", str(out), "--bounds", str(bounds)], tmp_path, capsys,
         "no bounds for task 'sampling'")
    bounds.write_text(json.dumps({"navigation": [1, 0], "sampling": [0, 1]}))
    _bad([good, "--out", str(out), "--bounds", str(bounds)], tmp_path, capsys,
         "navigation: expected [lo, hi] with lo < hi")
    _bad([good, good, "--out", str(out)], tmp_path, capsys, "is also in")
    partial = write_marl_eval([r for r in _runs() if not (r.algorithm == "hetgppo"
                                                          and r.task == "sampling")],
                              tmp_path / "partial.json")
    _bad([str(partial), "--out", str(out)], tmp_path, capsys,
         "algorithm 'hetgppo' has no run on task 'sampling'")
    assert not out.exists()  # nothing written by any of them
