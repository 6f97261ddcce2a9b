"""The waits of issue 33 as whole processes, each beside the start-up it is measured against: a process that only
imports numpy, scipy.special and casadi. Runs are interleaved (start-up, then each command, repeated), so that a
loaded machine slows all of them alike; the medians and their ratio to the start-up's median are printed.

    python benchmarks/waits.py [--runs 3]

The clearance file is benchmarks/data/clearance_infeasible.toml (benchmarks/diagnosis.py also times it with the
deletion filter it replaced).
"""
from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PY = sys.executable
ENV = os.environ | {"PYTHONPATH": str(ROOT)}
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
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    args = ap.parse_args()
    times: dict[str, list[float]] = {k: [] for k in COMMANDS}
    for _ in range(args.runs):
        for name, cmd in COMMANDS.items():
            t = time.perf_counter()
            subprocess.run(cmd, env=ENV, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
            times[name].append(time.perf_counter() - t)
    base = statistics.median(next(iter(times.values())))
    print(f"{'command':78} {'median s':>8} {'range s':>13} {'x start-up':>10}")
    for name, ts in times.items():
        m = statistics.median(ts)
        print(f"{name:78} {m:8.2f} {min(ts):6.2f}-{max(ts):<6.2f} {m / base:10.1f}")


if __name__ == "__main__":
    main()
