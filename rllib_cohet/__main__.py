"""Quick run: ``python -m rllib_cohet`` trains a variant on a scenario for a few iterations.

A small default (HetGPPO on navigation) that finishes in about a minute on two cores; prints
one line per iteration.
"""

from __future__ import annotations

import argparse
import time

from rllib_cohet.config import POLICIES, VARIANTS, build_ppo_config


def main(argv: list[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m rllib_cohet", description=__doc__)
    parser.add_argument("--scenario", default="navigation",
                        help="a VMAS scenario name or package.module:ClassName")
    parser.add_argument("--variant", default="hetgppo", choices=sorted(VARIANTS))
    parser.add_argument("--policy", default=None, choices=sorted(POLICIES),
                        help="policy under a cohet_* variant (default hetgppo)")
    parser.add_argument("--beta", type=float, default=None, help="CoHet's beta (cohet_* only)")
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--num-envs", type=int, default=60, help="VMAS sub-envs per EnvRunner")
    parser.add_argument("--num-env-runners", type=int, default=0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if not args.variant.startswith("cohet") and (args.policy or args.beta is not None):
        parser.error(f"--policy and --beta apply to the cohet_* variants, not {args.variant!r}")

    import ray

    ray.init(num_cpus=max(2, args.num_env_runners + 1), include_dashboard=False)
    cohet = {"beta": args.beta} if args.beta is not None else None
    config = build_ppo_config(
        args.scenario,
        args.variant,
        num_env_runners=args.num_env_runners,
        num_envs_per_env_runner=args.num_envs,
        seed=args.seed,
        **({"policy": args.policy, "cohet": cohet} if args.variant.startswith("cohet") else {}),
    )
    algo = config.build_algo()
    print(f"{args.variant} on {args.scenario}: {args.iterations} iterations")
    for i in range(1, args.iterations + 1):
        start = time.perf_counter()
        result = algo.train()
        runners = result["env_runners"]
        team = runners.get("team_episode_return_mean", float("nan"))
        returns = (
            f"team_return {team:9.3f}  agent_return "
            f"{runners['agent_mean_episode_return_mean']:8.3f}"
            if team == team  # NaN when no episode ended in this iteration
            else "(no episode ended this iteration)"
        )
        print(
            f"iter {i:3d}  env_steps {int(runners['num_env_steps_sampled_lifetime']):8d}  "
            f"{returns}  {time.perf_counter() - start:5.1f}s",
            flush=True,
        )
    algo.stop()
    ray.shutdown()


if __name__ == "__main__":
    main()
