"""One writer per output directory: an advisory lock file, ``DIR/.cablefx.lock``.

Two ``cablefx simulate`` runs into one ``--out`` used to race (one deleted the other's in-flight
temporary file; both computed the same episodes). A writer now holds an exclusive
``fcntl.flock`` on the directory's lock file for as long as it writes; a second writer refuses
with a ``ConfigError`` that names the holder, or with ``wait=True`` blocks until it is free.

Stale locks cannot happen: the kernel releases a ``flock`` when its holder exits, however it
exits (``kill -9`` included), so a lock file left behind by a dead process is simply reused.
The file's content (pid, host, command) is informational only, for the message. Where
``fcntl`` does not exist (Windows) the ``filelock`` package is used, with the same semantics.
"""

from __future__ import annotations

import contextlib
import os
import socket
import sys
from collections.abc import Callable, Iterator
from pathlib import Path

from cablefx.config.errors import ConfigError

LOCK_NAME = ".cablefx.lock"


def _holder(path: Path) -> str:
    try:
        text = path.read_text(encoding="utf-8", errors="replace").strip()
    except OSError:
        return "another process"
    return text[:200] or "another process"


@contextlib.contextmanager
def output_lock(
    directory: str | os.PathLike[str],
    what: str,
    wait: bool = False,
    on_wait: Callable[[str], None] | None = None,
) -> Iterator[Path]:
    """Hold the exclusive lock of output directory ``directory`` (created if missing).

    Parameters
    ----------
    directory : path
        The output directory; the lock file is ``directory/.cablefx.lock``.
    what : str
        The writer, for messages (e.g. ``"cablefx simulate"``).
    wait : bool
        Block until the lock is free instead of refusing.
    on_wait : callable, optional
        Called once with a message when ``wait`` has to wait (default: print to stderr).

    Yields
    ------
    Path
        The lock file.

    Raises
    ------
    ConfigError
        The directory is locked by another writer (and ``wait`` is False).
    OSError
        The directory or its lock file cannot be created.
    """
    d = Path(directory)
    d.mkdir(parents=True, exist_ok=True)
    path = d / LOCK_NAME
    try:
        import fcntl
    except ImportError:  # pragma: no cover - Windows
        yield from _filelock(path, d, what, wait)
        return
    fh = open(path, "a+", encoding="utf-8")  # noqa: SIM115 - held for the whole block
    try:
        try:
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            msg = f"{d} is in use by {_holder(path)}"
            if not wait:
                raise ConfigError(
                    f"{msg}; wait for it to finish, pass --wait, or choose another directory"
                ) from None
            (on_wait or (lambda m: print(m, file=sys.stderr, flush=True)))(
                f"{what}: waiting: {msg}"
            )
            fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        fh.seek(0)
        fh.truncate()
        fh.write(f"{what} (pid {os.getpid()} on {socket.gethostname()})\n")
        fh.flush()
        yield path
    finally:
        fh.close()  # closing the descriptor releases the flock


def _filelock(path: Path, d: Path, what: str, wait: bool) -> Iterator[Path]:  # pragma: no cover
    import filelock

    lock = filelock.FileLock(str(path) + ".filelock", timeout=-1 if wait else 0)
    try:
        lock.acquire()
    except filelock.Timeout:
        raise ConfigError(
            f"{d} is in use by another {what}; wait for it, pass --wait, or choose another "
            "directory"
        ) from None
    try:
        yield path
    finally:
        lock.release()
