"""One trainer per run folder: the lock file ``train.lock`` (the README's "Run folders").

``prosthesis train`` takes the lock before it writes anything to a run folder and holds it to the
end.  The file is written under a name of the trainer's own, then hard-linked to ``train.lock`` (only one
process can create it, and it never exists empty: a full disk fails before the lock appears and
leaves nothing behind).  It holds JSON:
the trainer's ``pid``, ``host``, ``started`` time and command line.  A second trainer on the same
folder finds it and refuses with :class:`RunLockedError` naming that pid and host, unless the lock is
*stale*: its pid is not running on this host (a trainer killed with ``kill -9``), or the file has
stayed unreadable for :data:`UNREADABLE_GRACE_S`, a minute (a damaged file, or one an older version
left when it was killed between creating and writing it);
a stale lock is taken over, with a message.  A lock from another host is never judged stale: that
host's processes cannot be seen from here.

The lock is released (the file removed, if it is still ours) by :meth:`RunLock.release`, which
``prosthesis train`` calls in a ``finally``: on a normal exit, an exception, Ctrl-C, and SIGTERM
(turned into KeyboardInterrupt by :func:`stop_signals` while training, never in the middle of an
exchange with the env workers: :func:`defer_stop`).

No torch here.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import pathlib
import signal
import socket
import sys
import threading
import time
from collections.abc import Iterator
from typing import Any, Optional

from prosthesis_env.errors import UsageError

__all__ = ["RunLock", "RunLockedError", "UNREADABLE_GRACE_S", "pid_alive", "stop_signals", "defer_stop",
           "check_stop", "stop_requested"]

#: A lock file that is empty or not JSON, and older than this, is stale (this module writes the lock's
#: content before the lock appears, so only a foreign or damaged file is ever unreadable).
UNREADABLE_GRACE_S = 60.0


class RunLockedError(UsageError):
    """Another live trainer holds the run folder."""


def pid_alive(pid: int) -> bool:
    """Whether process ``pid`` runs on this host (a zombie, exited but not reaped, does not)."""
    if pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # someone else's process
        return True
    try:
        stat = pathlib.Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return True
    return stat.rsplit(")", 1)[-1].split()[:1] != ["Z"]


def _read(path: pathlib.Path) -> Optional[dict[str, Any]]:
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    return data if isinstance(data, dict) and isinstance(data.get("pid"), int) else None


class RunLock:
    """The lock file ``path`` of one run folder (see the module docstring)."""

    def __init__(self, path: pathlib.Path):
        self.path = pathlib.Path(path)
        self.held = False

    def _mine(self) -> dict[str, Any]:
        return {"pid": os.getpid(), "host": socket.gethostname(), "started": time.strftime("%Y-%m-%dT%H:%M:%S%z")}

    def _stale(self, holder: Optional[dict[str, Any]]) -> Optional[str]:
        """Why the lock held by ``holder`` is stale, or None when it is live (or cannot be judged)."""
        if holder is None:
            try:
                age = time.time() - self.path.stat().st_mtime
            except FileNotFoundError:
                return "gone"
            return f"unreadable for {age:.0f} s" if age > UNREADABLE_GRACE_S else None
        if holder.get("host") != socket.gethostname():
            return None
        if holder["pid"] == os.getpid() or pid_alive(holder["pid"]):
            return None
        return f"pid {holder['pid']} on {holder.get('host')} (started {holder.get('started', '?')}) is not running"

    def acquire(self, command: str = "") -> None:
        """Take the lock or raise :class:`RunLockedError`; a stale lock is taken over (message on stderr)."""
        if self.held:
            return
        mine = {**self._mine(), "command": command}
        claim = self._write_claim(mine)
        try:
            for _ in range(5):
                try:
                    os.link(claim, self.path)  # atomic, and fails if the lock exists: the lock is born complete
                except FileExistsError:
                    holder = _read(self.path)
                    why = self._stale(holder)
                    if why is None:
                        raise RunLockedError(self._refusal(holder)) from None
                    self._take_over(holder, why)
                    continue
                except OSError as exc:
                    if exc.errno not in (errno.EPERM, errno.EOPNOTSUPP, errno.ENOTSUP):
                        # a read-only folder, no permission, a full disk
                        raise UsageError(f"--out: cannot create the lock {self.path}: {exc.strerror}") from None
                    self._create_without_link(mine)  # a file system without hard links
                self.held = True
                return
        finally:
            with contextlib.suppress(OSError):
                os.unlink(claim)
        raise RunLockedError(f"--out: {self.path} keeps changing hands; is another trainer starting there?")

    def _create_without_link(self, mine: dict[str, Any]) -> None:
        try:
            fd = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            raise RunLockedError(self._refusal(_read(self.path))) from None
        except OSError as exc:
            raise UsageError(f"--out: cannot create the lock {self.path}: {exc.strerror}") from None
        self._dump_synced(fd, mine, self.path)

    def _dump_synced(self, fd: int, mine: dict[str, Any], written: pathlib.Path) -> None:
        """Write the lock's content to the open ``fd`` of ``written`` and sync it; on a failure (a full
        disk) remove ``written``, so that nothing is left behind, and say so in one line."""
        try:
            with os.fdopen(fd, "w", encoding="utf-8") as fh:
                json.dump(mine, fh)
                fh.flush()
                os.fsync(fh.fileno())
        except OSError as exc:
            with contextlib.suppress(OSError):
                os.unlink(written)
            raise UsageError(f"--out: cannot write the lock {self.path}: {exc.strerror}; nothing was left "
                             "behind") from None

    def _write_claim(self, mine: dict[str, Any]) -> pathlib.Path:
        """The lock's content, written and synced under a name of this process's own; on a failure
        (a full disk) nothing is left behind and the error is one line."""
        claim = self.path.with_name(f".{self.path.name}.{os.getpid()}.claim")
        try:
            fd = os.open(claim, os.O_CREAT | os.O_TRUNC | os.O_WRONLY, 0o644)
        except OSError as exc:
            raise UsageError(f"--out: cannot create the lock {self.path}: {exc.strerror}") from None
        self._dump_synced(fd, mine, claim)
        return claim

    def _refusal(self, holder: Optional[dict[str, Any]]) -> str:
        folder = self.path.parent
        if holder is None:
            return f"--out: {folder} is being taken by another trainer ({self.path} is being written); try again"
        where = f"pid {holder['pid']} on {holder.get('host')}, started {holder.get('started', '?')}"
        hint = ("; wait for it or stop it" if holder.get("host") == socket.gethostname()
                else f"; if no trainer runs on {holder.get('host')} any more, delete {self.path}")
        return f"--out: {folder} is in use by another trainer ({where}){hint}"

    def _take_over(self, holder: Optional[dict[str, Any]], why: str) -> None:
        # Move the stale file aside under a name of our own: of several contenders only one moves
        # it.  If what we moved is not the lock we judged (a contender replaced it meanwhile), put
        # it back without overwriting (os.link fails if the name exists) and try again.
        if why == "gone":
            return
        claim = self.path.with_name(f"{self.path.name}.{os.getpid()}.stale")
        try:
            os.rename(self.path, claim)
        except FileNotFoundError:
            return
        if _read(claim) != holder:
            with contextlib.suppress(OSError):
                os.link(claim, self.path)
            os.unlink(claim)
            return
        os.unlink(claim)
        print(f"train: taking over the stale lock {self.path}: {why}", file=sys.stderr, flush=True)

    def release(self) -> None:
        """Remove the lock file if this process holds it (never another trainer's)."""
        if not self.held:
            return
        self.held = False
        holder = _read(self.path)
        if holder is not None and holder["pid"] == os.getpid() and holder.get("host") == socket.gethostname():
            with contextlib.suppress(FileNotFoundError):
                self.path.unlink()

    @contextlib.contextmanager
    def sigterm_interrupts(self) -> Iterator[None]:
        """Within the block SIGTERM (and SIGINT) stops the trainer the way Ctrl-C stops it, so its
        ``finally`` releases the lock (the default action would kill it with the lock held):
        :func:`stop_signals`."""
        with stop_signals():
            yield


# ---- stopping on a signal, at safe points only ---------------------------------------------------

_state = {"defer": 0, "pending": None, "stopping": False, "count": 0}


def _on_signal(signum, frame):
    # Never raise here: a signal handler runs between any two bytecodes, inside a __del__ or a
    # weakref callback too (where an exception is printed and lost), or in the middle of an
    # exchange with the env workers (which a raise would leave half done: the trainer then waits
    # forever on a pipe no worker writes).  The stop is raised at the next safe point (check_stop).
    _state["count"] += 1
    if _state["count"] >= 3:  # a third signal: the user insists, the default action (the lock stays)
        signal.signal(signum, signal.SIG_DFL)
        os.kill(os.getpid(), signum)
    if not _state["stopping"]:
        _state["pending"] = signum


def check_stop() -> None:
    """A safe point: raise KeyboardInterrupt if a stop signal arrived (:func:`stop_signals`),
    unless inside :func:`defer_stop`.  A stop already raised is raised again (something swallowed it)."""
    if _state["defer"] == 0 and (_state["pending"] is not None or _state["stopping"]):
        signum, _state["pending"] = _state["pending"], None
        _state["stopping"] = True
        raise KeyboardInterrupt(f"signal {signum or 'again'}")


@contextlib.contextmanager
def stop_signals() -> Iterator[None]:
    """Within the block SIGTERM and SIGINT stop the trainer with a KeyboardInterrupt raised at the next
    safe point (:func:`check_stop`: every exchange with the envs, every forward pass of a torch module
    while training, every step of an evaluation episode), never in the middle of an exchange with the
    env workers (:func:`defer_stop`).  Main thread only."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = {s: signal.signal(s, _on_signal) for s in (signal.SIGTERM, signal.SIGINT)}
    saved = dict(_state)
    _state.update(defer=0, pending=None, stopping=False, count=0)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)
        _state.update(saved)


@contextlib.contextmanager
def defer_stop(raise_pending: bool = True) -> Iterator[None]:
    """No stop is raised within the block (one exchange with the envs); at its end, a stop signal that
    arrived is raised (``raise_pending``), or left for the next safe point."""
    _state["defer"] += 1
    try:
        yield
    finally:
        _state["defer"] -= 1
    if raise_pending:
        check_stop()


def stop_requested() -> bool:
    """Whether a stop signal arrived (:func:`stop_signals`)."""
    return _state["pending"] is not None or _state["stopping"]
