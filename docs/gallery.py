"""Make the figures of docs/gallery.md from problems/: python docs/gallery.py [--no-studio]

Every figure kind a command draws: analyze --plot (2 and 3 phalanges), atlas, robust --plot, pareto --plot, the
report's pages, a drawing, and the studio (a screenshot through Playwright and Debian's Chromium at
/usr/bin/chromium). Each PNG is downscaled and palette-reduced into docs/gallery/ so that the pages stay small;
the full-size originals go to a temporary directory and are not kept.
"""
from __future__ import annotations

import argparse
import contextlib
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs/gallery"
WIDTH = 820  # px: the docs' content width
P = ROOT / "problems"


def synth(*args) -> None:
    from synth.app.cli import main

    rc = main([str(a) for a in args])
    if rc not in (0, 1):
        raise SystemExit(f"synth {' '.join(map(str, args))}: exit code {rc}")


def small(src: Path, name: str, width: int = WIDTH, colours: int = 256) -> Path:
    """src downscaled to ``width`` px and reduced to a palette, as docs/gallery/NAME.png."""
    from PIL import Image

    img = Image.open(src).convert("RGB")
    if img.width > width:
        img = img.resize((width, round(img.height * width / img.width)), Image.LANCZOS)
    out = OUT / f"{name}.png"
    img.quantize(colors=colours, method=Image.Quantize.FASTOCTREE).save(out, optimize=True)
    return out


def pdf_pages(pdf: Path, tmp: Path) -> list[Path]:
    import pypdfium2

    pages = []
    for i, page in enumerate(pypdfium2.PdfDocument(str(pdf))):
        p = tmp / f"{pdf.stem}-{i + 1}.png"
        page.render(scale=110 / 72).to_pil().save(p)
        pages.append(p)
    return pages


def studio(tmp: Path) -> None:
    """A screenshot of the studio's analysis view on problems/tendon_objects.toml."""
    from playwright.sync_api import sync_playwright

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    server = subprocess.Popen([sys.executable, "-m", "synth", "serve", str(P / "tendon_objects.toml"), "--port",
                               str(port)], cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        for _ in range(100):
            with contextlib.suppress(OSError), socket.create_connection(("127.0.0.1", port), timeout=0.2):
                break
            time.sleep(0.1)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path="/usr/bin/chromium")
            page = browser.new_page(viewport={"width": 1400, "height": 900})
            page.goto(f"http://127.0.0.1:{port}/")
            page.wait_for_selector("[data-testid=finger-drawing]")
            page.wait_for_timeout(800)
            page.screenshot(path=str(tmp / "studio.png"))
            browser.close()
    finally:
        server.terminate()
        server.wait(10)
    small(tmp / "studio.png", "studio", width=1000)


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-studio", action="store_true", help="skip the studio's screenshot (needs Chromium)")
    args = ap.parse_args(argv)
    OUT.mkdir(exist_ok=True)
    with tempfile.TemporaryDirectory() as t:
        tmp = Path(t)
        synth("analyze", P / "fig5_tendon.toml", "--plot", tmp / "fig5")
        small(tmp / "fig5/finger_contact_0.png", "analyze_finger")
        small(tmp / "fig5/forces_vs_theta2.png", "analyze_forces")
        small(tmp / "fig5/grasp_state_plane.png", "analyze_grasp_state_plane")
        synth("analyze", P / "three_phalanx_tendon.toml", "--plot", tmp / "chain")
        small(tmp / "chain/phalanges_contacts.png", "chain_contacts")
        small(tmp / "chain/phalanges_box.png", "chain_box")
        synth("atlas", P / "soft_gripper.toml", "--vary", "r2/r1=0.05:0.95:31", "--vary", "l2/l1=0.3:2:29",
              "--metric", "mu_star", "--out", tmp / "atlas", "--json")
        small(tmp / "atlas/atlas.png", "atlas")
        synth("robust", P / "robust_linkage.toml", "--samples", "500", "--plot", tmp / "robust", "--json")
        small(tmp / "robust/histograms.png", "robust_histograms")
        small(tmp / "robust/tornado.png", "robust_tornado")
        synth("pareto", P / "pareto_tendon.toml", "--objectives", "isotropy_error,length", "--points", "7",
              "--plot", tmp / "pareto", "--json")
        small(tmp / "pareto/pareto.png", "pareto")
        synth("design", P / "design_multi_object.toml", "--report", tmp / "report.pdf", "--json")
        for i, page in enumerate(pdf_pages(tmp / "report.pdf", tmp)[:2]):
            small(page, f"report_page_{i + 1}", width=620)
        synth("design", P / "design_infeasible.toml", "--report", tmp / "infeasible.pdf", "--json")
        small(pdf_pages(tmp / "infeasible.pdf", tmp)[0], "report_infeasible", width=620)
        synth("export", P / "linkage_spring.toml", "--format", "svg", "--out", OUT / "drawing.svg")
        if not args.no_studio and shutil.which("/usr/bin/chromium"):
            studio(tmp)
    total = sum(p.stat().st_size for p in OUT.iterdir())
    print(f"docs/gallery: {len(list(OUT.iterdir()))} files, {total / 1e6:.2f} MB")


if __name__ == "__main__":
    main()
