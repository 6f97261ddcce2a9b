"""`synth` command line. Exit codes: 0 result, 1 infeasible or unmet requirement, 2 bad input."""
from __future__ import annotations

import argparse
import math
import json
import sys

from .errors import Infeasible, InputError


def _analyze(args) -> int:
    from .io import load_analysis
    from .report import analyze, summary

    report = analyze(load_analysis(args.file))
    print(json.dumps(report, indent=2) if args.json else summary(report))
    return 0


def _design(args) -> int:
    from pathlib import Path

    from .io import design_toml, load_requirements
    from .report import outcome_dict, outcome_summary
    from .synthesize import synthesize

    req = load_requirements(args.file)
    out = synthesize(req)
    res = outcome_dict(req, out)
    if args.out:
        d = Path(args.out)
        d.mkdir(parents=True, exist_ok=True)
        (d / "design.json").write_text(json.dumps(res, indent=2))
        if res["design"] is not None:
            text = design_toml((out.req or req).design(out.result.x))
            for t in res["verification"].get("targets", []):
                if t["on_finger"]:
                    text += (f'\n[[contacts]]\nk1 = "{t["k1"] * 1e3:.12g} mm"\nk2 = "{t["k2"] * 1e3:.12g} mm"\n'
                             f'theta2 = "{math.degrees(t["theta2"]):.12g} deg"\n')
            (d / "design.toml").write_text(text)
    print(json.dumps(res, indent=2) if args.json else outcome_summary(res))
    if not out.success:
        print(f"synth: infeasible: {out.message}", file=sys.stderr)
        return 1
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="synth", description="Design and analyse 2-phalanx underactuated fingers.")
    sub = ap.add_subparsers(dest="command", required=True)
    a = sub.add_parser("analyze", help="everything the paper can say about one finger file")
    a.add_argument("file", help="finger file (TOML), see README")
    a.add_argument("--json", action="store_true", help="print one JSON object in SI units")
    a.set_defaults(run=_analyze)
    d = sub.add_parser("design", help="requirements file -> a verified finger design (the main job)")
    d.add_argument("file", help="requirements file (TOML), see README")
    d.add_argument("--json", action="store_true", help="print one JSON object in SI units")
    d.add_argument("--out", metavar="DIR", help="write DIR/design.json and DIR/design.toml (for synth analyze)")
    d.set_defaults(run=_design)
    args = ap.parse_args(argv)
    try:
        return args.run(args)
    except InputError as e:
        print(f"synth: error: {e}", file=sys.stderr)
        return 2
    except Infeasible as e:
        print(f"synth: infeasible: {e}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(main())
