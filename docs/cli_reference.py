"""Write docs/cli.md from the CLI's own argument parser: python docs/cli_reference.py > docs/cli.md"""
import os

from synth.app.cli import _parser


def markdown() -> str:
    os.environ["COLUMNS"] = "100"  # argparse wraps at the terminal width: fix it for a stable page
    ap = _parser()
    out = ["# CLI reference", "",
           "Generated from the parser by `python docs/cli_reference.py > docs/cli.md` (a test checks it is current).",
           "Exit codes: 0 a result, 1 an infeasible or unmet requirement (or a simulation that contradicts the",
           "analysis), 2 bad input (one line naming the field, the value and the fix), 130 interrupted.", "",
           "```text", ap.format_help().rstrip(), "```", ""]
    sub = next(a for a in ap._actions if a.__class__.__name__ == "_SubParsersAction")
    for name, p in sub.choices.items():
        out += [f"## synth {name}", "", "```text", p.format_help().rstrip(), "```", ""]
    return "\n".join(out)


if __name__ == "__main__":
    print(markdown(), end="")
