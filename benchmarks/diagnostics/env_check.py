#!/usr/bin/env python
"""BoxPushing step by step against the reference env, under policies that reach the big box.

Random play rarely pushes the big box (both agents must reach its two waypoints and push
together), so the collection check of ``equivalence.py`` exercises mostly small-box and
wall events. Here both envs are driven with the same macro-actions drawn from a distribution
biased towards the big-box waypoints and ``Push``; every step compares observations, team
reward, ready flags and termination, and the report counts the events exercised.

    taskset -c 0 /tmp/refvenv/bin/python benchmarks/diagnostics/env_check.py --ref /tmp/acac_ref --env bp10 \\
        --episodes 300
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import refload  # noqa: E402

# GT_SB0, GT_SB1, GT_BB0, GT_BB1, Push, T_L, T_R, Stay
BIASED = [0.03, 0.03, 0.27, 0.27, 0.3, 0.03, 0.03, 0.04]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--ref", required=True)
    ap.add_argument("--ours", default=None, help="macmarl tree (default: this repository)")
    ap.add_argument("--env", default="bp10", choices=["bp6", "bp8", "bp10"])
    ap.add_argument("--episodes", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=None)
    args = ap.parse_args()
    ref = refload.add_paths(args.ref, args.ours)
    import numpy as np

    import macmarl_envs

    rargs = refload.reference_args(ref, args.env, 1)
    renv = refload.make_env(rargs)
    limit = int(rargs.env_terminate_step)
    core = macmarl_envs.make_vec(args.env, num_envs=1, max_cycles=limit)
    rng = np.random.default_rng(args.seed)
    counts = {"episodes": 0, "steps": 0, "big_box": 0, "small_box": 0, "penalty_steps": 0, "terminated": 0,
              "truncated": 0}
    first = None
    for ep in range(args.episodes):
        r_obs = np.stack(renv.reset()).astype(np.float32)
        o_obs, o_ready = core.reset(seed=args.seed + ep)
        ready = np.ones(core.n_agents, bool)
        if not np.array_equal(r_obs, o_obs[0]):
            first = first or f"episode {ep}: reset observations differ"
        for t in range(limit):
            acts = np.where(ready, rng.choice(8, size=core.n_agents, p=BIASED), -1)
            r_obs, r_rew, r_done, info = renv.step([int(a) for a in acts])
            res = core.step(acts[None])
            r_ready = np.array([bool(v) for v in info["mac_done"]])
            team = sum(r_rew) / len(r_rew)
            trunc = t + 1 == limit and not r_done
            same = (np.array_equal(np.stack(r_obs).astype(np.float32), res.final_obs[0])
                    and abs(team - float(res.reward[0])) < 1e-9 and np.array_equal(r_ready, res.final_ready[0])
                    and bool(r_done) == bool(res.terminated[0]) and trunc == bool(res.truncated[0]))
            if not same and first is None:
                first = (f"episode {ep} step {t}: ref obs {np.stack(r_obs).tolist()} reward {team} ready "
                         f"{r_ready.tolist()} done {r_done}; ours obs {res.final_obs[0].tolist()} reward "
                         f"{float(res.reward[0])} ready {res.final_ready[0].tolist()} terminated "
                         f"{bool(res.terminated[0])} truncated {bool(res.truncated[0])}")
            counts["steps"] += 1
            counts["big_box"] += int(team > 250)
            counts["small_box"] += int(10 < team < 250)
            counts["penalty_steps"] += int(team < -1)
            ready = r_ready
            if r_done or trunc:
                counts["terminated" if r_done else "truncated"] += 1
                break
        counts["episodes"] += 1
    print(json.dumps({"env": args.env, "counts": counts, "first_mismatch": first}, indent=1))
    if args.out:
        args.out.write_text(json.dumps({"env": args.env, "counts": counts, "first_mismatch": first,
                                        "policy": BIASED}, indent=1))


if __name__ == "__main__":
    main()
