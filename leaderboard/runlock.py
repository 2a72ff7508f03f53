"""One writer per run directory: an exclusive lock file holding who writes there.

The lock is a file created atomically (``O_CREAT | O_EXCL``) holding the writer's pid, host,
process start time and when it started. A second writer is refused with a message naming the
holder. A lock whose process is gone (same host: no such pid, or a pid reused by another process)
is taken over with a warning; a lock from another host is never broken automatically, since its
process cannot be checked from here. ``--force`` wipes results, never a live lock. A lock this
tool cannot have written (a link, a folder, a pid that is no process id) is refused, naming the
file and the way out, and never read through or taken over.
"""

from __future__ import annotations

import json
import os
import socket
import time
from pathlib import Path
from typing import Any

STALE_UNREADABLE_SECONDS = 30.0  # an empty or torn lock older than this was left by a killed writer
MAX_PID = 2**31 - 1  # pid_t: a larger number is no process id (os.kill would overflow)
MAX_LOCK_BYTES = 64 * 1024  # a lock file larger than this is none this tool wrote (its own: a few hundred bytes)


class RunLockedError(RuntimeError):
    """Another live process holds the run directory's lock."""


def _process_start(pid: int) -> str | None:
    """The kernel's start time of ``pid`` (Linux ``/proc``), to tell a reused pid apart; None elsewhere."""
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    return stat.rsplit(")", 1)[1].split()[19]  # field 22 of proc(5), counted after the command name


def _pid(holder: dict[str, Any]) -> int | None:
    """The holder's pid, None unless it is a process id (a whole number in [1, MAX_PID], no bool)."""
    pid = holder.get("pid")
    if isinstance(pid, bool) or not isinstance(pid, int) or not 1 <= pid <= MAX_PID:
        return None
    return pid


def _alive(holder: dict[str, Any]) -> bool:
    pid = _pid(holder)
    if pid is None:
        return False
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True  # someone else's live process
    started = holder.get("process_start")
    return started is None or _process_start(pid) in (None, started)


class RunLock:
    """The lock of one run directory (``acquire`` / ``release``, or a ``with`` block)."""

    def __init__(self, path: str | Path, forced: bool = False) -> None:
        """``forced``: the taker was given ``--force``; a refusal then says that it breaks no live
        lock (a tool without that flag is not told of one)."""
        self.path = Path(path)
        self.forced = forced
        self.held = False

    def _me(self) -> dict[str, Any]:
        pid = os.getpid()
        return {
            "pid": pid,
            "host": socket.gethostname(),
            "process_start": _process_start(pid),
            "started": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
        }

    def _create(self) -> bool:
        try:
            handle = os.open(self.path, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
        except FileExistsError:
            return False
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            json.dump(self._me(), stream)
            stream.flush()
            os.fsync(stream.fileno())
        return True

    def holder(self) -> dict[str, Any] | None:
        """What the lock file says (None when it is absent, empty, not JSON, or too large or deep
        to be a lock this tool wrote: a few hundred bytes)."""
        try:
            with self.path.open("rb") as handle:
                raw = handle.read(MAX_LOCK_BYTES + 1)
            if len(raw) > MAX_LOCK_BYTES:
                return None
            data = json.loads(raw.decode("utf-8"))
        except (OSError, ValueError, RecursionError):
            return None
        return data if isinstance(data, dict) else None

    def acquire(self) -> str | None:
        """Take the lock; returns a warning when a dead writer's lock was taken over.

        Raises RunLockedError when a live process (or one on another host) holds it.
        """
        self.path.parent.mkdir(parents=True, exist_ok=True)
        warning = None
        way_out = "if no noisy-eval is writing this run, delete it"
        for _ in range(2):  # a second try after removing a stale lock (another taker may win it)
            if self._create():
                self.held = True
                return warning
            if self.path.is_symlink() or (self.path.exists() and not self.path.is_file()):
                # Never read or removed through: this tool writes its lock as a regular file.
                kind = "a link" if self.path.is_symlink() else "not a regular file"
                raise RunLockedError(f"{self.path} is {kind}, not a lock noisy-eval wrote; {way_out}")
            holder = self.holder()
            if holder is None:
                age = time.time() - self.path.stat().st_mtime if self.path.exists() else 0.0
                if age < STALE_UNREADABLE_SECONDS:
                    raise RunLockedError(f"{self.path} is being created by another writer; try again shortly")
                warning = f"took over the unreadable lock {self.path} left by a killed writer"
            elif holder.get("host") != socket.gethostname():
                raise RunLockedError(
                    f"{self.path.parent} is being written by pid {str(holder.get('pid'))[:40]} on host "
                    f"{str(holder.get('host'))[:80]} "
                    f"since {holder.get('started')}; if that run is gone, delete {self.path}"
                )
            elif _pid(holder) is None:
                pid = str(holder.get("pid"))[:40]
                raise RunLockedError(f"{self.path}: unreadable lock (pid {pid!r} is no process id); {way_out}")
            elif _alive(holder):
                raise RunLockedError(
                    f"{self.path.parent} is being written by pid {holder.get('pid')} on this host since "
                    f"{holder.get('started')}; wait for it to finish"
                    + (" (--force does not break a live lock)" if self.forced else "")
                )
            else:
                warning = (
                    f"took over the lock of pid {holder.get('pid')} (started {holder.get('started')}), "
                    "which is no longer running"
                )
            self.path.unlink(missing_ok=True)
        raise RunLockedError(f"another writer took {self.path} first")

    def release(self) -> None:
        if self.held:
            holder = self.holder()
            if holder is not None and holder.get("pid") == os.getpid():
                self.path.unlink(missing_ok=True)
            self.held = False

    def __enter__(self) -> RunLock:
        self.acquire()
        return self

    def __exit__(self, *exc: object) -> None:
        self.release()
