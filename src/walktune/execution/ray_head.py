"""Watching the head of a Ray cluster joined with ``--address``: its death is one line, in seconds.

When a cluster's head (its GCS) dies, Ray's driver waits for it for 60 s
(``gcs_rpc_server_reconnect_timeout_s``), then Ray ends the process itself with exit 1 and its own
line; the actors it had placed on the head die with it, and the replacements never start. So a
thread probes the head's port (a TCP connect, nothing is sent) every ``POLL_S``; once it has
refused or timed out for ``LOST_AFTER_S``:

* during a run, ``RayExecutor.wait`` raises ``WorkersLost``: the scheduler closes the study as
  ``interrupted`` (every finished evaluation is already committed) and the command prints one line;
* while the driver connects or its actors start (``ray.init`` and the actors' setup block inside
  Ray, where no Python exception reaches them), the thread itself prints that line and ends the
  process with exit 2 (nothing is written yet: a new study is created after the workers are up,
  and a resumed one is untouched until they are).
"""

from __future__ import annotations

import os
import socket
import sys
import threading
import time

from walktune.execution.base import WorkersLost

POLL_S = 0.5
LOST_AFTER_S = 2.0  # refused (or no answer) this long: gone, not a hiccup; far below Ray's 60 s
_PROBE_TIMEOUT_S = 1.0


def lost_message(address: str, head: tuple[str, int]) -> str:
    return (f"the Ray cluster at --address {address!r} is gone (its head {head[0]}:{head[1]} has not answered for "
            f"{LOST_AFTER_S:g} s); every finished evaluation is saved: resume the study with --resume once the "
            "cluster is back, or with --executor process")


def reachable(head: tuple[str, int]) -> bool:
    try:
        socket.create_connection(head, timeout=_PROBE_TIMEOUT_S).close()
        return True
    except OSError:
        return False


class HeadWatch:
    """Probes ``head`` in a daemon thread from ``start()`` to ``stop()``; see the module docstring."""

    def __init__(self, address: str, head: tuple[str, int]) -> None:
        self.address = address
        self.head = head
        self.message = lost_message(address, head)
        self.connecting = True  # inside Ray's blocking start-up: the thread ends the process itself
        self._lost = threading.Event()
        self._stopped = threading.Event()
        self._thread = threading.Thread(target=self._watch, name="walktune-ray-head", daemon=True)

    @property
    def lost(self) -> bool:
        return self._lost.is_set()

    def start(self) -> HeadWatch:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stopped.set()

    def check(self) -> None:
        """Raise ``WorkersLost`` if the head is known gone."""
        if self.lost:
            raise WorkersLost(self.message)

    def _watch(self) -> None:
        unreachable_since: float | None = None
        while not self._stopped.wait(POLL_S):
            if reachable(self.head):
                unreachable_since = None
                continue
            now = time.monotonic()
            unreachable_since = now if unreachable_since is None else unreachable_since
            if now - unreachable_since >= LOST_AFTER_S:
                self._lost.set()
                if self.connecting and not self._stopped.is_set():
                    _exit_with(self.message)
                return


def _exit_with(message: str) -> None:
    """One line and exit 2 from this thread: the main thread is blocked inside Ray, which would end
    the process itself after 60 s with its own line."""
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    from walktune.files import escape

    os.write(2, f"walktune: error: {escape(message)}\n".encode())
    os._exit(2)


__all__ = ["HeadWatch", "LOST_AFTER_S", "WorkersLost", "lost_message", "reachable"]
