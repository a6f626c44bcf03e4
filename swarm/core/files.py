"""Writing files that others must not read or swap: keys, certificates, passwords, rendered configs.

    write_file(path, data, secret=True)   # mode 0600 (0644 when not secret), whole or not at all

A file is written to a new temporary file beside it (``O_CREAT | O_EXCL | O_NOFOLLOW``: never
through a link someone planted, never into a file someone else opened), flushed to disk, and
renamed over the old one: readers see the old file or the new one, never half of one, a full
disk leaves the old one and no temporary behind, and the mode is the new file's own (rewriting a
0644 file no longer keeps 0644). The folder must be the user's own and writable by no one else,
or someone else could swap the file between its writing and its reading; ``private_folder``
makes one (0700) or checks one that exists.
"""

from __future__ import annotations

import contextlib
import os
import stat
import tempfile
from pathlib import Path

from swarm.core.errors import ConfigError


def private_folder(path: Path) -> Path:
    """``path`` as a folder of this user's that no one else may write (made 0700 if missing);
    ConfigError naming the problem otherwise."""
    path.mkdir(parents=True, exist_ok=True, mode=0o700)
    st = path.lstat()
    if stat.S_ISLNK(st.st_mode) or not stat.S_ISDIR(st.st_mode):
        raise ConfigError(f"{path}: not a folder (a link or a file): secrets are written only in a real folder")
    if st.st_uid != os.geteuid():
        raise ConfigError(f"{path}: the folder belongs to another user (uid {st.st_uid}): secrets are written "
                          "only in the user's own folders")
    if st.st_mode & (stat.S_IWGRP | stat.S_IWOTH):
        raise ConfigError(f"{path}: others may write in this folder (mode {stat.S_IMODE(st.st_mode):o}): "
                          f"chmod go-w {path}, or write elsewhere")
    return path


def write_file(path: Path, data: bytes | str, *, secret: bool) -> None:
    """``data`` as the whole of ``path`` (see the module docstring); ConfigError if it cannot be written."""
    folder = private_folder(path.parent) if secret else path.parent
    raw = data.encode() if isinstance(data, str) else data
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=folder)  # O_EXCL, 0600
    try:
        with os.fdopen(fd, "wb") as fh:
            if not secret:
                os.fchmod(fh.fileno(), 0o644)
            fh.write(raw)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except OSError as exc:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise ConfigError(f"{path}: cannot write ({exc.strerror})") from None
    with contextlib.suppress(OSError):  # the rename itself on disk
        dir_fd = os.open(folder, os.O_RDONLY | os.O_DIRECTORY)
        try:
            os.fsync(dir_fd)
        finally:
            os.close(dir_fd)
