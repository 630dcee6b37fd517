"""One run per output directory.

A run claims its OUT with an exclusive ``fcntl.flock`` on ``OUT/.lock``, taken by rank 0 and
held until the run ends; the verdict is broadcast so every rank raises the same one-line
error.  The kernel drops a flock when its process dies, so a run killed by SIGKILL leaves no
lock behind.  The lock file records who holds it (pid, host, start time) for the message a
second writer gets.  A fresh run refuses a directory that already holds a run (its
snapshots.h5, diagnostics.csv or run.json) unless told to replace it (--overwrite).
"""

from __future__ import annotations

import fcntl
import json
import os
import shutil
import socket
import time

from psph.errors import InputError, PsphError

LOCK_NAME = ".lock"
RUN_FILES = ("snapshots.h5", "diagnostics.csv", "run.json")  # a directory with one holds a run
REPLACED = RUN_FILES + ("snapshots.xdmf", "snapshots.d")  # what --overwrite removes


def _describe_run(out) -> str:
    """'finished at t = ... s', 'stopped by a signal ...': what the existing run is."""
    try:
        with open(os.path.join(out, "run.json")) as f:
            log = json.load(f)
        status = {"ok": "a finished run", "blow-up": "a run that blew up", "interrupted": "a stopped run"}.get(
            log.get("status"), "a run"
        )
        return f"{status} (t = {float(log.get('simulated_time', 0.0)):.6g} s)"
    except (OSError, ValueError, TypeError, AttributeError):
        return "an unfinished run (no run.json: still running elsewhere, or killed)"


class RunDirectory:
    """Claim ``out`` for this run (collective).  InputError on every rank if another run holds it,
    or if it holds a run already and neither ``resume`` (--restart) nor ``overwrite`` is set."""

    def __init__(self, out, comm, resume=False, overwrite=False):
        self.path, self.comm = os.fspath(out), comm
        self._fd = None
        verdict = None
        if comm.rank == 0:
            try:
                self._claim(resume, overwrite)
            except PsphError as exc:
                verdict = str(exc)
            except OSError as exc:
                verdict = f"{self.path}: cannot be used as an output directory ({exc.strerror or exc})"
        verdict = comm.bcast(verdict)
        if verdict is not None:
            self.release()
            raise InputError(verdict)

    def _claim(self, resume, overwrite):
        out = self.path
        os.makedirs(out, exist_ok=True)
        fd = os.open(os.path.join(out, LOCK_NAME), os.O_RDWR | os.O_CREAT, 0o644)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 4096, 0).decode("utf-8", "replace").strip() or "holder unknown"
            os.close(fd)
            raise InputError(
                f"{out}: another psph run is writing here ({holder}); wait for it to end, "
                "or give this run another --out"
            ) from None
        self._fd = fd
        existing = [name for name in RUN_FILES if os.path.exists(os.path.join(out, name))]
        if existing and not resume:
            if not overwrite:
                raise InputError(
                    f"{out}: holds {_describe_run(out)} already ({', '.join(existing)}); continue "
                    f"it with --restart {out}, write elsewhere with --out, or replace it with "
                    "--overwrite"
                )
            for name in REPLACED:
                path = os.path.join(out, name)
                if os.path.isdir(path):
                    shutil.rmtree(path)
                elif os.path.exists(path):
                    os.remove(path)
        started = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"pid {os.getpid()} on {socket.gethostname()}, started {started}\n".encode(), 0)

    def release(self):
        """Let the next run in (the lock file stays; its flock is what counts)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None

    def __del__(self):
        self.release()
