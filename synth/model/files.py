"""Reading input files safely: regular files only, a size limit, strict UTF-8.

A FIFO would block the reader and a device (``/dev/zero``) never ends, so both are refused
before they are opened; the size limit keeps a mistaken file (an image, a log) from filling
memory; a file in another encoding is named as such instead of failing deep in a parser.
"""

from __future__ import annotations

import codecs
import os
import stat
from collections.abc import Callable
from pathlib import Path

from synth.exceptions import SynthError

MAX_TASK_BYTES = 1 << 20  # 1 MiB: the built-in task is 2 kB
MAX_MODULE_BYTES = 1 << 20  # 1 MiB: the paper's module files are about 1.5 kB

Fail = Callable[[str], SynthError]
"""Builds the error to raise from a problem (``is a FIFO, ...``) that follows the file."""


def read_bytes(path: Path, max_bytes: int, fail: Fail) -> bytes:
    """The bytes of a regular file of at most ``max_bytes``."""
    try:
        st = os.stat(path)
    except OSError as e:
        raise fail(f"cannot be read: {e.strerror}") from e
    if not stat.S_ISREG(st.st_mode):
        kind = (
            "a folder"
            if stat.S_ISDIR(st.st_mode)
            else "a FIFO"
            if stat.S_ISFIFO(st.st_mode)
            else "a device or socket"
        )
        raise fail(f"is {kind}, not a regular file")
    if st.st_size > max_bytes:
        raise fail(f"is {st.st_size} bytes; at most {max_bytes} are read")
    try:
        with open(path, "rb") as f:
            data = f.read(max_bytes + 1)
    except OSError as e:
        raise fail(f"cannot be read: {e.strerror}") from e
    if len(data) > max_bytes:
        raise fail(f"is more than {max_bytes} bytes; at most {max_bytes} are read")
    return data


def decode_utf8(data: bytes, fail: Fail) -> str:
    """Strict UTF-8 text (a UTF-8 byte-order mark is dropped); NUL characters refused."""
    if data.startswith((codecs.BOM_UTF16_LE, codecs.BOM_UTF16_BE)):
        raise fail("is UTF-16 (it starts with a UTF-16 byte-order mark); save it as UTF-8")
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as e:
        line = data[: e.start].count(b"\n") + 1
        raise fail(
            f"is not UTF-8: byte 0x{data[e.start]:02x} at line {line} ({e.reason}); "
            "save it as UTF-8"
        ) from None
    if "\0" in text:
        line = text[: text.index("\0")].count("\n") + 1
        raise fail(f"holds a NUL character at line {line}; a text file in UTF-8 is expected")
    return text


def read_utf8(path: Path, max_bytes: int, fail: Fail) -> str:
    """The UTF-8 text of a regular file of at most ``max_bytes``."""
    return decode_utf8(read_bytes(path, max_bytes, fail), fail)
