"""One writer per study: an exclusive lease on ``<study>.lock``, held while the study is open for writing.

The lease is an ``flock`` on the lock file, so the kernel drops it the moment its holder dies, by
any means (SIGKILL, a crash, a power cut): a stale lease cannot outlive its process and needs no
timeout. The file holds the holder's pid, host and start time, only to name it in the refusal
("open for writing by pid 4242 on host lab-3 since 09:12:03"); its presence means nothing.
A clean release unlinks the file while still holding the lock; a process that locked the old
file meanwhile sees that its inode is no longer the path's and tries again, so two holders can
never coexist. Readers (reports, exports) take no lease. Study files on a network file system
are not supported (SQLite's WAL journal needs one host anyway).
"""

from __future__ import annotations

import fcntl
import os
import socket
import stat
import time
from pathlib import Path

from walktune.errors import StudyError


def lock_path(study: Path) -> Path:
    return study.with_name(study.name + ".lock")


class Lease:
    """An acquired lease; ``release()`` (or the holder's death) ends it."""

    def __init__(self, path: Path, fd: int) -> None:
        self.path = path
        self._fd: int | None = fd

    @classmethod
    def acquire(cls, study: Path, what: str = "study") -> Lease:
        """Take the lease of ``study`` (a study file, or a campaign's manifest) at once, or raise
        StudyError naming the holder."""
        path = lock_path(study)
        while True:
            try:  # O_NOFOLLOW: a link planted at the lock path is refused, never written through
                fd = os.open(path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC, 0o644)
            except OSError as exc:
                if os.path.islink(path):
                    raise StudyError(f"{path} is a symbolic link; refused (walktune writes no file through a "
                                     "link): remove it") from None
                raise StudyError(f"cannot open {what} {str(study)!r} for writing: {exc.strerror} ({path})") from None
            own = os.fstat(fd)
            if not stat.S_ISREG(own.st_mode) or own.st_nlink > 1:  # a FIFO, a device, a hard link to another file
                os.close(fd)
                raise StudyError(f"{path} is not a plain lock file (a special file or a hard link); refused: remove it")
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except BlockingIOError:
                holder = _read_holder(fd)
                os.close(fd)
                raise StudyError(
                    f"{what} {str(study)!r} is open for writing by {holder}; wait for it to end or stop it"
                ) from None
            if _same_file(fd, path):
                _write_holder(fd)
                return cls(path, fd)
            os.close(fd)  # the holder released (unlinked) it meanwhile: lock the new file

    def release(self) -> None:
        if self._fd is None:
            return
        try:
            os.unlink(self.path)
        except OSError:
            pass
        os.close(self._fd)
        self._fd = None


def _same_file(fd: int, path: Path) -> bool:
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return False
    own = os.fstat(fd)
    return (st.st_dev, st.st_ino) == (own.st_dev, own.st_ino)


def _write_holder(fd: int) -> None:
    text = f"pid {os.getpid()} on host {socket.gethostname()} since {time.strftime('%Y-%m-%d %H:%M:%S')}\n"
    os.ftruncate(fd, 0)
    os.pwrite(fd, text.encode(), 0)


def _read_holder(fd: int) -> str:
    try:
        text = os.pread(fd, 200, 0).decode("utf-8", "replace").strip()
    except OSError:
        text = ""
    printable = "".join(c for c in text.splitlines()[0] if c.isprintable()) if text else ""
    return printable or "another process (starting up)"


__all__ = ["Lease", "lock_path"]
