"""Reading a small file that a user named: only a regular file, and only up to a size limit.

``open(path).read()`` on what a parameter or an option names can go badly
wrong: a named pipe blocks in ``open`` until a writer appears (a node then
hangs, deaf to SIGTERM, whose handler only sets a flag), and a device such as
``/dev/zero`` is read until memory runs out.  :func:`read_regular` opens
without blocking, checks what the path is, and reads at most ``limit`` bytes.
"""

from __future__ import annotations

import os
import stat
from pathlib import Path


class FileRefused(ValueError):
    """The path exists but is not a regular file of an acceptable size (``str()`` says why)."""


def file_kind(mode: int) -> str:
    """What ``st_mode`` describes, in words."""
    for test, kind in ((stat.S_ISREG, "a regular file"), (stat.S_ISDIR, "a directory"),
                       (stat.S_ISFIFO, "a named pipe"), (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device"),
                       (stat.S_ISSOCK, "a socket")):
        if test(mode):
            return kind
    return "not a regular file"


def read_regular(path: str | os.PathLike[str], limit: int) -> bytes:
    """The bytes of regular file ``path``, at most ``limit`` of them.

    Raises ``FileNotFoundError`` if there is nothing at ``path``,
    :class:`FileRefused` if it is no regular file or larger than ``limit``,
    and ``OSError`` if it cannot be opened or read.
    """
    p = Path(path)
    fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            raise FileRefused(f"{file_kind(st.st_mode)}, not a regular file")
        if st.st_size > limit:
            raise FileRefused(f"{st.st_size} bytes, more than the {limit} a file of this kind can need")
        chunks: list[bytes] = []
        size = 0
        while size <= limit:
            chunk = os.read(fd, limit + 1 - size)
            if not chunk:
                break
            chunks.append(chunk)
            size += len(chunk)
    finally:
        os.close(fd)
    if size > limit:  # it grew while being read
        raise FileRefused(f"more than the {limit} bytes a file of this kind can need")
    return b"".join(chunks)


__all__ = ["FileRefused", "file_kind", "read_regular"]
