#!/usr/bin/env python3
"""The fast step solver against a commercial MIQP solver (Gurobi), instance by instance.

Issue 6's outside check divides an independent commercial-grade MIQP solver's own solve
time by `platoon solve`'s `solve_time_us`, instance by instance, and wants a median of at
least 5 and a ratio of the two p99s of at least 2, with identical optima. This script
measures exactly that:

- each instance is solved once by `platoon solve FILE --write-lp F.lp`, which also writes
  the problem it solved (after its presolve and big-M) in LP format, so both solvers get
  the same problem;
- then, for every round and every instance in turn, one fresh `platoon solve FILE`
  process (its `solve_time_us`) and one Gurobi solve of the LP file (its own `Runtime`,
  the model read outside it), interleaved so both see the same minute of the machine;
- statuses must agree and objectives must agree to 1e-6 (relative, at least 1e-6
  absolute); every disagreement is listed, and the largest relative difference of the
  objectives is printed (positive: Gurobi's optimum is the lower one).

Gurobi runs in one long-lived process, warmed by a solve before the first measured one,
with its default thread count: both favour Gurobi, whose times are never fresh-process
times the way ours are. Settings: `matched` tightens Gurobi's tolerances to the
formulation's (feasibility and integrality 1e-9, relative gap 1e-9) so that its optimum is
the optimum; `default` leaves every parameter at Gurobi's default (relative gap 1e-4,
so a few optima may differ in the fifth digit; they are counted, not hidden).

Needs `pip install gurobipy` (its size-limited licence covers step problems, which have
fewer than 200 variables and rows). Corpora: `cargo run --release -p platoon-shared
--example write_corpus -- DIR` writes the seeded N = 7 corpora; the case-3 dumps are in
`shared/tests/data/case3`.

    python3 tests/benches/commercial_ratio.py --platoon PATH/TO/platoon DIR [DIR ...]
"""

import argparse
import json
import math
import pathlib
import subprocess
import sys
import tempfile

try:
    import gurobipy as gp
    from gurobipy import GRB
except ImportError:
    sys.exit("commercial_ratio.py: needs gurobipy (pip install gurobipy)")

SETTINGS = {
    "default": {},
    "matched": {"FeasibilityTol": 1e-9, "IntFeasTol": 1e-9, "OptimalityTol": 1e-9,
                "MIPGap": 1e-9},
}
OBJECTIVE_TOLERANCE = 1e-6


def platoon_solve(binary, instance, lp=None):
    """One fresh `platoon solve` process; its JSON report."""
    command = [binary, "solve", str(instance)]
    if lp is not None:
        command += ["--write-lp", str(lp)]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"{instance}: platoon solve exited {done.returncode}: {done.stderr.strip()}")
    return json.loads(done.stdout)


def gurobi_solve(env, lp, params):
    """(status, objective or None, own solve time in us, nodes) of one Gurobi solve."""
    try:
        model = gp.read(str(lp), env)
        for name, value in params.items():
            model.setParam(name, value)
        model.optimize()
    except gp.GurobiError as e:
        # E.g. a problem beyond the size-limited licence (2000 variables or rows).
        sys.exit(f"{lp}: Gurobi refused the problem: {e}")
    status = {GRB.OPTIMAL: "optimal", GRB.INFEASIBLE: "infeasible",
              GRB.INF_OR_UNBD: "infeasible"}.get(model.Status, f"gurobi status {model.Status}")
    objective = model.ObjVal if model.Status == GRB.OPTIMAL else None
    result = (status, objective, model.Runtime * 1e6, model.NodeCount)
    model.dispose()
    return result


def percentile(values, q):
    """The q-quantile by the nearest rank, ceil(q n) (the Rust benches round (n - 1) q
    instead, which can pick the neighbouring sample)."""
    ordered = sorted(values)
    return ordered[min(len(ordered) - 1, max(0, math.ceil(q * len(ordered)) - 1))]


