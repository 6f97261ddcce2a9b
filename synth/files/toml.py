"""One strict reader of TOML tables for every file format: each key is taken once, the rest are typos."""
from __future__ import annotations

import difflib
import json
import math
import re
import sys
import tomllib
from pathlib import Path

from ..model import units
from ..model.errors import InputError
from . import read_text

MISSING = object()
MAX_DIGITS = sys.get_int_max_str_digits() or 4300  # longer integers cannot be read


class Section:
    """One TOML table; `take` each key, then `done` rejects whatever is left (typos)."""

    def __init__(self, data, path: str, source: str = ""):
        if not isinstance(data, dict):
            raise InputError(path, data, "must be a table", f"write it as [{path}]")
        self.data, self.path, self.seen, self.source = data, path, set(), source  # source: the file's name
        self.asked: set[str] = set()  # keys asked about with `has`: known to this table even when absent

    def has(self, key: str) -> bool:
        """Whether the table has `key` (without taking it); the key counts as known for the typo suggestions."""
        self.asked.add(key)
        return key in self.data

    def _typo(self, key: str):
        """(written, meant): a key of the table that no reader took and that is nearest to a key this table knows
        (`key`, asked first, or one already asked about or taken), or None."""
        unseen = [k for k in self.data if k not in self.seen and k not in self.asked]
        for written in unseen:
            meant = difflib.get_close_matches(written, [key, *sorted((self.seen | self.asked) - {key})], n=1)
            if meant and meant[0] not in self.data:
                return written, meant[0]
        return None

    def raw(self, key: str, default=MISSING):
        """Take `key` and return its value as written; if it is missing, `default`, or InputError (naming a near key
        not yet taken as the likely typo) when there is no default."""
        self.seen.add(key)
        if key not in self.data:
            if default is MISSING:
                typo = difflib.get_close_matches(key, [k for k in self.data if k not in self.seen], n=1)
                if typo:
                    raise InputError(self._where(typo[0]), self.data[typo[0]], "is not a known key",
                                     f"did you mean {key!r}?")
                near = self._typo(key)  # e.g. diameetr: the table's other form (a cylinder), not the missing k1
                if near:
                    raise InputError(self._where(near[0]), self.data[near[0]], "is not a known key",
                                     f"did you mean {near[1]!r}?")
                raise InputError(self._where(key), None, "is missing", "add it to the file")
            return default
        return self.data[key]

    def _where(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def quantity(self, key: str, kind: str, default=MISSING):
        """Take `key` as a quantity of unit kind `kind`, parsed to SI (units.parse); a missing key gives `default` as
        it is."""
        v = self.raw(key, default)
        return v if v is default else units.parse(v, kind, f"{self.path}.{key}")

    def integer(self, key: str, default: int, lo: int, hi: int) -> int:
        """Take `key` as a whole number within [lo, hi] (`default` when missing; booleans rejected)."""
        v = self.raw(key, default)
        if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
            raise InputError(f"{self.path}.{key}", v, f"must be a whole number from {lo} to {hi}")
        return v

    def number(self, key: str, default: float, lo: float, hi: float) -> float:
        """Take `key` as a finite number within [lo, hi], as a float (`default` when missing; booleans rejected)."""
        v = self.raw(key, default)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or not lo <= v <= hi:
            raise InputError(f"{self.path}.{key}", v, f"must be a number from {lo:g} to {hi:g}")
        return float(v)

    def choice(self, key: str, options: tuple[str, ...], default=MISSING) -> str:
        """Take `key` as one of `options` (`default` when missing); InputError for anything else."""
        v = self.raw(key, default)
        if v not in options:
            raise InputError(f"{self.path}.{key}", v, "is not one of " + ", ".join(map(repr, options)),
                             f"use one of {', '.join(options)}")
        return v

    def section(self, key: str, default=MISSING) -> "Section | None":
        """Take `key` as a sub-table Section; None when it is missing and `default` is None."""
        v = self.raw(key, default)
        return None if v is None else Section(v, self._where(key))

    def done(self) -> None:
        """InputError for the first key never taken (a typo), with the nearest taken key or the known ones."""
        known = sorted(self.seen | self.asked)
        absent = [k for k in known if k not in self.data]  # a typo most likely stands for a key not written
        for key in self.data:
            if key not in self.seen:
                near = difflib.get_close_matches(key, absent, n=1) or difflib.get_close_matches(key, known, n=1)
                fix = f"did you mean {near[0]!r}?" if near else "known keys: " + ", ".join(known)
                raise InputError(self._where(key), self.data[key], "is not a known key", fix)


def take_name(root: Section) -> str | None:
    """The file's optional top-level ``name`` (a design's title in reports), else the stem of the file it came from
    ("problems/tendon_objects.toml" → "tendon_objects"); None for text with no file name."""
    v = root.raw("name", None)
    if v is not None:
        if not isinstance(v, str) or not v.strip() or len(v) > 80 or "\n" in v:
            raise InputError("name", v, "must be a one-line title of 1 to 80 characters",
                             'e.g. name = "two-phalanx gripper, rev B"')
        return v.strip()
    src = Path(root.source or "")
    return src.stem if src.suffix == ".toml" else None


def read_toml(path: str | Path) -> Section:
    """A TOML file (bounded, UTF-8) as a Section; InputError for anything that is not TOML."""
    return parse_toml(read_text(path), str(path))


def _is_json(text: str) -> bool:
    try:
        return isinstance(json.loads(text), (dict, list))
    except (ValueError, RecursionError):
        return False


def parse_toml(text: str, source: str) -> Section:
    """TOML text as a Section (``source``: the name errors give it); InputError for anything that is not TOML."""
    path = source
    try:
        return Section(tomllib.loads(text), "", source)
    except tomllib.TOMLDecodeError as e:
        if _is_json(text):
            raise InputError("FILE", str(path), "is JSON (e.g. the design.json of synth design --out), not TOML",
                             "give the finger file design.toml written beside it, or a TOML file") from None
        raise InputError("FILE", str(path), f"is not valid TOML ({e})", "fix the syntax") from None
    except RecursionError:
        raise InputError("FILE", str(path), "nests arrays or tables too deeply to read", "flatten it") from None
    except ValueError:  # Python refuses to read an integer of more than sys.get_int_max_str_digits() digits
        long = re.search(r"[0-9_]{%d,}" % MAX_DIGITS, text)
        line = f"line {text.count(chr(10), 0, long.start()) + 1}" if long else "a number"
        raise InputError("FILE", str(path), f"has a number of more than {MAX_DIGITS} digits ({line}), which "
                         "cannot be read", "no dimension needs that many digits; write it with "
                         "units, e.g. \"50 mm\"") from None
