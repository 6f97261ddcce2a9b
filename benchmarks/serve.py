"""The studio's speed (`synth serve`), each part against a baseline in the same run.

1. Redraw: a slider move on a tendon finger, from the input event to the redrawn page (drawing, forces
   against theta2, grasp-state plane, mu*, verdicts, warnings), measured in Chromium by the page itself
   (window.synthRedraws), every move awaited. Baseline: what `synth analyze --plot` does for the same
   finger, the three matplotlib figures drawn and saved as PNG in memory after synth.analyze.
2. Load: N analyze requests, C at a time, on loopback to a `synth serve` process; errors, median and p95.

Needs the serve extra, playwright and Debian's chromium (apt-get install chromium).
"""
from __future__ import annotations

import argparse
import io
import json
import statistics
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from urllib.error import HTTPError
from urllib.request import Request, urlopen

import numpy as np

import synth
from synth.plots.figures import finger_figure, forces_figure, grasp_state_plane_figure

ROOT = Path(__file__).resolve().parents[1]
FINGER = ROOT / "synth/serve/example_finger.toml"  # the studio's example: a tendon finger and two cylinders
AIM_MS = 100.0


def start_server() -> tuple[subprocess.Popen, str]:
    """`synth serve --port 0` in a child process; its URL from the line it prints once it listens."""
    proc = subprocess.Popen([sys.executable, "-m", "synth", "serve", str(FINGER), "--port", "0"],
                            stdout=subprocess.PIPE, text=True)
    line = proc.stdout.readline()  # blocks until the server has bound its socket
    return proc, line.split("open ", 1)[1].split()[0].rstrip("/")


def baseline_redraw(n: int) -> list[float]:
    """ms of synth.analyze plus the three figures of `analyze --plot`, saved as PNG in memory."""
    f = synth.load(FINGER)
    c = f.contacts[0]
    o = f.object_at(c)
    out = []
    for i in range(n):
        g = synth.with_parameters(f, {"distal_pulley_radius": 0.003 + 0.002 * i / n})
        t = time.perf_counter()
        synth.analyze(g)
        for fig in (finger_figure(g.design, g.contacts[0], o[1], o[0], g.palm), forces_figure(g.design, g.contacts),
                    grasp_state_plane_figure(g.design)):
            fig.savefig(io.BytesIO(), format="png", dpi=100)
        out.append(1e3 * (time.perf_counter() - t))
    return out


def browser_redraw(url: str, n: int) -> tuple[list[float], list[float]]:
    """(page redraw ms, /api/view server ms) over n slider moves, each awaited before the next."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path="/usr/bin/chromium")
        pg = b.new_page(viewport={"width": 1500, "height": 1000})
        pg.goto(url + "/")
        pg.wait_for_selector("body[data-ready='1']")
        pg.evaluate("window.synthRedraws.length = 0")
        for i in range(n):
            value = f"{3 + 2 * (i + 1) / n:.4f}"  # 3 .. 5 mm
            pg.fill("input[type=range][name=distal_pulley_radius]", value)
            pg.wait_for_function(f"window.synthRedraws.length >= {i + 1}")
        page_ms = pg.evaluate("window.synthRedraws")
        server_ms = [e["duration"] for e in pg.evaluate(
            "performance.getEntriesByType('resource').filter(e => e.name.endsWith('/api/view'))"
            ".map(e => ({duration: e.responseEnd - e.requestStart}))")][-n:]
        b.close()
    return page_ms, server_ms


def load_test(url: str, n: int, concurrency: int) -> tuple[list[float], int]:
    body = json.dumps({"toml": FINGER.read_text()}).encode()

    def one(_):
        t = time.perf_counter()
        try:
            with urlopen(Request(url + "/api/analyze", body, {"content-type": "application/json"}), timeout=60) as r:
                ok = r.status == 200 and "mu_star" in json.loads(r.read())
        except (HTTPError, OSError):
            ok = False
        return 1e3 * (time.perf_counter() - t), ok

    with ThreadPoolExecutor(concurrency) as ex:
        rows = list(ex.map(one, range(n)))
    return [ms for ms, _ in rows], sum(not ok for _, ok in rows)


def _q(v, p):
    return float(np.percentile(v, p))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=50, help="slider moves (and baseline redraws)")
    ap.add_argument("--requests", type=int, default=100)
    ap.add_argument("--concurrency", type=int, default=8)
    args = ap.parse_args()
    proc, url = start_server()
    try:
        page, server = browser_redraw(url, args.moves)
        base = baseline_redraw(args.moves)
        print(f"redraw after a slider move ({FINGER.name}, tendon, {args.moves} moves, each awaited):")
        print(f"  studio, input event to redrawn page: median {statistics.median(page):.1f} ms, p95 {_q(page, 95):.1f} "
              f"ms, max {max(page):.1f} ms (aim <= {AIM_MS:g} ms: {'met' if _q(page, 95) <= AIM_MS else 'NOT met'} at p95)")
        print(f"  of which /api/view on the server (request to response): median {statistics.median(server):.1f} ms")
        print(f"  baseline, synth.analyze + the three figures of analyze --plot (matplotlib, PNG): median "
              f"{statistics.median(base):.1f} ms, p95 {_q(base, 95):.1f} ms")
        print(f"  ratio baseline / studio (medians): {statistics.median(base) / statistics.median(page):.1f}x")
        lat, errors = load_test(url, args.requests, args.concurrency)
        print(f"load: {args.requests} POST /api/analyze, {args.concurrency} at a time on loopback: {errors} errors, "
              f"median {statistics.median(lat):.1f} ms, p95 {_q(lat, 95):.1f} ms, max {max(lat):.1f} ms")
    finally:
        proc.terminate()
        proc.wait(10)


if __name__ == "__main__":
    main()
