"""Minimal TOML emitter for validated scenes (tomllib only reads).

Sections become [tables], lists of tables become [[arrays of tables]], small
tables inside a section (wall sides) become inline tables. Floats use repr so
tomllib reads back the identical value; None values are omitted."""

from __future__ import annotations

import math
import re

_BARE_KEY = re.compile(r"^[A-Za-z0-9_-]+$")
_ESCAPES = {'"': '\\"', "\\": "\\\\", "\b": "\\b", "\t": "\\t", "\n": "\\n", "\f": "\\f", "\r": "\\r"}


def _string(s: str) -> str:
    out = []
    for ch in s:
        if ch in _ESCAPES:
            out.append(_ESCAPES[ch])
        elif ord(ch) < 0x20 or ord(ch) == 0x7F:
            out.append(f"\\u{ord(ch):04X}")
        else:
            out.append(ch)
    return '"' + "".join(out) + '"'


def _key(k: str) -> str:
    return k if _BARE_KEY.match(k) else _string(k)


def value_text(v) -> str:
    """One value as TOML text."""
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        return repr(v)  # 'inf', '-inf', '0.1', '1e-05' are all valid TOML floats
    if isinstance(v, str):
        return _string(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(value_text(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {value_text(x)}" for k, x in v.items() if x is not None) + " }"
    raise TypeError(f"cannot write {type(v).__name__} value {v!r} as TOML")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _emit_table(d: dict, path: list[str], lines: list[str], top: bool) -> None:
    """Plain keys first (TOML requires them before any sub-table), then sub-tables."""
    subtables = []
    for k, v in d.items():
        if v is None:
            continue
        if (isinstance(v, dict) and top) or _is_table_array(v):
            subtables.append((k, v))
        else:
            lines.append(f"{_key(k)} = {value_text(v)}")
    for k, v in subtables:
        header = ".".join(_key(p) for p in path + [k])
        for item in v if isinstance(v, list) else [v]:
            lines.append("")
            lines.append(f"[[{header}]]" if isinstance(v, list) else f"[{header}]")
            _emit_table(item, path + [k], lines, top=False)


def dumps(d: dict) -> str:
    """TOML text for a (validated) scene dict; tomllib.loads(dumps(d)) == d minus Nones."""
    lines: list[str] = []
    _emit_table(d, [], lines, top=True)
    return "\n".join(lines).lstrip("\n") + "\n"
