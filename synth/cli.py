"""`synth` command line. Exit codes: 0 result, 1 infeasible or unmet requirement, 2 bad input."""
from __future__ import annotations

import argparse
import json
import sys

from .errors import Infeasible, InputError


def _analyze(args) -> int:
    from .io import load_analysis
    from .report import analyze, summary

    report = analyze(load_analysis(args.file))
    print(json.dumps(report, indent=2) if args.json else summary(report))
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="synth", description="Design and analyse 2-phalanx underactuated fingers.")
    sub = ap.add_subparsers(dest="command", required=True)
    a = sub.add_parser("analyze", help="everything the paper can say about one finger file")
    a.add_argument("file", help="finger file (TOML), see README")
    a.add_argument("--json", action="store_true", help="print one JSON object in SI units")
    a.set_defaults(run=_analyze)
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
