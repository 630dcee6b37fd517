"""Where output goes: a safe directory name from a scene's name, and the checks a path must pass
before any rank starts work (the CLI runs them on rank 0 and broadcasts the verdict).

A scene's `name` is a label, not a path: `out/<slug of the name>` never leaves `out/`, whatever
the name holds ("../../x", "/etc", NUL). A path the user gives (--out, --png) is taken as given:
missing parent directories are created (as mkdir -p does), but a path that is a file, a device,
read-only, or under /proc, /sys or /dev is refused with one line naming the option.
"""

from __future__ import annotations

import os
import re
import tempfile

from psph.errors import InputError

OUT_ROOT = "out"
SLUG_MAX = 80
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")
# kernel and device file systems: nothing a run writes belongs there
_SYSTEM_DIRS = ("/proc", "/sys", "/dev")


def slug(label: str) -> str:
    """A directory name made from a label: runs of anything but letters, digits, '.', '_', '+', '-'
    become '-', no leading dots or dashes (no '..', no hidden directory), at most SLUG_MAX characters."""
    text = _UNSAFE.sub("-", str(label)).strip("-.")
    text = re.sub(r"-{2,}", "-", text)[:SLUG_MAX].rstrip("-.")
    return text or "scene"


def default_out(label: str, prefix: str = "") -> str:
    """out/<prefix><slug of label>: the output directory when the user gave no --out."""
    return os.path.join(OUT_ROOT, prefix + slug(label))


def output_root(given, label: str, prefix: str = "") -> str:
    """A command's output directory: --out as given, else out/<prefix><slug of label>; checked."""
    return check_output_dir(given if given is not None else default_out(label, prefix))


def _under_system_dir(path: str) -> str | None:
    real = os.path.realpath(path)
    for root in _SYSTEM_DIRS:
        if real == root or real.startswith(root + os.sep):
            return root
    return None


def _first_existing(path: str) -> str:
    """The path itself or its nearest existing ancestor."""
    probe = os.path.abspath(path)
    while not os.path.lexists(probe):
        parent = os.path.dirname(probe)
        if parent == probe:
            break
        probe = parent
    return probe


def check_output_dir(path, option: str = "--out") -> str:
    """A directory a run may write into: it exists as a writable directory, or can be created
    (every missing parent included). Returns the path; InputError naming `option` otherwise.
    Nothing is created here: the run creates it when it starts."""
    text = os.fspath(path) if path is not None else ""
    if not text.strip():
        raise InputError(f"{option}: empty path; give a directory, e.g. {option} out/my-run")
    if "\0" in text:
        raise InputError(f"{option}: the path contains a NUL character")
    system = _under_system_dir(text)
    if system:
        raise InputError(
            f"{option} {text}: is under {system}, a system directory, not a place for output; "
            "choose a directory of your own"
        )
    if os.path.lexists(text) and not os.path.isdir(text):
        raise InputError(
            f"{option} {text}: exists and is not a directory; give a directory "
            "(a run writes snapshots.h5, diagnostics.csv and run.json into it)"
        )
    base = _first_existing(text)
    if not os.path.isdir(base):
        raise InputError(f"{option} {text}: {base} is a file, so the directory cannot be created; choose another path")
    try:  # a real write: permissions, a read-only file system, quotas all show here
        with tempfile.TemporaryFile(dir=base):
            pass
    except OSError as exc:
        what = "is not writable" if base == os.path.abspath(text) else f"cannot be created in {base}"
        raise InputError(f"{option} {text}: {what} ({exc.strerror}); choose a directory you can write to") from None
    return text


def check_output_file(path, option: str) -> str:
    """A file a command may write (e.g. a PNG): its directory must pass check_output_dir."""
    text = os.fspath(path)
    if not text.strip() or text.endswith(os.sep):
        raise InputError(f"{option}: give a file name, e.g. {option} out/picture.png (got {text!r})")
    if os.path.isdir(text):
        raise InputError(f"{option} {text}: is a directory; give a file name inside it")
    parent = os.path.dirname(text) or "."
    if os.path.lexists(parent) and not os.path.isdir(parent):
        raise InputError(f"{option} {text}: {parent} is a file, not a directory; choose another path")
    check_output_dir(parent, option)
    if os.path.lexists(text) and not os.access(text, os.W_OK):
        raise InputError(f"{option} {text}: exists and is not writable")
    return text


def make_parent(path: str) -> None:
    """Create the directory a file is about to be written into (after check_output_file)."""
    parent = os.path.dirname(path)
    if parent:
        os.makedirs(parent, exist_ok=True)


def run_directory(path, option: str = "--restart") -> str:
    """The run directory named by `path`: the directory itself, or the directory of its snapshots.h5
    (so `--restart OUT/snapshots.h5` continues the run in OUT)."""
    text = os.fspath(path)
    if not text.strip():
        raise InputError(f"{option}: empty path; give the output directory of an earlier run")
    if os.path.isfile(text) and text.endswith(".h5"):
        return os.path.dirname(text) or "."
    if os.path.lexists(text) and not os.path.isdir(text):
        raise InputError(f"{option} {text}: is not a run directory or its snapshots.h5")
    return text
