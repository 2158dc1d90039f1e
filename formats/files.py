"""Opening a file that someone else wrote: a regular file only (not a FIFO, a device or a
folder), read with a size limit, decoded as UTF-8 with a clear error.

A FIFO is opened without blocking, so a FIFO named as an input is refused at once instead of
waiting for a writer; `/dev/zero` is refused as a device before a byte is read. The limits are
in `LIMITS` (bytes, by kind of file); the environment variable `VBI_MAX_INPUT_MB` raises (or
lowers) every one of them to that many MiB, for the rare measured road that is larger.
"""

from __future__ import annotations

import os
import stat
import tomllib
from pathlib import Path

from formats.errors import InputError

MIB = 1 << 20
LIMITS = {"toml": 4 * MIB, "csv": 64 * MIB}   # bytes
LIMIT_VARIABLE = "VBI_MAX_INPUT_MB"
_KINDS = {stat.S_IFIFO: "a FIFO (named pipe)", stat.S_IFCHR: "a character device",
          stat.S_IFBLK: "a block device", stat.S_IFDIR: "a folder", stat.S_IFSOCK: "a socket",
          stat.S_IFLNK: "a link"}


def limit(kind: str) -> int:
    """The size limit of a kind of file (bytes), with `VBI_MAX_INPUT_MB` applied."""
    text = os.environ.get(LIMIT_VARIABLE)
    if text is None:
        return LIMITS[kind]
    try:
        mib = float(text)
    except ValueError:
        raise InputError(f"{LIMIT_VARIABLE}={text!r} must be a number of MiB") from None
    if not mib > 0:
        raise InputError(f"{LIMIT_VARIABLE}={text!r} must be a positive number of MiB")
    return int(mib * MIB)


def read_bytes(path: Path | str, what: str, kind: str) -> bytes:
    """The bytes of a regular file of at most `limit(kind)` bytes; `what` names it
    ("bridge file") in messages."""
    most = limit(kind)
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except FileNotFoundError:
        raise InputError(f"{what} {path} does not exist") from None
    except OSError as err:
        raise InputError(f"{what} {path} cannot be opened: {err.strerror}") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            kind_of = _KINDS.get(stat.S_IFMT(info.st_mode), "not a regular file")
            raise InputError(f"{what} {path} is {kind_of}; give a regular file")
        if info.st_size > most:
            raise InputError(_too_large(what, path, info.st_size, most))
        data = _read_at_most(fd, most + 1)
    except OSError as err:
        raise InputError(f"{what} {path} cannot be read: {err.strerror}") from None
    finally:
        os.close(fd)
    if len(data) > most:   # it grew while we read it
        raise InputError(_too_large(what, path, len(data), most))
    return data


def _read_at_most(fd: int, count: int) -> bytes:
    parts, left = [], count
    while left > 0:
        part = os.read(fd, min(left, MIB))
        if not part:
            break
        parts.append(part)
        left -= len(part)
    return b"".join(parts)


def _too_large(what: str, path, size: int, most: int) -> str:
    return (f"{what} {path} holds {size / MIB:.1f} MiB, more than the {most / MIB:g} MiB "
            f"allowed; set {LIMIT_VARIABLE} to raise the limit")


def read_text(path: Path | str, what: str, kind: str = "toml") -> str:
    """The text of a regular UTF-8 file of bounded size (see `read_bytes`)."""
    data = read_bytes(path, what, kind)
    if b"\0" in data:
        raise InputError(f"{what} {path} is binary (it holds NUL bytes); give a text file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as err:
        raise InputError(f"{what} {path} is not UTF-8 text (byte {err.start}: "
                         f"{data[err.start:err.start + 1]!r})") from None


def parse_toml(text: str, origin: str) -> dict:
    """The tables of TOML text; `origin` names it in messages."""
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise InputError(f"{origin} is malformed TOML: {err}") from None
    except RecursionError:
        raise InputError(f"{origin} nests its tables or arrays too deeply") from None


def read_toml(path: Path | str, what: str) -> dict:
    """The tables of a TOML file of bounded size."""
    return parse_toml(read_text(path, what, "toml"), f"{what} {path}")
