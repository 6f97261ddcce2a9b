"""Catalogues of standard parts: plain CSV files with units in the header.

Format: '#' lines are comments; the first other line is the header ``part,<column> [unit],...``;
each row is a part name and its values. Shipped catalogues (``importlib.resources``):

  gt2_pulleys      GT2 timing pulleys, 16–80 teeth: pitch radius = teeth × 1 mm / π
  r40_lengths      Renard R40 preferred numbers, 10–95 mm (40 values)
  r20_lengths      Renard R20 preferred numbers, 10–90 mm (20 values)
  torsion_springs  music-wire torsion springs computed from k = E d⁴/(64 D n) (see the file)

A requirements file may name one of these or a path to its own file.
"""
from __future__ import annotations

import csv
import io
import math
import re
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import numpy as np

from ...model import units
from ...model.errors import CatalogueError, InputError
from .. import read_text

SHIPPED = ("gt2_pulleys", "r40_lengths", "r20_lengths", "torsion_springs")
COLUMN_KIND = {"pitch_radius": "length", "radius": "length", "length": "length", "stiffness": "stiffness",
               "max_deflection": "angle"}
_HEADER = re.compile(r"^\s*([a-z_]+)\s*\[(.+)\]\s*$")


@dataclass(frozen=True)
class Catalogue:
    """Parts (names) and their values in SI, one array per column, sorted by the first column."""

    name: str
    parts: tuple[str, ...]
    columns: dict[str, np.ndarray]

    def column(self, kind: str) -> str:
        """The name of the first column of unit kind `kind` ("length", "stiffness", "angle"); CatalogueError if there
        is none."""
        for c in self.columns:
            if COLUMN_KIND[c] == kind:
                return c
        raise CatalogueError(f"catalogue {self.name}", self.name, f"has no {kind} column",
                             "add a column like 'length [mm]'")

    def subset(self, keep: np.ndarray) -> "Catalogue":
        """The catalogue with only the parts where the boolean mask `keep` is True (order kept)."""
        return Catalogue(self.name, tuple(p for p, k in zip(self.parts, keep) if k),
                         {c: v[keep] for c, v in self.columns.items()})


def _read_text(ref, base: Path | None) -> tuple[str, str]:
    if not isinstance(ref, str) or not ref or "\x00" in ref or len(ref) > 1024:
        raise CatalogueError("catalogue", ref, "must name a shipped catalogue or a CSV file",
                             f"write it as a string, one of {', '.join(SHIPPED)} or a path")
    if ref in SHIPPED:
        return ref, resources.files(__package__).joinpath(f"{ref}.csv").read_text(encoding="utf-8")
    p = Path(ref)
    if not p.is_absolute() and base is not None:
        p = base / p
    if not p.is_file() and not p.exists():
        raise CatalogueError("catalogue", ref, "is neither a shipped catalogue nor a readable file",
                             f"use one of {', '.join(SHIPPED)} or a path to a CSV file")
    try:
        return str(p), read_text(p, "catalogue")
    except InputError as e:
        raise CatalogueError("catalogue", ref, e.problem, e.fix) from None


def _si(text: str, kind: str, where: str) -> float:
    try:
        return units.parse(text, kind, where)
    except InputError as e:
        raise CatalogueError(where, text, e.problem, e.fix) from None


def load(ref: str, base: Path | None = None) -> Catalogue:
    """Read and check a catalogue. Errors name the file, the row (line number) and the column."""
    name, text = _read_text(ref, base)
    try:
        rows = [(i + 1, r) for i, r in enumerate(csv.reader(io.StringIO(text)))
                if r and not r[0].lstrip().startswith("#")]
    except csv.Error as e:
        raise CatalogueError(f"{name}", ref, f"is not a readable CSV file ({e})", "fix the quoting or the field") from None
    if not rows:
        raise CatalogueError(f"{name}", ref, "has no header and no parts", "see synth/catalogues/__init__.py")
    line, header = rows[0]
    if len(header) < 2:
        raise CatalogueError(f"{name}: row {line}", ",".join(header), "has no value column",
                             "add a column like 'length [mm]' after part")
    if header[0].strip() != "part":
        raise CatalogueError(f"{name}: row {line}, column 1", header[0], "must be 'part'", "start the header with part")
    cols = []
    for j, h in enumerate(header[1:], start=2):
        m = _HEADER.match(h)
        if not m:
            raise CatalogueError(f"{name}: row {line}, column {j}", h, "has no unit",
                                 "write the header as 'length [mm]'")
        col, unit = m.group(1), m.group(2)
        if col not in COLUMN_KIND:
            raise CatalogueError(f"{name}: row {line}, column {j}", col, "is not a known column",
                                 f"use one of {', '.join(COLUMN_KIND)}")
        _si(f"1 {unit}", COLUMN_KIND[col], f"{name}: row {line}, column {j}")
        cols.append((col, unit))
    parts, values, seen_names, seen_values = [], [], {}, {}
    for line, r in rows[1:]:
        if len(r) != len(header):
            raise CatalogueError(f"{name}: row {line}", ",".join(r), f"has {len(r)} fields, the header {len(header)}",
                                 "give one value per column")
        part = r[0].strip()
        if part in seen_names:
            raise CatalogueError(f"{name}: row {line}, column 1", part,
                                 f"duplicates the part of row {seen_names[part]}", "give each part once")
        vals = []
        for j, ((col, unit), raw) in enumerate(zip(cols, r[1:]), start=2):
            x = units.number(raw)
            if x is None:
                raise CatalogueError(f"{name}: row {line}, column {j} ({col})", raw, "is not a number",
                                     f"write a plain number in {unit}")
            if not math.isfinite(x) or x <= 0:
                raise CatalogueError(f"{name}: row {line}, column {j} ({col})", raw, "must be a positive number",
                                     "remove the row or fix the value")
            vals.append(_si(f"{x!r} {unit}", COLUMN_KIND[col], f"{name}: row {line}, column {j}"))
        key = tuple(vals)
        if key in seen_values:
            raise CatalogueError(f"{name}: row {line}", part, f"duplicates the values of row {seen_values[key]}",
                                 "give each part once")
        seen_names[part], seen_values[key] = line, line
        parts.append(part)
        values.append(vals)
    if not parts:
        raise CatalogueError(f"{name}", ref, "has a header but no parts", "add rows")
    arr = np.array(values)
    order = np.argsort(arr[:, 0], kind="stable")
    return Catalogue(Path(name).stem, tuple(parts[i] for i in order),
                     {c: arr[order, j] for j, (c, _) in enumerate(cols)})
