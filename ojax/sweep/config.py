"""Sweep configurations as TOML files (standard-library ``tomllib``), checked by a schema.

A schema maps each key to a :class:`Param` (type, valid range, default). Unknown keys,
wrong types and out-of-range values raise ``ValueError`` naming the key and its valid range.
Nested tables are flattened with dots: ``[range] a = [0.012, 0.018]`` is key ``range.a``.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Any, NamedTuple


class Param(NamedTuple):
    """One configuration key: its type, valid closed range and default.

    ``kind`` is ``"int"``, ``"float"``, ``"str"``, ``"bool"`` or ``"interval"`` (a pair
    [lo, hi] with lo <= hi, both inside [low, high]). ``choices`` restricts a ``str``.
    """

    kind: str
    default: Any
    low: float = -math.inf
    high: float = math.inf
    choices: tuple = ()
    help: str = ""


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


def _check(key: str, p: Param, v):
    rng = f"[{p.low}, {p.high}]"
    if p.kind == "bool":
        if not isinstance(v, bool):
            raise ValueError(f"{key} must be true or false, got {v!r}")
        return v
    if p.kind == "str":
        if not isinstance(v, str) or (p.choices and v not in p.choices):
            raise ValueError(f"{key} must be one of {list(p.choices)}, got {v!r}")
        return v
    if p.kind == "interval":
        if (
            not isinstance(v, list | tuple)
            or len(v) != 2
            or not all(isinstance(x, int | float) and not isinstance(x, bool) for x in v)
        ):
            raise ValueError(f"{key} must be a pair [lo, hi] within {rng}, got {v!r}")
        lo, hi = float(v[0]), float(v[1])
        if not (p.low <= lo <= hi <= p.high):
            raise ValueError(f"{key} must be a pair [lo, hi] with lo <= hi within {rng}, got {v!r}")
        return [lo, hi]
    if p.kind == "int":
        if not isinstance(v, int) or isinstance(v, bool):
            raise ValueError(f"{key} must be an integer in {rng}, got {v!r}")
    elif p.kind == "float":
        if not isinstance(v, int | float) or isinstance(v, bool):
            raise ValueError(f"{key} must be a number in {rng}, got {v!r}")
        v = float(v)
    else:  # pragma: no cover - schema bug
        raise TypeError(f"unknown Param kind {p.kind!r}")
    if not (p.low <= v <= p.high) or (isinstance(v, float) and math.isnan(v)):
        raise ValueError(f"{key} must be in {rng}, got {v!r}")
    return v


def validate_config(raw: dict, schema: dict[str, Param]) -> dict:
    """Defaults overlaid with ``raw`` (nested or dotted keys), every value checked."""
    flat = _flatten(raw)
    unknown = sorted(set(flat) - set(schema))
    if unknown:
        raise ValueError(f"unknown key(s) {unknown}; valid keys: {sorted(schema)}")
    out = {k: p.default for k, p in schema.items()}
    for k, v in flat.items():
        out[k] = _check(k, schema[k], v)
    return out


def load_config(path, schema: dict[str, Param]) -> dict:
    """Read a TOML file and validate it against ``schema`` (see :func:`validate_config`)."""
    path = Path(path)
    try:
        raw = tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ValueError(f"config: no such file {path}") from None
    except tomllib.TOMLDecodeError as e:
        raise ValueError(f"config: {path} is not valid TOML ({e})") from None
    return validate_config(raw, schema)
