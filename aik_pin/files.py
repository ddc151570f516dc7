"""Reading the files a user names: regular files only, each under a size cap.

Every reader of aik_pin (experiment and sweep files, result files, a sweep's manifest)
goes through :func:`read_bytes` or :func:`read_text`, so ``/dev/zero``, a FIFO, a directory
or a huge file is refused with one line instead of reading without end or blocking:

- the path is checked with ``os.stat`` before it is opened (a FIFO's ``open`` itself
  blocks until a writer comes), and must be a regular file (``S_ISREG``);
- it is opened with ``O_NONBLOCK`` and checked again with ``os.fstat``, so a file swapped
  for a FIFO between the two checks cannot block either;
- at most ``limit + 1`` bytes are read, so a file that grows past the cap is refused too.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path

from .errors import AikPinError, InvalidInput

MiB = 1 << 20
#: Largest text file aik_pin reads [bytes]: experiment (TOML) files, result sidecars and
#: sweep manifests (JSON). The largest shipped experiment is about 4 KiB; a result's
#: sidecar grows with its uncertainty records, not with its length.
TEXT_LIMIT = 8 * MiB
#: Largest ``.npz`` of a result [bytes] and largest total of its decompressed arrays: a
#: 6-joint arm recorded at 1 kHz for an hour holds about 1.5 GiB of samples.
ARRAY_LIMIT = 2048 * MiB


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a FIFO (named pipe)"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    if stat.S_ISSOCK(mode):
        return "a socket"
    return "not a regular file"


def _size(nbytes: int) -> str:
    return f"{nbytes / MiB:.3g} MiB"


def regular_file(
    path: str | os.PathLike[str],
    what: str,
    *,
    limit: int = TEXT_LIMIT,
    error: type[AikPinError] = InvalidInput,
) -> int:
    """Check that ``path`` is a regular file of at most ``limit`` bytes; return its size.

    Args:
        path: The file.
        what: What it is, for messages (``experiment file``, ``result arrays``).
        limit: Largest size accepted [bytes].
        error: The error class to raise.

    Raises:
        error: The file is missing, unreadable, not a regular file, or too large. A
            missing file's message ends with ``not found``.
    """
    shown = repr(str(path))
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise error(f"{what} {shown} not found") from None
    except (OSError, ValueError) as exc:
        raise error(
            f"cannot read {what} {shown}: {getattr(exc, 'strerror', None) or exc}"
        ) from None
    return _checked(info, shown, what, limit, error)


def _checked(
    info: os.stat_result, shown: str, what: str, limit: int, error: type[AikPinError]
) -> int:
    if not stat.S_ISREG(info.st_mode):
        raise error(f"{what} {shown} is {_kind(info.st_mode)}, not a regular file")
    if info.st_size > limit:
        raise error(
            f"{what} {shown} is {_size(info.st_size)}, larger than the {_size(limit)} aik_pin reads"
        )
    return int(info.st_size)


def open_regular(
    path: str | os.PathLike[str],
    what: str,
    *,
    limit: int = TEXT_LIMIT,
    error: type[AikPinError] = InvalidInput,
) -> int:
    """A read-only descriptor of a regular file of at most ``limit`` bytes; close it.

    Raises:
        error: As :func:`regular_file`, checked before and after the open.
    """
    regular_file(path, what, limit=limit, error=error)
    shown = repr(str(path))
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise error(f"cannot read {what} {shown}: {exc.strerror or exc}") from None
    try:
        _checked(os.fstat(fd), shown, what, limit, error)
    except BaseException:
        os.close(fd)
        raise
    return fd


def read_bytes(
    path: str | os.PathLike[str],
    what: str,
    *,
    limit: int = TEXT_LIMIT,
    error: type[AikPinError] = InvalidInput,
) -> bytes:
    """The content of a regular file of at most ``limit`` bytes (see the module docstring).

    Raises:
        error: As :func:`regular_file`, or the read failed.
    """
    fd = open_regular(path, what, limit=limit, error=error)
    chunks: list[bytes] = []
    try:
        left = limit + 1
        while left > 0:
            chunk = os.read(fd, min(left, MiB))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except OSError as exc:
        raise error(f"cannot read {what} {str(path)!r}: {exc.strerror or exc}") from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > limit:
        raise error(f"{what} {str(path)!r} grew past the {_size(limit)} aik_pin reads")
    return data


def read_text(
    path: str | os.PathLike[str],
    what: str,
    *,
    limit: int = TEXT_LIMIT,
    error: type[AikPinError] = InvalidInput,
) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes.

    Raises:
        error: As :func:`read_bytes`, or the file is not UTF-8.
    """
    data = read_bytes(path, what, limit=limit, error=error)
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise error(f"cannot read {what} {str(Path(path))!r}: not UTF-8 text ({exc})") from None
