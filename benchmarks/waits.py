"""The waits of issue 33 as whole processes, each beside the start-up it is measured against: a process that only
imports numpy, scipy.special and casadi. Runs are interleaved (start-up, then each command, repeated), so that a
loaded machine slows all of them alike; the medians and their ratio to the start-up's median are printed, for wall
time and for CPU time (user + system).

    python benchmarks/waits.py [--runs 3] [--before DIR] [--only TEXT]

``--before DIR``: also run each synth command from another checkout (e.g. `git archive 236a0d7 | tar -x -C DIR`, the
code before issue 33), interleaved with this one's, and print the ratio of the two.

Python's default bytecode cache is on for every process (PYTHONDONTWRITEBYTECODE is dropped from the environment)
and one untimed run of each command comes first, as a designer's second run meets it: the dependencies' bytecode is
compiled at install, synth's (an editable install) at its first run.

The clearance file is benchmarks/data/clearance_infeasible.toml (benchmarks/diagnosis.py also times it with the
deletion filter it replaced); benchmarks/data/robust_multi_object.toml is the README's design with three tolerance
bands (robust synthesis, 8 corners; over 300 s before the corners' sampled blocks joined IPOPT's working set).
"""
from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
COMMANDS = {
    "start-up (import numpy, scipy.special, casadi)": [PY, "-c", "import numpy, scipy.special, casadi"],
    "synth design benchmarks/data/clearance_infeasible.toml (exit 1)":
        [PY, "-m", "synth", "design", "benchmarks/data/clearance_infeasible.toml"],
    "synth design problems/three_phalanx_catalogue_design.toml":
        [PY, "-m", "synth", "design", "problems/three_phalanx_catalogue_design.toml"],
    "synth robust problems/robust_linkage.toml --samples 2000":
        [PY, "-m", "synth", "robust", "problems/robust_linkage.toml", "--samples", "2000"],
    "synth design problems/design_multi_object.toml (the README's main design)":
        [PY, "-m", "synth", "design", "problems/design_multi_object.toml"],
    "synth design benchmarks/data/robust_multi_object.toml (3 tolerances, 8 corners)":
        [PY, "-m", "synth", "design", "benchmarks/data/robust_multi_object.toml"],
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--before", type=Path, default=None, help="a checkout of the code to compare with")
    ap.add_argument("--only", default="", help="time only the commands whose text holds this (and the start-up)")
    args = ap.parse_args()
    trees = {"now": ROOT} | ({"before": args.before.resolve()} if args.before else {})
    times: dict[tuple[str, str], list[float]] = {}
    cpu: dict[tuple[str, str], list[float]] = {}
    clean = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}
    for run in range(-1, args.runs):  # run -1: the untimed warm-up
        for name, cmd in COMMANDS.items():
            for tree, root in trees.items():
                if (tree != "now" and cmd[1] != "-m") or (cmd[1] == "-m" and args.only not in name):
                    continue  # the start-up process is the same for both
                env = clean | {"PYTHONPATH": str(root)}
                path = root / "benchmarks/data/clearance_infeasible.toml"
                if tree != "now" and not path.exists():
                    path.parent.mkdir(parents=True, exist_ok=True)
                    path.write_text((ROOT / "benchmarks/data/clearance_infeasible.toml").read_text())
                t, c = time.perf_counter(), _children_cpu()
                subprocess.run(cmd, env=env, cwd=root, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
                if run >= 0:
                    times.setdefault((name, tree), []).append(time.perf_counter() - t)
                    cpu.setdefault((name, tree), []).append(_children_cpu() - c)
    base = statistics.median(times[(next(iter(COMMANDS)), "now")])
    base_cpu = statistics.median(cpu[(next(iter(COMMANDS)), "now")])
    print(f"{'command':78} {'code':6} {'median s':>8} {'range s':>13} {'x start-up':>10} {'CPU s':>6} {'x':>5}")
    for (name, tree), ts in times.items():
        m, mc = statistics.median(ts), statistics.median(cpu[(name, tree)])
        ratio = ""
        if tree == "before":
            ratio = f"  before/now {m / statistics.median(times[(name, 'now')]):.1f}x"
        print(f"{name:78} {tree:6} {m:8.2f} {min(ts):6.2f}-{max(ts):<6.2f} {m / base:10.1f} {mc:6.2f} {mc / base_cpu:5.1f}"
              f"{ratio}")


def _children_cpu() -> float:
    """User + system CPU seconds of the child processes waited for so far (varies less with the machine's load than
    wall time)."""
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


if __name__ == "__main__":
    main()
