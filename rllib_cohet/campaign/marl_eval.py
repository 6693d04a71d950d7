"""The campaign's held-out evaluations in marl-eval's layout: one file per run, one for all.

A Table-1 or Table-3 run trained with evaluation on (``--eval-interval``,
:func:`~rllib_cohet.campaign.launch.evaluation_overrides`) ends with ``marl_eval.json`` in
its trial folder (``rllib train`` with ``evaluation.write_json``: every evaluation's
per-episode team returns, and the absolute metric of its best checkpoint by evaluation
return). :func:`keep_run_file` copies it into ``--docs``/marl_eval/<key>.json when the run
gets its row (the Tune folders are not committed); :func:`write_campaign_file` joins the
Table-1 runs' files into ``--docs``/marl_eval.json: env ``vmas``, task = scenario,
algorithm = variant (:func:`algorithm_name`: with its beta where the search picked another
than the profile's), seed = ``seed_<n>``.
"""

from __future__ import annotations

import dataclasses
import shutil
from collections.abc import Sequence
from pathlib import Path

from rllib_cohet.campaign.constants import MARL_EVAL_JSON, MARL_EVAL_RUNS, VARIANTS
from rllib_cohet.campaign.job import Job, beta_text
from rllib_cohet.evaluation.marl_eval_layout import EvalRun, read_marl_eval, write_marl_eval

#: The file ``rllib train`` writes in a trial folder with ``evaluation.write_json`` (the
#: name of ``rllib_cohet.evaluate.TRIAL_RESULTS_FILE``, without importing Ray's side).
TRIAL_FILE = "marl_eval.json"
#: marl-eval's env name of every run here (``rllib_cohet.evaluate.MARL_EVAL_ENV``).
ENV = "vmas"


def run_file(docs: Path, key: str) -> Path:
    """The committed copy of run ``key``'s marl-eval file."""
    return docs / MARL_EVAL_RUNS / f"{key}.json"


def keep_run_file(job: Job, trial: Path, docs: Path) -> Path | None:
    """Copies ``trial``'s marl-eval file to :func:`run_file` (None: the run has none, e.g.
    trained with ``--eval-interval 0``)."""
    source = trial / TRIAL_FILE
    if not source.is_file():
        return None
    target = run_file(docs, job.key)
    target.parent.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(source, target)
    return target


def algorithm_name(row) -> str:
    """The marl-eval algorithm of a Table-1 row (a ``RunRecord``): its variant, and
    ``<variant>_b<beta><mode>`` (the run key's part) at a searched beta."""
    if row.beta_source == "searched":
        return f"{row.variant}_{beta_text(float(row.beta), row.beta_mode)}"
    return row.variant


def campaign_runs(docs: Path, rows: Sequence) -> list[EvalRun]:
    """The evaluations of every Table-1 row with a marl-eval file, named for the campaign
    (task = scenario, :func:`algorithm_name`, seed = the row's), in the variants' order."""
    runs = []
    order = {v: i for i, v in enumerate(VARIANTS)}
    for row in sorted(rows, key=lambda r: (r.scenario, order.get(r.variant, 9),
                                           algorithm_name(r), r.seed)):
        path = run_file(docs, row.key)
        if row.table != "table1" or not path.is_file():
            continue
        (run,) = read_marl_eval(path)  # a trial's file holds that one run
        runs.append(dataclasses.replace(run, env=ENV, task=row.scenario,
                                        algorithm=algorithm_name(row), seed=row.seed))
    return runs


def write_campaign_file(docs: Path, rows: Sequence) -> tuple[Path | None, list[EvalRun]]:
    """Writes ``--docs``/marl_eval.json from the rows' run files; returns it (None, and no
    file, when no row has evaluations) and its runs."""
    runs = campaign_runs(docs, rows)
    path = docs / MARL_EVAL_JSON
    if not runs:
        return None, []
    return write_marl_eval(runs, path), runs
