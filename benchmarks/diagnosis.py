"""Infeasibility answers: the phase-one diagnosis (synth/synthesis/diagnosis.py) against the deletion filter it
replaces, on the same requirement sets, in the same run.

1. Whole processes: `synth design FILE` for the clearance file of issue 33 (benchmarks/data/clearance_infeasible.toml:
   two cylinders, [build] clearance and precision, the palm at 0), three runs each, beside a process that only
   imports numpy, scipy.special and casadi (the start-up the issue measures against), and beside the same command
   with the deletion filter (synth.synthesis.synthesize.DIAGNOSIS = "deletion"). Ratios are to that start-up.
2. A corpus of infeasible variants of the requirement files in problems/ (forces bounds no design meets, a palm and
   clearance no four-bar clears, a transmission-angle band): `synthesize` with each diagnosis in this process;
   the messages must be identical (best values, blocking bounds and all). Wall and CPU time in this process (CPU
   time varies less with the other load on the machine).
3. ``--breakdown``: where the clearance file's answer spends its time in one process: each question of the diagnosis
   (phase-one proofs and margin solves, with their IPOPT iterations and ms per iteration), the CasADi builds, and
   the rest (the main NLP's failed start, verification, the report).

    python benchmarks/diagnosis.py [--runs 3] [--skip-corpus] [--skip-processes] [--breakdown]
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
CLEAR = ROOT / "benchmarks/data/clearance_infeasible.toml"
PY = sys.executable
ENV = os.environ | {"PYTHONPATH": str(ROOT)}


def wall(cmd: list[str]) -> float:
    t = time.perf_counter()
    subprocess.run(cmd, env=ENV, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def processes(runs: int, files: list[Path]) -> None:
    base_cmd = [PY, "-c", "import numpy, scipy.special, casadi"]
    print("whole processes (s), interleaved, median of", runs)
    for f in files:
        new_cmd = [PY, "-m", "synth", "design", str(f)]
        old_cmd = [PY, "-c", "import sys; import synth.synthesis.synthesize as S; S.DIAGNOSIS = 'deletion'; "
                   "from synth.app.cli import main; sys.exit(main(['design', sys.argv[1]]))", str(f)]
        base, new, old = [], [], []
        for _ in range(runs):
            base.append(wall(base_cmd))
            new.append(wall(new_cmd))
            old.append(wall(old_cmd))
        b, n, o = (statistics.median(x) for x in (base, new, old))
        print(f"  {f.relative_to(ROOT)}: start-up {b:.2f} ({min(base):.2f}-{max(base):.2f}); "
              f"phase one {n:.2f} ({min(new):.2f}-{max(new):.2f}) = {n / b:.1f}x start-up; "
              f"deletion filter {o:.2f} ({min(old):.2f}-{max(old):.2f}) = {o / b:.1f}x; old/new {o / n:.1f}x")


def variants():
    """(name, TOML text) of infeasible variants of problems/ requirement files."""
    import tomllib

    for p in sorted((ROOT / "problems").glob("*.toml")):
        text = p.read_text()
        if "[parameters]" not in text or "catalogue" in text or "[tolerances]" in text:
            continue
        doc = tomllib.loads(text)
        forces = "[forces]" in text
        if forces:
            yield f"{p.stem}: forces.min 40 N", _set_table(text, "forces", {"min": '"40 N"', "max": None})
            yield f"{p.stem}: forces.max 0.2 N", _set_table(text, "forces", {"max": '"0.2 N"', "min": None})
        else:
            yield f"{p.stem}: forces.min 40 N", text + '\n[forces]\nmin = "40 N"\n'
        if doc.get("transmission", {}).get("type") == "linkage" and "stages" not in doc.get("transmission", {}):
            yield f"{p.stem}: transmission angle 70 deg", _set_table(text, "build", {"min_transmission_angle":
                                                                                        '"70 deg"'})
        if any("diameter" in t for t in doc.get("targets", [])):
            t2 = _set_table(text, "palm", {"height": '"0 mm"'})
            yield f"{p.stem}: palm 0 mm, clearance 4 mm", _set_table(t2, "build", {"clearance": '"4 mm"'})


def _set_table(text: str, table: str, keys: dict) -> str:
    """``text`` with [table] keys set (None: removed; the table added at the end if absent)."""
    lines = text.splitlines()
    if f"[{table}]" not in lines:
        return text + f"\n[{table}]\n" + "".join(f"{k} = {v}\n" for k, v in keys.items() if v is not None)
    i = lines.index(f"[{table}]")
    j = i + 1
    while j < len(lines) and not lines[j].startswith("["):
        j += 1
    body = [ln for ln in lines[i + 1:j] if ln.split("=")[0].strip() not in keys]
    return "\n".join(lines[: i + 1] + body + [f"{k} = {v}" for k, v in keys.items() if v is not None]
                     + lines[j:]) + "\n"


def corpus(tmp: Path) -> None:
    import synth.synthesis.synthesize as S
    from synth.files.requirements_file import load_requirements
    from synth.model.errors import SynthError

    print("corpus: synthesize() with each diagnosis, same process (after one untimed warm-up of each)")
    f = tmp / "variant.toml"
    f.write_text(next(variants())[1])
    for method in ("elastic", "deletion"):  # imports and plugin loads (cvxpy, IPOPT) out of the timings
        S.DIAGNOSIS = method
        S.synthesize(load_requirements(f))
    same = total = 0
    t_new = t_old = c_new = c_old = 0.0
    for name, text in variants():
        f = tmp / "variant.toml"
        f.write_text(text)
        try:
            req = load_requirements(f)
        except SynthError as e:
            print(f"  {name}: not a valid file ({e})")
            continue
        out = {}
        for method in ("elastic", "deletion"):
            S.DIAGNOSIS = method
            t, c = time.perf_counter(), time.process_time()
            o = S.synthesize(req)
            out[method] = (o.success, o.message, time.perf_counter() - t, time.process_time() - c)
        S.DIAGNOSIS = "elastic"
        (ok_n, msg_n, tn, cn), (ok_o, msg_o, to, co) = out["elastic"], out["deletion"]
        if ok_n and ok_o:
            print(f"  {name}: feasible ({tn:.2f} s, {to:.2f} s)")
            continue
        total += 1
        same += (ok_n, msg_n) == (ok_o, msg_o)
        t_new, t_old, c_new, c_old = t_new + tn, t_old + to, c_new + cn, c_old + co
        print(f"  {name}: {'same answer' if (ok_n, msg_n) == (ok_o, msg_o) else 'DIFFERENT'}; "
              f"phase one {tn:.2f} s (CPU {cn:.2f} s), deletion filter {to:.2f} s (CPU {co:.2f} s) "
              f"({to / tn:.1f}x, CPU {co / cn:.1f}x)")
        if (ok_n, msg_n) != (ok_o, msg_o):
            print(f"    phase one: {ok_n} {msg_n}\n    deletion:  {ok_o} {msg_o}")
    print(f"corpus: {same}/{total} infeasible answers identical; total {t_new:.1f} s against {t_old:.1f} s "
          f"({t_old / max(t_new, 1e-9):.1f}x); CPU {c_new:.1f} s against {c_old:.1f} s ({c_old / max(c_new, 1e-9):.1f}x)")


def breakdown() -> None:
    """Part 3: the clearance file's time in this process, by question (after one untimed warm-up run)."""
    import casadi as ca

    import synth.synthesis.diagnosis as D
    import synth.synthesis.synthesize as S
    from synth.files.requirements_file import load_requirements

    rows, builds = [], []

    def timed(fn, label):
        def run(*a, **k):
            nlp = a[0]
            t, it = time.perf_counter(), nlp.iterations
            out = fn(*a, **k)
            dt, di = time.perf_counter() - t, nlp.iterations - it
            rows.append((label(*a[1:], **k), dt, di))
            return out
        return run

    nlpsol = ca.nlpsol

    def build(*a, **k):
        t = time.perf_counter()
        out = nlpsol(*a, **k)
        builds.append((a[0], time.perf_counter() - t))
        return out

    S.synthesize(load_requirements(CLEAR))  # imports, plugin loads
    elastic, margin = D.DiagnosisNLP.elastic, D.DiagnosisNLP.margin
    D.DiagnosisNLP.elastic = timed(elastic, lambda keep, k: f"proof: {len(keep)} blocks ({', '.join(sorted(keep)[:2])}"
                                                            f"{', ...' if len(keep) > 2 else ''}), {k} starts")
    D.DiagnosisNLP.margin = timed(margin, lambda keep, target, k: f"margin of {target}, {k} starts")
    ca.nlpsol = build
    try:
        t, c = time.perf_counter(), time.process_time()
        out = S.synthesize(load_requirements(CLEAR))
        total, cpu = time.perf_counter() - t, time.process_time() - c
    finally:
        D.DiagnosisNLP.elastic, D.DiagnosisNLP.margin, ca.nlpsol = elastic, margin, nlpsol
    print(f"breakdown: {CLEAR.relative_to(ROOT)} in this process, {total:.2f} s (CPU {cpu:.2f} s), "
          f"success={out.success}")
    its = sum(r[2] for r in rows)
    for label, dt, di in rows:
        print(f"  {label}: {dt:.3f} s, {di} IPOPT iterations ({1e3 * dt / max(di, 1):.2f} ms each)")
    for name, dt in builds:
        print(f"  nlpsol {name}: {dt:.3f} s")
    spent = sum(r[1] for r in rows) + sum(b[1] for b in builds)
    print(f"  diagnosis questions {sum(r[1] for r in rows):.2f} s ({its} iterations), builds "
          f"{sum(b[1] for b in builds):.2f} s, the rest (main NLP start and ranking, diagnosis pool, verification, "
          f"report) {total - spent:.2f} s")


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--skip-corpus", action="store_true")
    ap.add_argument("--skip-processes", action="store_true")
    ap.add_argument("--breakdown", action="store_true", help="part 3 only")
    args = ap.parse_args()
    if args.breakdown:
        breakdown()
        return
    if not args.skip_processes:
        processes(args.runs, [CLEAR, ROOT / "problems/design_infeasible.toml"])
    if not args.skip_corpus:
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            corpus(Path(d))


if __name__ == "__main__":
    main()
