"""``--forget KEY ... --why "..."``: make done jobs pending again, to run from scratch."""

from __future__ import annotations

import shutil
from collections.abc import Sequence

from rllib_cohet.campaign.constants import SEARCH_CSV, TABLES
from rllib_cohet.campaign.job import Job
from rllib_cohet.campaign.marl_eval import run_file
from rllib_cohet.campaign.options import CampaignOptions
from rllib_cohet.campaign.plan import carried_rows, done_keys, finished_rows, plan
from rllib_cohet.campaign.profiles import UNLABELLED
from rllib_cohet.campaign.records import remove_rows
from rllib_cohet.campaign.sweep_log import log_entry
from rllib_cohet.settings import ExperimentError


def _remove(job: Job, options: CampaignOptions) -> int:
    """Removes ``job``'s rows (those of the profile's version), curve, marl-eval file and
    Tune folder; returns the rows removed."""
    version = options.spec.version

    def own(r: dict[str, str]) -> bool:
        return (r.get("profile") or UNLABELLED) == version

    if job.kind == "search":
        cell = (job.scenario, job.variant, job.beta_mode, *job.betas)
        rows = remove_rows(options.docs / SEARCH_CSV, lambda r: own(r) and (
            r["scenario"], r["variant"], r["beta_mode"], float(r["beta"])) == cell)
    else:
        rows = remove_rows(options.docs / TABLES[job.kind],
                           lambda r: own(r) and r["key"] == job.key)
        (options.docs / "curves" / f"{job.key}.csv").unlink(missing_ok=True)
        run_file(options.docs, job.key).unlink(missing_ok=True)
    shutil.rmtree(job.storage(options.results), ignore_errors=True)
    return rows


def forget(options: CampaignOptions, keys: Sequence[str], why: str) -> None:
    """Makes the done jobs ``keys`` pending again, to run from scratch: removes their rows
    (table1.csv, table3.csv; a search's trials from beta_search.csv), their curves and their
    Tune folders, and logs the keys and ``why`` in sweep_log.jsonl (the report lists them).

    A search's searched-beta Table 1 runs stay: forget them too if its new pick may differ.
    A running sweep reads the CSVs again whenever a job ends and runs the forgotten jobs
    then, unless it finished them itself (the next sweep does).

    Raises:
        ExperimentError: a key is not in the plan, has no row (not done: a sweep may be
            running it) or is done by a row carried over from an older profile version
            (forget that with its ``--profile``); nothing was changed.
    """
    jobs = {j.key: j for j in plan(options)}
    unknown = [k for k in keys if k not in jobs]
    if unknown:
        raise ExperimentError(f"--forget: {', '.join(unknown)}: not a job of this plan (keys look "
                          f"like {next(iter(jobs), '?')}; give the sweep's --scenarios, "
                          f"--seeds, --steps)")
    done = done_keys(options)
    not_done = [k for k in keys if k not in done]
    if not_done:
        raise ExperimentError(f"--forget: {', '.join(not_done)}: no row yet (not done, or a sweep "
                          f"is running it); nothing forgotten")
    spec = options.spec
    carried = {spec.key(r.key) for r in carried_rows(options, finished_rows(options))}
    if carried & set(keys):
        raise ExperimentError(
            f"--forget: {', '.join(k for k in keys if k in carried)}: done by a clean "
            f"{spec.carried_from} row (carried over); forget that row with its --profile "
            f"(the key without {spec.key_suffix!r}), and this job runs; nothing forgotten")
    for key in keys:
        rows = _remove(jobs[key], options)
        print(f"  forgot {key}: {rows} row(s), its curve and its Tune folder", flush=True)
    log_entry(options.docs, forgot=list(keys), why=why)
