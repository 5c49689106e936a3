"""Reading a small file that a user named, without hanging on it and only up to a size limit.

``open(path).read()`` on what a parameter or an option names can go badly
wrong: a named pipe blocks in ``open`` until a writer appears (a node then
hangs, deaf to SIGTERM, whose handler only sets a flag), and a device such as
``/dev/zero`` is read until memory runs out.  :func:`read_small_file` opens
without blocking and reads at most ``limit`` bytes: a regular file at once; a
named pipe or a character device (``<(command)``, ``/dev/stdin``) as a stream
that must end within ``timeout`` seconds; anything else (a directory, a
socket) is refused.
"""

from __future__ import annotations

import os
import select
import stat
import time
from pathlib import Path

#: Seconds a pipe or a device may take to deliver its whole content.
STREAM_TIMEOUT = 10.0


class FileRefused(ValueError):
    """The path exists but cannot be read as a file of an acceptable size in time (``str()`` says why)."""


def file_kind(mode: int) -> str:
    """What ``st_mode`` describes, in words."""
    for test, kind in ((stat.S_ISREG, "a regular file"), (stat.S_ISDIR, "a directory"),
                       (stat.S_ISFIFO, "a named pipe"), (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a regular file"


def read_small_file(path: str | os.PathLike[str], limit: int, timeout: float = STREAM_TIMEOUT) -> bytes:
    """The bytes of the file at ``path``, at most ``limit`` of them.

    Raises ``FileNotFoundError`` if there is nothing at ``path``,
    :class:`FileRefused` if it is a directory, a socket or a block device,
    larger than ``limit``, or a pipe or device that has not ended within
    ``timeout`` s, and ``OSError`` if it cannot be opened or read.
    """
    p = Path(path)
    fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        kind = file_kind(st.st_mode)
        if not (stat.S_ISREG(st.st_mode) or stat.S_ISFIFO(st.st_mode) or stat.S_ISCHR(st.st_mode)):
            raise FileRefused(f"{kind}, not a file")
        if st.st_size > limit:
            raise FileRefused(f"{st.st_size} bytes, more than the {limit} a file of this kind can need")
        chunks: list[bytes] = []
        size = 0
        deadline = time.monotonic() + timeout
        while size <= limit:
            try:
                chunk = os.read(fd, limit + 1 - size)
            except BlockingIOError:  # a pipe whose writer has written nothing yet, a device with nothing
                left = deadline - time.monotonic()
                if left <= 0:
                    raise FileRefused(f"{kind} that has not ended within {timeout:g} s") from None
                select.select([fd], [], [], left)
                continue
            if not chunk:  # the end (a pipe without a writer reads as empty at once)
                break
            chunks.append(chunk)
            size += len(chunk)
    finally:
        os.close(fd)
    if size > limit:
        raise FileRefused(f"more than the {limit} bytes a file of this kind can need")
    return b"".join(chunks)


__all__ = ["STREAM_TIMEOUT", "FileRefused", "file_kind", "read_small_file"]