def agree(ours, theirs):
    """Whether two (status, objective) answers are the same optimum."""
    if ours[0] != theirs[0]:
        return False
    if ours[1] is None or theirs[1] is None:
        return ours[1] is None and theirs[1] is None
    return abs(ours[1] - theirs[1]) <= OBJECTIVE_TOLERANCE * max(1.0, abs(theirs[1]))


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--platoon", required=True, help="the platoon executable")
    parser.add_argument("--rounds", type=int, default=3, help="measured rounds (default 3)")
    parser.add_argument("--settings", choices=sorted(SETTINGS), default="matched")
    parser.add_argument("--threads", type=int, default=0,
                        help="Gurobi's Threads parameter (default 0: its own choice)")
    parser.add_argument("--json", help="also write every measurement to this file")
    parser.add_argument("dirs", nargs="+", help="folders of instance files (*.json)")
    args = parser.parse_args()

    env = gp.Env(params={"OutputFlag": 0})
    params = dict(SETTINGS[args.settings], Threads=args.threads)
    report = {"settings": args.settings, "threads": args.threads,
              "gurobi": ".".join(map(str, gp.gurobi.version())), "corpora": []}
    with tempfile.TemporaryDirectory() as scratch:
        print(f"Gurobi {report['gurobi']}, settings {args.settings}, threads {args.threads}, "
              f"{args.rounds} rounds; "
              "times in ms; ratio = Gurobi / platoon, instance by instance")
        print(f"{'corpus':<22} {'n':>4} {'round':>5}  {'platoon p50/p99/max':>21}  "
              f"{'Gurobi p50/p99/max':>21}  {'ratio p50':>9} {'p99/p99':>7}  {'obj diff':>8}  "
              "disagree")
        for folder in map(pathlib.Path, args.dirs):
            files = sorted(folder.glob("*.json"))
            if not files:
                sys.exit(f"{folder}: no instance files (*.json)")
            lps, answers = [], []
            for i, f in enumerate(files):
                lp = pathlib.Path(scratch) / f"{folder.name}-{i}.lp"
                v = platoon_solve(args.platoon, f, lp)
                lps.append(lp)
                answers.append((v["status"], v["objective"]))
            gurobi_solve(env, lps[0], params)  # warm Gurobi's code and data
            corpus = {"name": folder.name, "count": len(files), "rounds": []}
            for r in range(args.rounds):
                ours, theirs, disagree, worst = [], [], [], 0.0
                for f, lp, answer in zip(files, lps, answers):
                    ours.append(platoon_solve(args.platoon, f)["solve_time_us"])
                    status, objective, time_us, _ = gurobi_solve(env, lp, params)
                    theirs.append(time_us)
                    if answer[1] is not None and objective is not None:
                        # Signed: positive when Gurobi's optimum is the lower one.
                        gap = (answer[1] - objective) / max(1.0, abs(objective))
                        worst = max(worst, gap, key=abs)
                    if not agree(answer, (status, objective)):
                        disagree.append({"file": f.name, "platoon": answer,
                                         "gurobi": [status, objective]})
                ratios = [t / o for t, o in zip(theirs, ours)]
                row = {
                    "platoon_us": {q: percentile(ours, p) for q, p in
                                   [("p50", 0.5), ("p99", 0.99), ("max", 1.0)]},
                    "gurobi_us": {q: percentile(theirs, p) for q, p in
                                  [("p50", 0.5), ("p99", 0.99), ("max", 1.0)]},
                    "ratio_median": percentile(ratios, 0.5),
                    "ratio_min": min(ratios),
                    "p99_ratio": percentile(theirs, 0.99) / percentile(ours, 0.99),
                    "largest_objective_difference": worst,
                    "disagreements": disagree,
                }
                corpus["rounds"].append(row)
                fmt = lambda d: "/".join(f"{d[q] / 1e3:.3f}" for q in ("p50", "p99", "max"))
                print(f"{folder.name:<22} {len(files):>4} {r + 1:>5}  {fmt(row['platoon_us']):>21}  "
                      f"{fmt(row['gurobi_us']):>21}  {row['ratio_median']:>9.1f} "
                      f"{row['p99_ratio']:>7.1f}  {worst:>8.1e}  {len(disagree)}")
                for d in disagree:
                    print(f"    {d['file']}: platoon {d['platoon']}, Gurobi {d['gurobi']}")
            report["corpora"].append(corpus)
    if args.json:
        pathlib.Path(args.json).write_text(json.dumps(report, indent=1))


if __name__ == "__main__":
    main()
