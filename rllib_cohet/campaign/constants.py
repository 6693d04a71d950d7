"""The campaign's shared names: scenarios, variants, profiles and the files it keeps.

Every module of :mod:`rllib_cohet.campaign` takes these from here (none from another
module's globals), so the package has no import loop.
"""

from __future__ import annotations

from pathlib import Path

#: The checkout the campaign runs from: its ``configs/`` and ``tune_experiments/``.
ROOT = Path(__file__).resolve().parents[2]
#: The paper's six scenarios, in the order of its Table 1.
SCENARIOS = ("flocking", "navigation", "reverse_transport", "sampling", "joint_passage",
             "simple_spread")
#: variant -> suffix of its configs/<scenario>_<suffix>.yaml (the paper's column order).
VARIANTS = {"ippo": "ippo", "hetgppo": "hetgppo", "cohet_team": "team", "cohet_self": "self"}
#: The CoHet variants (those with a beta, searched in the beta search).
COHET = ("cohet_team", "cohet_self")
#: The paper's Table 3 agent counts (CoHet_team on navigation).
TABLE3_AGENTS = (1, 2, 3, 4, 8, 16)
#: One JSON line per sweep start (date, commit, command), for the report's caption.
SWEEP_LOG = "sweep_log.jsonl"
#: table kind -> its CSV in ``--docs``.
TABLES = {"table1": "table1.csv", "table3": "table3.csv"}
#: The beta search's CSV in ``--docs`` (one row per trial).
SEARCH_CSV = "beta_search.csv"
#: A file of this name in ``--results`` makes a sweep end after the runs it has started.
STOP_FILE = "STOP"
#: What a run executes or reads (the package, the configs, the scripts and the install); a
#: change elsewhere (README, docs/, where the campaign writes its records) does not alter it.
RUN_INPUTS = ("rllib_cohet", "configs", "benchmarks", "tune_experiments", "pyproject.toml")
#: The beta modes of the search, in the order searched.
BETA_MODES = ("percent", "plain")
#: RLlib's ``metrics_num_episodes_for_smoothing`` (its AlgorithmConfig default; no config of
#: the project sets it): the most episodes of one iteration ``VmasEnvRunner.get_metrics``
#: averages into that iteration's return.
SMOOTHING_EPISODES = 100
#: Scenarios with a ``done`` condition (the goal reached) in VMAS: their episodes can end
#: before ``max_steps``, so an iteration can finish more episodes than it has sub-envs.
ENDS_EARLY = ("navigation", "reverse_transport", "joint_passage")
#: Per-run marl-eval files in ``--docs`` (``<key>.json``: a copy of the trial's own).
MARL_EVAL_RUNS = "marl_eval"
#: The campaign's one marl-eval file in ``--docs`` (every Table-1 run with evaluations).
MARL_EVAL_JSON = "marl_eval.json"
#: The folder in ``--docs`` of the rliable section's figures and tables (``rllib report``).
RLIABLE_DIR = "rliable"
#: The probability-of-improvement pairs of the rliable section (the paper's claim).
RLIABLE_PAIRS = (("cohet_team", "hetgppo"), ("cohet_self", "hetgppo"))
