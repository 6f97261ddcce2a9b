"""A tendon catalogue of ≥ 10⁹ choices enumerated on a local two-worker dask cluster, against branch and bound.

problems/design_catalogue_tendon.toml (three grasps, force bounds, closing-ejection free, best isotropy) with its
catalogues replaced by N proximal pulleys × N distal pulleys × N springs (N = 1000: 10⁹ choices). The radii and
stiffnesses are drawn at random (seeded) so that no two pulley pairs share a ratio: the optimum is unique. The
enumeration runs on a LocalCluster of 2 workers, one thread each (`synth design --scheduler` does the same on any
cluster); branch and bound on IPOPT relaxations (what `synth design` uses past 10⁷ choices without a cluster) runs
here. Both must give the same parts; the script prints the time of each and the peak resident memory of each worker.

    python benchmarks/catalogue_dask.py [--size N] [--workers W]
"""
from __future__ import annotations

import argparse
import math
import resource
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from synth.files.requirements_file import load_requirements
from synth.synthesis.solvers import catalogue as cat
from synth.synthesis.synthesize import synthesize

ROOT = Path(__file__).resolve().parents[1]


def requirements(folder: Path, n: int):
    rng = np.random.default_rng(0)
    r1 = np.sort(rng.uniform(10.0, 30.0, n))
    r2 = np.sort(rng.uniform(2.0, 12.0, n))
    ks = np.sort(rng.uniform(0.05, 3.0, n))
    (folder / "p1.csv").write_text("part,pitch_radius [mm]\n" + "".join(f"A{i},{v:.9f}\n" for i, v in enumerate(r1)))
    (folder / "p2.csv").write_text("part,pitch_radius [mm]\n" + "".join(f"B{i},{v:.9f}\n" for i, v in enumerate(r2)))
    (folder / "s.csv").write_text("part,stiffness [N*mm/rad],max_deflection [deg]\n"
                                  + "".join(f"S{i},{v:.9f},180\n" for i, v in enumerate(ks)))
    text = (ROOT / "problems/design_catalogue_tendon.toml").read_text()
    text = text.replace('proximal_pulley_radius = { catalogue = "gt2_pulleys" }',
                        'proximal_pulley_radius = { catalogue = "p1.csv" }')
    text = text.replace('distal_pulley_radius = { catalogue = "gt2_pulleys" }',
                        'distal_pulley_radius = { catalogue = "p2.csv" }')
    text = text.replace('spring_stiffness = { catalogue = "torsion_springs" }', 'spring_stiffness = { catalogue = "s.csv" }')
    (folder / "r.toml").write_text(text)
    return load_requirements(folder / "r.toml")


def peak_rss_mib() -> float:
    """Peak resident memory of this process [MiB] (ru_maxrss is in KiB on Linux)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=1000, help="parts in each of the three catalogues (choices: N³)")
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    from dask.distributed import Client, LocalCluster

    with tempfile.TemporaryDirectory() as tmp:
        req = requirements(Path(tmp), args.size)
        n = cat.n_choices(req)
        print(f"{args.size} x {args.size} pulleys x {args.size} springs = {n:.3g} choices; "
              f"{math.ceil(args.size ** 2 / max(1, cat.TASK // args.size))} tasks of <= {cat.TASK:.2g} choices, "
              f"<= {cat.IN_FLIGHT} in flight")
        relaxed = replace(req.relaxed(), objective="best_isotropy", norm="max")
        t = time.perf_counter()
        cont = synthesize(relaxed)
        t_cont = time.perf_counter() - t
        vc = relaxed.values(np.asarray(cont.result.x, float))
        print(f"continuous optimum: {t_cont:.2f} s, isotropy error {cont.verification.isotropy_error:.6g} N")
        bb = cat.branch_and_bound(req, cont.result.x, k=1)
        print(f"branch and bound (here, one core): {bb.wall_time_s:.2f} s, {bb.nodes} nodes, {bb.leaves} leaves -> "
              f"{list(bb.best.parts.values())}, objective {bb.best.value:.9g}")
        with LocalCluster(n_workers=args.workers, threads_per_worker=1, dashboard_address=None) as cluster, \
                Client(cluster) as client:
            last = [0.0]

            def progress(done, total):
                if time.perf_counter() - last[0] > 10 or done == total:
                    last[0] = time.perf_counter()
                    print(f"  {done / total:6.1%} of {total:.3g} choices", file=sys.stderr, flush=True)

            en = cat.enumerate_parts(req, k=1, ref=vc, executor=client.get_executor(), progress=progress)
            peaks = client.run(peak_rss_mib)
        print(f"enumeration on {args.workers} dask workers: {en.wall_time_s:.1f} s ({n / en.wall_time_s:.3g} choices/s) "
              f"-> {list(en.best.parts.values())}, objective {en.best.value:.9g}")
        print("peak resident memory per worker: " + ", ".join(f"{v:.0f} MiB" for v in peaks.values())
              + f"; client {peak_rss_mib():.0f} MiB")
        same = en.best.parts == bb.best.parts
        print(f"same optimum as branch and bound: {'yes' if same else 'NO'} "
              f"(objectives differ by {abs(en.best.value - bb.best.value):.2g}); "
              f"time ratio enumeration/B&B = {en.wall_time_s / bb.wall_time_s:.0f}")


if __name__ == "__main__":
    main()
