"""The `walktune` command's entry point: signals handled from its first instruction."""


def _interrupted(signum: int, frame: object) -> None:
    """Before a command's own handler (``StopFlag``) takes over nothing is written yet: stop at once."""
    import os
    import sys

    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    os.write(2, b"walktune: interrupted\n")
    os._exit(128 + signum)


def main() -> None:
    """The ``walktune`` command. Its first instruction installs the signal handlers: a Ctrl-C or a
    SIGTERM from here on is one line and exit 128 + the signal, even while the libraries load
    (importing the commands takes a second or more), never a traceback.

    ``_signal`` is the interpreter's built-in module: the ``signal`` module wraps it in enums and
    importing ``enum`` is milliseconds more of start-up in which a Ctrl-C is Python's traceback (the
    package ``walktune`` and this module import nothing but ``walktune.errors`` for the same reason)."""
    import _signal

    for signum in (_signal.SIGINT, _signal.SIGTERM):
        if _signal.getsignal(signum) != _signal.SIG_IGN:  # nohup and friends keep theirs
            _signal.signal(signum, _interrupted)
    import sys

    try:
        from walktune.cli.main import app

        app(prog_name="walktune")
    except KeyboardInterrupt:
        sys.stderr.write("walktune: interrupted\n")
        sys.exit(130)
