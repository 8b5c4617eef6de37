"""CP-SAT scheduling benchmark: status and solve time of both passes on synthetic problems.

Run ``python bench/schedule.py [--sizes 74 133 300] [--time-limit 10] [--second-limit 5]``.
Problems: realistic durations (S3 3-15 s, S1 6-10 s on ~15% of jobs, S2 2 s on ~20%),
seeded. Models: ``paper`` (the constraint list exactly) and ``ordered`` (setups after the
previous disassembly, ``ScheduleProblem.ordered_setups``), each serial and with parallel
S3 for independent pairs (30% of the nearby cross-arm pairs). Every schedule is
validated by the independent checker.
"""

from __future__ import annotations

import argparse
import dataclasses

import numpy as np

from planning_core.schedule import check_schedule, solve_detailed, synthetic_problem


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="+", default=[74, 133, 300])
    parser.add_argument("--time-limit", type=float, default=10.0)
    parser.add_argument("--second-limit", type=float, default=5.0)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()

    header = (
        f"{'jobs':>5} {'model':>8} {'S3':>8} {'pass1':>9} {'t1 s':>6} {'pass2':>9} {'t2 s':>6} "
        f"{'makespan s':>11} {'bound s':>9} {'gap %':>6} {'S1':>4} {'S2':>4} {'valid':>6}"
    )
    print(header)
    print("-" * len(header))
    for n in args.sizes:
        base = synthetic_problem(
            n,
            np.random.default_rng(args.seed + n),
            independent_share=0.3,
            time_limit_s=args.time_limit,
        )
        base.second_pass_time_limit_s = args.second_limit
        for ordered in (False, True):
            for parallel in (False, True):
                p = dataclasses.replace(base, ordered_setups=ordered, allow_parallel_s3=parallel)
                s, r = solve_detailed(p)
                valid = "yes" if not check_schedule(p, s) else "NO"
                model = "ordered" if ordered else "paper"
                s3 = "parallel" if parallel else "serial"
                print(
                    f"{n:>5} {model:>8} {s3:>8} "
                    f"{r.first_status:>9} {r.first_time_s:>6.2f} {r.second_status or '-':>9} "
                    f"{r.second_time_s:>6.2f} {s.makespan_s:>11.3f} {s.lower_bound_s:>9.3f} "
                    f"{100 * s.gap:>6.2f} {s.tool_changes:>4} {s.pose_adjustments:>4} {valid:>6}"
                )


if __name__ == "__main__":
    main()
