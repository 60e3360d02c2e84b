"""Folders no other local user can change: the test every place that extracts, caches or loads code uses.

A folder is only as private as the folders that hold it: whoever can write a parent can rename the folder
away and put one of their own (or a link) in its place between a check and a use. So a path is *safe* when
it and each of its parents, up to the root, belongs to this user or to root and is writable by no one
else, or is a sticky folder such as ``/tmp`` (where no one can rename an entry they do not own). Group
write access counts as someone else's, whatever the group. The check runs on the resolved path (a link
in the chain is judged by where it leads) and uses ``lstat`` only. POSIX only: elsewhere every path is
taken as safe (there is no ``st_uid`` to compare).
"""

from __future__ import annotations

import os
import stat
import tempfile
from pathlib import Path


def unsafe_because(path: str | Path) -> str | None:
    """None if no other user can change ``path`` or any folder above it (module docstring), else why not."""
    if os.name != "posix":
        return None
    me = os.getuid()
    current = Path(os.path.realpath(path))
    for folder in (current, *current.parents):
        try:
            st = os.lstat(folder)
        except OSError as exc:
            return f"{folder}: {exc.strerror}"
        if st.st_uid not in (me, 0):
            return f"{folder} belongs to another user (uid {st.st_uid})"
        if st.st_mode & 0o022 and not (stat.S_ISDIR(st.st_mode) and st.st_mode & stat.S_ISVTX):
            return f"{folder} is writable by group or others (mode {stat.S_IMODE(st.st_mode):o})"
    return None


def private_tempdir(prefix: str, parent: str | Path | None = None) -> Path:
    """A new folder of mode 0700 (``tempfile.mkdtemp``) in ``parent`` (default: the temporary folder),
    refused with OSError if another user could change it or a folder above it."""
    folder = Path(tempfile.mkdtemp(prefix=prefix, dir=parent))
    why = unsafe_because(folder)
    if why is not None:
        os.rmdir(folder)
        raise PermissionError(f"refusing to use {folder}: {why}")
    return folder
