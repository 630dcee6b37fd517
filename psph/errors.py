"""User-facing errors. The CLI prints `psph: error: <str(exc)>` for any PsphError
(exit 2 for bad input, 3 for BlowUp) and never shows a traceback for them."""


class PsphError(Exception):
    """Base of all user-facing errors; str() is the complete message."""

    @staticmethod
    def rebuilt(kind: str, message: str) -> "PsphError":
        """The error another rank raised (its class name and message), for this rank to raise too."""
        cls = {c.__name__: c for c in (InputError, UsageError)}.get(kind, PsphError)
        return cls(message)


class SceneError(PsphError):
    """Bad scene input. `path` is the dotted field path (e.g. "eos.gamma",
    "initial.regions[2].T") or "" for file-level problems."""

    def __init__(self, path: str, message: str):
        self.path = path
        self.message = message
        super().__init__(f"{path}: {message}" if path else message)


class BlowUp(PsphError):
    """The simulation became unphysical; the caller forms the full message."""

    def __init__(self, message: str, step: int, time: float, cause: str):
        self.step = step
        self.time = time
        self.cause = cause
        super().__init__(message)


class InputError(PsphError):
    """Other bad input, e.g. an unreadable or malformed snapshot file."""


class OutputError(PsphError):
    """Output could not be written (disk full, permissions); the message names the last
    complete snapshot and how to continue."""


class Interrupted(PsphError):
    """The run stopped on a signal (SIGINT, SIGTERM) at a step boundary, on every rank together.
    `out` is the run directory to continue with --restart (None: nothing was written)."""

    def __init__(self, message: str, signal_number: int, out=None):
        self.signal_number = signal_number
        self.out = out
        super().__init__(message)


class UsageError(PsphError):
    """A malformed command line (what argparse reports): printed once with the usage line."""
