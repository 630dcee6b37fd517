"""Scenes: load a built-in scene or a TOML file, apply --set overrides, validate.

    load_scene(name_or_path, overrides=()) -> validated scene dict
    apply_overrides(raw, ["eos.gamma=4", "walls.left.T=90", "initial.regions[0].T=70"])
    list_builtin() -> [(name, description)], builtin_path(name) -> Path
See schema.py for the structure of the validated dict, tomlio.dumps to write it back.
"""
from __future__ import annotations

import copy
import re
import tomllib
from pathlib import Path

from ..errors import SceneError
from .schema import SCHEMA, validate
from .tomlio import dumps

__all__ = ["load_scene", "apply_overrides", "list_builtin", "builtin_path", "validate", "dumps", "SCHEMA"]

BUILTIN_DIR = Path(__file__).parent / "builtin"
_SEGMENT = re.compile(r"^([A-Za-z0-9_-]+)((?:\[\d+\])*)$")


def _builtin_names() -> list[str]:
    return sorted(p.stem for p in BUILTIN_DIR.glob("*.toml"))


def list_builtin() -> list[tuple[str, str]]:
    """(name, description) of every built-in scene, sorted by name."""
    out = []
    for name in _builtin_names():
        with open(BUILTIN_DIR / f"{name}.toml", "rb") as f:
            out.append((name, tomllib.load(f).get("description", "")))
    return out


def builtin_path(name: str) -> Path:
    """Path of built-in scene `name`; SceneError if there is none."""
    path = BUILTIN_DIR / f"{name}.toml"
    if "/" in name or "\\" in name or not path.is_file():
        raise SceneError("", f"no built-in scene {name!r}; built-in scenes are: {', '.join(_builtin_names())}")
    return path


def parse_value(text: str):
    """A --set value: a TOML value (4, 0.5, true, [0, -0.001], "x"), else the bare text as a string."""
    try:
        parsed = tomllib.loads("v = " + text)
    except tomllib.TOMLDecodeError:
        return text.strip()
    return parsed["v"] if list(parsed) == ["v"] else text.strip()


def apply_overrides(raw: dict, items) -> dict:
    """Return a copy of raw with each "dotted.key=VALUE" applied (later items win).
    Keys are not checked here: validate() reports unknown ones with did-you-mean."""
    out = copy.deepcopy(raw)
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise SceneError("--set", f"expected KEY=VALUE, got {item!r}")
        steps = _key_steps(key, item)
        node = out
        for i, step in enumerate(steps[:-1]):
            node = _descend(node, step, _display(steps[: i + 1]), want_list=isinstance(steps[i + 1], int))
        last = steps[-1]
        if isinstance(last, int) and last >= len(node):
            raise SceneError(_display(steps), f"no such entry ({_display(steps[:-1])} has {len(node)})")
        node[last] = parse_value(text)
    return out


def _key_steps(key: str, item: str) -> list:
    """'initial.regions[0].T' -> ['initial', 'regions', 0, 'T']"""
    steps = []
    for segment in key.split("."):
        match = _SEGMENT.match(segment)
        if not match:
            raise SceneError("--set", f"bad key {key!r} in {item!r} (use e.g. eos.gamma or initial.regions[0].T)")
        steps.append(match.group(1))
        steps += [int(i) for i in re.findall(r"\d+", match.group(2))]
    return steps


def _display(steps: list) -> str:
    return "".join(f"[{s}]" if isinstance(s, int) else ("." if i else "") + s for i, s in enumerate(steps))


def _descend(node, step, path: str, want_list: bool):
    """node[step], creating a missing table key; checks it is what the next step needs."""
    if isinstance(step, int):
        if step >= len(node):
            raise SceneError(path, f"no such entry ({path.rpartition('[')[0]} has {len(node)})")
        child = node[step]
    else:
        child = node.setdefault(step, [] if want_list else {})
    if want_list and not isinstance(child, list):
        raise SceneError(path, "is not an array of tables, cannot index it")
    if not want_list and not isinstance(child, dict):
        raise SceneError(path, "is not a table, cannot set a key inside it")
    return child


def load_raw(name_or_path: str) -> tuple[dict, str]:
    """Raw TOML dict of a built-in scene or file, and where it came from."""
    try:
        path = builtin_path(name_or_path)
    except SceneError:
        path = Path(name_or_path)
        if not path.is_file():
            raise SceneError("", (
                f"scene {name_or_path!r}: no such built-in scene or file; built-in scenes are: "
                f"{', '.join(_builtin_names())} (see `python -m psph list`)")) from None
    try:
        with open(path, "rb") as f:
            return tomllib.load(f), str(path)
    except tomllib.TOMLDecodeError as e:
        raise SceneError("", f"{path}: invalid TOML: {e}") from None
    except UnicodeDecodeError:
        raise SceneError("", f"{path}: invalid TOML: the file is not UTF-8 text") from None
    except OSError as e:
        raise SceneError("", f"{path}: cannot read: {e.strerror}") from None


def load_scene(name_or_path: str, overrides=()) -> dict:
    """Load a built-in scene (by name) or a TOML file, apply --set overrides, validate."""
    raw, _ = load_raw(name_or_path)
    return validate(apply_overrides(raw, overrides))
