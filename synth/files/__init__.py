"""The files a user writes, read with bounds: finger files, requirement files, catalogues."""
from __future__ import annotations

from pathlib import Path

from ..model.errors import InputError

MAX_BYTES = 1 << 20  # no finger, requirement or catalogue file needs more than 1 MiB


MAGIC = ((b"\x89PNG", "a PNG image"), (b"%PDF", "a PDF document"), (b"\xff\xd8\xff", "a JPEG image"),
         (b"GIF8", "a GIF image"), (b"PK\x03\x04", "a ZIP archive"), (b"\x7fELF", "a program"))


def read_text(path: str | Path, field: str = "FILE", limit: int = MAX_BYTES) -> str:
    """The UTF-8 text of a file, read at most `limit` bytes; every failure an `InputError`."""
    p = Path(path)
    try:
        with open(p, "rb") as fh:
            data = fh.read(limit + 1)
    except OSError as e:
        raise InputError(field, str(p), f"cannot be read ({e.strerror or e})", "check the path") from None
    for magic, what in MAGIC:
        if data.startswith(magic):
            raise InputError(field, str(p), f"is {what}, not a text file", "give the TOML file (e.g. design.toml)")
    if len(data) > limit:
        raise InputError(field, str(p), f"is larger than {limit // 1024} KiB", "give the file itself, not a device "
                         "or a data dump")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise InputError(field, str(p), f"is not UTF-8 text (byte 0x{data[e.start]:02x} at offset {e.start})",
                         "save it as UTF-8 (e.g. write µm as um)") from None
