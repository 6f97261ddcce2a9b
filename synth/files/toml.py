"""One strict reader of TOML tables for every file format: each key is taken once, the rest are typos."""
from __future__ import annotations

import difflib
import math
import tomllib
from pathlib import Path

from .. import units
from ..errors import InputError
from . import read_text

_MISSING = object()


class Section:
    """One TOML table; `take` each key, then `done` rejects whatever is left (typos)."""

    def __init__(self, data, path: str, source: str = ""):
        if not isinstance(data, dict):
            raise InputError(path, data, "must be a table", f"write it as [{path}]")
        self.data, self.path, self.seen, self.source = data, path, set(), source  # source: the file's name

    def has(self, key: str) -> bool:
        return key in self.data

    def raw(self, key: str, default=_MISSING):
        self.seen.add(key)
        if key not in self.data:
            if default is _MISSING:
                typo = difflib.get_close_matches(key, [k for k in self.data if k not in self.seen], n=1)
                if typo:
                    raise InputError(self._where(typo[0]), self.data[typo[0]], "is not a known key",
                                     f"did you mean {key!r}?")
                raise InputError(self._where(key), None, "is missing", "add it to the file")
            return default
        return self.data[key]

    def _where(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def quantity(self, key: str, kind: str, default=_MISSING):
        v = self.raw(key, default)
        return v if v is default else units.parse(v, kind, f"{self.path}.{key}")

    def integer(self, key: str, default: int, lo: int, hi: int) -> int:
        v = self.raw(key, default)
        if not isinstance(v, int) or isinstance(v, bool) or not lo <= v <= hi:
            raise InputError(f"{self.path}.{key}", v, f"must be a whole number from {lo} to {hi}")
        return v

    def number(self, key: str, default: float, lo: float, hi: float) -> float:
        v = self.raw(key, default)
        if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v) or not lo <= v <= hi:
            raise InputError(f"{self.path}.{key}", v, f"must be a number from {lo:g} to {hi:g}")
        return float(v)

    def choice(self, key: str, options: tuple[str, ...], default=_MISSING) -> str:
        v = self.raw(key, default)
        if v not in options:
            raise InputError(f"{self.path}.{key}", v, "is not one of " + ", ".join(map(repr, options)),
                             f"use one of {', '.join(options)}")
        return v

    def section(self, key: str, default=_MISSING) -> "Section | None":
        v = self.raw(key, default)
        return None if v is None else Section(v, self._where(key))

    def done(self) -> None:
        for key in self.data:
            if key not in self.seen:
                near = difflib.get_close_matches(key, sorted(self.seen), n=1)
                fix = f"did you mean {near[0]!r}?" if near else "known keys: " + ", ".join(sorted(self.seen))
                raise InputError(self._where(key), self.data[key], "is not a known key", fix)


def read_toml(path: str | Path) -> Section:
    """A TOML file (bounded, UTF-8) as a Section; InputError for anything that is not TOML."""
    text = read_text(path)
    try:
        return Section(tomllib.loads(text), "", str(path))
    except tomllib.TOMLDecodeError as e:
        raise InputError("FILE", str(path), f"is not valid TOML ({e})", "fix the syntax") from None
    except RecursionError:
        raise InputError("FILE", str(path), "nests arrays or tables too deeply to read", "flatten it") from None
