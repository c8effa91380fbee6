"""The framing of an `.estimator` file, readable without torch (the format is described in
drillpinn.estimator): its magic bytes, format version, and the JSON header with the metadata.

`read_header` reads only the first bytes of a file, so a command can learn the model's window
(`seq_len`, `duration`) and refuse a record too short for it before torch is even imported.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from drillpinn.errors import InputError

FORMAT = "drillpinn-estimator"
FORMAT_VERSION = 1
MAGIC = b"DRILLPINN-ESTIMATOR\n"
SUFFIX = ".estimator"
_MAX_HEADER = 16 * 2**20  # a header is a few kB; a larger "length" means a foreign file
_PREFIX = len(MAGIC) + 8  # the magic bytes, then the header's length (8 bytes, little-endian)


def parse_header(data: bytes, shown: str = "model") -> tuple[dict[str, Any], int]:
    """The JSON header of an estimator file's content `data`, and where its tensor data starts.

    Raises:
        InputError: naming the file (`shown`) if it is no estimator file of this format version.
    """
    if not data.startswith(MAGIC):
        raise InputError(
            f"{shown} is not a drillpinn estimator ({_describe(data)}); drillpinn loads only "
            f"the weights-only {SUFFIX} files that the train stage writes "
            f"(e.g. models/dual_pinn{SUFFIX})"
        )
    size = int.from_bytes(data[len(MAGIC) : _PREFIX], "little")
    if not 0 < size <= min(_MAX_HEADER, len(data) - _PREFIX):
        raise InputError(f"{shown} is a damaged drillpinn estimator: its header is truncated")
    try:
        header = json.loads(data[_PREFIX : _PREFIX + size])
    except ValueError as err:
        raise InputError(f"{shown} is a damaged drillpinn estimator: {err}") from err
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise InputError(f"{shown} is not a drillpinn estimator (its header names no format)")
    version = header.get("format_version")
    if version != FORMAT_VERSION:
        raise InputError(
            f"{shown} is a drillpinn estimator of format version {version!r}; this "
            f"drillpinn reads version {FORMAT_VERSION} (retrain, or convert it with the "
            "drillpinn version that wrote it)"
        )
    return header, _PREFIX + size


def read_header(path: str | Path) -> dict[str, Any]:
    """The header of the estimator file at `path`, from its first bytes only (no weights read).

    Raises:
        InputError: as `parse_header`, or if the file cannot be read.
    """
    shown = f"model file {str(path)!r}"
    try:
        with open(path, "rb") as f:
            data = f.read(_PREFIX)
            size = int.from_bytes(data[len(MAGIC) : _PREFIX], "little")
            if data.startswith(MAGIC) and 0 < size <= _MAX_HEADER:
                data += f.read(size)
    except OSError as err:
        raise InputError(f"{shown} cannot be read: {err.strerror or err}") from err
    return parse_header(data, shown)[0]


def _describe(data: bytes) -> str:
    """What a file that is not an estimator looks like, for the message refusing it."""
    if data[:1] == b"\x80" or data[:1] in (b"(", b"c", b"]", b"}"):
        return "it is a Python pickle, which can run code when loaded; it was not loaded"
    if data[:4] == b"PK\x03\x04":
        return "it is a zip archive, e.g. a PyTorch or Lightning checkpoint; it was not loaded"
    if not data:
        return "it is empty"
    return "unrecognised content"
