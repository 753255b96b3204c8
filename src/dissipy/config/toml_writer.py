"""A small TOML writer for plain data (tables, arrays of tables, scalars, arrays).

Enough for echoing a validated input back (``input.resolved.toml``) and for checkpoints;
``tomllib.loads(dumps(d)) == d`` for every dict of str, bool, int, float, lists and dicts.
"""

import json
import math
import re

_BARE = re.compile(r"^[A-Za-z0-9_-]+$")


def _key(k: str) -> str:
    return k if _BARE.match(k) else json.dumps(k)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML: {v!r}")


def _is_table_array(v) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def _emit(data: dict, prefix: str, lines: list):
    scalars = {k: v for k, v in data.items()
               if v is not None and not isinstance(v, dict) and not _is_table_array(v)}
    for k, v in scalars.items():
        lines.append(f"{_key(k)} = {_value(v)}")
    for k, v in data.items():
        name = f"{prefix}.{_key(k)}" if prefix else _key(k)
        if isinstance(v, dict):
            if any(not isinstance(x, dict) and not _is_table_array(x) and x is not None
                   for x in v.values()) or not v:
                lines.extend(["", f"[{name}]"])
            _emit(v, name, lines)
        elif _is_table_array(v):
            for item in v:
                lines.extend(["", f"[[{name}]]"])
                _emit_inline_only(item, lines)


def _emit_inline_only(item: dict, lines: list):
    for k, v in item.items():
        if v is not None:
            lines.append(f"{_key(k)} = {_value(v)}")


def dumps(data: dict, header: str = "") -> str:
    """TOML text for ``data`` (``None`` values are omitted), after ``header`` comment lines."""
    lines = [f"# {h}" if h else "#" for h in header.splitlines()] if header else []
    _emit(data, "", lines)
    return "\n".join(lines).lstrip("\n") + "\n"
