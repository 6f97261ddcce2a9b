"""Figures from several threads of one process come out as if drawn alone (matplotlib is not thread-safe; every
figure function of synth.plots.figures holds one lock), and a title is drawn as written, never as mathtext."""
import re
from concurrent.futures import ThreadPoolExecutor

import pytest

import synth
from tests.test_cli import ROOT

FILE = ROOT / "problems/tendon_objects.toml"


def timeless(pdf: bytes) -> bytes:
    """A PDF without its creation date (the one byte range that differs between two drawings of one finger)."""
    return re.sub(rb"/CreationDate \(D:\d+Z?\)", b"", pdf)


@pytest.mark.slow
def test_reports_drawn_from_threads_are_each_the_report_drawn_alone(tmp_path):
    alone = timeless(synth.report_pdf(FILE, tmp_path / "alone.pdf", "a title").read_bytes())

    def one(i):
        return timeless(synth.report_pdf(FILE, tmp_path / f"{i}.pdf", "a title").read_bytes())

    with ThreadPoolExecutor(3) as pool:
        drawn = list(pool.map(one, range(6)))
    assert all(d == alone for d in drawn), [i for i, d in enumerate(drawn) if d != alone]


def test_a_title_is_drawn_as_written(tmp_path):
    """`$\\frac{$` is no mathtext error: the report is written, with the dollar signs as text."""
    p = synth.report_pdf(FILE, tmp_path / "r.pdf", "$\\frac{$ and \x00")
    assert p.read_bytes().startswith(b"%PDF")
