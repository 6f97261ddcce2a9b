"""Output paths: checked before any work is done, written atomically (a temporary file, then rename)."""
from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path

from ..model.errors import InputError


def out_dir(path, field: str) -> Path:
    """A directory that can be written to, created if missing; checked before solving."""
    if path is None or str(path).strip() == "":
        raise InputError(field, path, "is empty", "give a directory, e.g. out")
    p = Path(path)
    if p.exists() and not p.is_dir():
        raise InputError(field, str(p), "exists and is not a directory", "give a directory path")
    try:
        p.mkdir(parents=True, exist_ok=True)
        with tempfile.NamedTemporaryFile(dir=p, prefix=".synth-check-"):
            pass
    except OSError as e:
        raise InputError(field, str(p), f"cannot be written ({e.strerror or e})", "give a writable directory") from None
    return p


def out_file(path, field: str) -> Path:
    """A file path whose directory exists and can be written to; checked before any work."""
    if path is None or str(path).strip() == "":
        raise InputError(field, path, "is empty", "give a file name")
    p = Path(path)
    if p.is_dir():
        raise InputError(field, str(p), "is a directory", "give a file name")
    parent = p.parent if str(p.parent) else Path(".")
    if not parent.is_dir():
        raise InputError(field, str(p), f"cannot be written (no directory {parent})", "create the directory first")
    if not os.access(parent, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise InputError(field, str(p), "cannot be written (permission denied)", "give a writable path")
    return p


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def atomic(path, write) -> Path:
    """Call write(tmp) for a temporary file beside `path`, then rename it onto `path`.

    A kill leaves either the old file or the new one, never a partial file."""
    p = Path(path)
    fd, tmp = tempfile.mkstemp(dir=p.parent if str(p.parent) else ".", prefix=f".{p.name}.", suffix=p.suffix)
    os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes it 0600; the file written should follow the umask
    os.close(fd)
    try:
        write(Path(tmp))
        os.replace(tmp, p)
    except OSError as e:
        Path(tmp).unlink(missing_ok=True)
        raise InputError("--out", str(p), f"cannot be written ({e.strerror or e})", "free some space or give "
                         "another path") from None
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise
    return p


def write_text(path, text: str) -> Path:
    """Write `text` to `path` atomically (a temporary file, then a rename)."""
    return atomic(path, lambda tmp: tmp.write_text(text))


def finite(obj):
    """JSON has no NaN or infinity: they become null."""
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else None
    if isinstance(obj, dict):
        return {k: finite(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [finite(v) for v in obj]
    if hasattr(obj, "item") and not isinstance(obj, (str, bytes)):  # numpy scalars
        return finite(obj.item())
    return obj


def dumps(obj) -> str:
    """JSON text of a result, with NaN and infinity as null."""
    return json.dumps(finite(obj), indent=2, allow_nan=False)


def write_atlas(out: Path, atlas) -> list[Path]:
    """A `synth.synthesis.atlas.Atlas` as ``out``/atlas.npz (the grid, axes and validity) and atlas.csv (one
    row per point, SI units), each written atomically; the paths written."""
    import numpy as np

    from ..model.units import SI

    names, values = atlas.names, [atlas.x] + ([atlas.y] if atlas.y is not None else [])
    Z = atlas.values
    grid = {"metric": atlas.metric, "x_name": names[0], "x": values[0], "values": Z, "valid": np.isfinite(Z)}
    grid |= {"y_name": names[1], "y": values[1]} if len(names) == 2 else {}
    atomic(out / "atlas.npz", lambda tmp: np.savez(tmp, **grid))
    head = [f"{n} [{SI[k]}]" if k != "ratio" else f"{n} [ratio]" for n, k in zip(names, atlas.kinds)]
    lines = [",".join(head + [f"{atlas.metric} [{atlas.unit or '1'}]"])]  # SI units; [1] a plain number
    for i, row in enumerate(Z):
        for j, z in enumerate(row):
            ys = [f"{values[1][i]:.10g}"] if len(names) == 2 else []
            lines.append(",".join([f"{values[0][j]:.10g}"] + ys + ["" if not np.isfinite(z) else f"{z:.10g}"]))
    write_text(out / "atlas.csv", "\n".join(lines) + "\n")
    return [out / "atlas.npz", out / "atlas.csv"]
