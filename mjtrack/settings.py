"""The sequence settings file (``sequence.toml``): its schema, reading with checks, writing.

Every value is checked when the file is read, so a mistake is reported once, with the file, the
table and key, and what was expected; unknown keys get the close valid ones suggested.
Units in the file: metres, degrees, pixels, frames per second.
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

from .errors import MjtrackError, unknown_name

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

SETTINGS_FILE = "sequence.toml"


def _number(lo: float = -math.inf, hi: float = math.inf, *, lo_open: bool = False):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return "a number"
        if not math.isfinite(v) or v < lo or v > hi or (lo_open and v == lo):
            left = "(" if lo_open else "["
            return f"a number in {left}{lo:g}, {hi:g}]"
        return None

    return check


def _integer(lo: int = -(2**31), hi: int = 2**31):
    def check(v):
        if isinstance(v, bool) or not isinstance(v, int):
            return "an integer"
        if v < lo or v > hi:
            return f"an integer in [{lo}, {hi}]"
        return None

    return check


def _vector3(v):
    ok = (
        isinstance(v, list)
        and len(v) == 3
        and all(
            not isinstance(x, bool) and isinstance(x, (int, float)) and math.isfinite(x) for x in v
        )
    )
    return None if ok else "a list of three numbers"


def _string(v):
    return None if isinstance(v, str) and v else "a non-empty string"


def _boolean(v):
    return None if isinstance(v, bool) else "true or false"


def _choice(*options: str):
    def check(v):
        return None if v in options else "one of " + ", ".join(options)

    return check


def _string_or_list(v):
    if isinstance(v, str) and v:
        return None
    if isinstance(v, list) and v and all(isinstance(x, str) and x for x in v):
        return None
    return "a string or a list of strings"


#: table -> key -> check (returns None when the value is right, else what was expected).
SCHEMA: dict[str, dict[str, Callable[[Any], str | None]]] = {
    "sequence": {
        "frames": _string,
        "fps": _number(0, 1000, lo_open=True),
        "foreground": _choice("background", "person"),
        "keypoints": _choice("none", "mediapipe"),
    },
    "camera": {
        "width": _integer(8, 16384),
        "height": _integer(8, 16384),
        "fovy": _number(1, 170),
        "focal": _number(1, 1e6),
        "position": _vector3,
        "look_at": _vector3,
        "up": _vector3,
        "track": _string,
    },
    "body": {"model": _string, "height": _number(0.5, 2.5), "size": None},
    "track": {
        "params": _string_or_list,
        "bodies": _string_or_list,
        "start": _integer(0),
        "direction": _choice("forward", "backward", "both"),
        "side": _choice("auto", "left", "right"),
        "samples": _integer(50, 1_000_000),
        "levels": _integer(1, 8),
        "coarse_fraction": _number(0.01, 1.0),
        "fine_sigma": _number(0, 20),
        "coarse_stride": _integer(1, 8),
        "iterations": _integer(1, 100),
        "tolerance": _number(0, 1),
        "coarse_tolerance": _number(0, 1),
        "lam": _number(0, 1e6),
        "prior_decay": _number(0, 1),
        "decay_translation": _boolean,
        "sigma_rot": _number(0, 10, lo_open=True),
        "sigma_trans": _number(0, 10, lo_open=True),
        "predict": _boolean,
        "iterate": _boolean,
        "equalize": _boolean,
        "huber": _number(0, 100),
        "proximal_first": _choice("auto", "always", "never"),
        "jump": _number(1, 1e6),
        "stop_rise": _number(0, 1e6),
        "residual_floor": _number(0, 255),
        "ranges": _choice("clip", "bound"),
        "range_slack": _number(0, 10),
        "degraded_support": _number(0, 1),
        "lost_support": _number(0, 1),
        "lost_frames": _integer(1, 1000),
        "maps": _choice("raycast", "render"),
        "map_stride": _integer(0, 16),
        "cond_warn": _number(1, math.inf),
        "pose_prior": _number(0, 1e6),
        "pose_sigma": _number(0, 10, lo_open=True),
        "pose_centre": _choice("zero", "start"),
        "twist_heading": _boolean,
        "ankle_sigma": _number(0, 10, lo_open=True),
        "pitch_sigma": _number(0, 10, lo_open=True),
        "symmetry": _number(0, 1e6),
        "hold_hidden": _boolean,
        "rewind": _boolean,
        "reanchor": _number(0, 10),
        "heading": _number(0, 1e6),
        "heading_sigma": _number(0, 10, lo_open=True),
        "floor": _number(0, 1e6),
        "contact": _number(0, 1e6),
        "mirror": _choice("auto", "half-period", "copy", "none"),
        "symmetry_sigma": _number(0, 10, lo_open=True),
        "anchor": _number(0, 1e3),
        "work_size": _integer(0, 16384),
        "fit_limbs": _integer(0, 1_000_000),
        "silhouette": _number(0, 1e3),
        "silhouette_gain": _number(0, 1e3, lo_open=True),
        "silhouette_samples": _integer(0, 100_000),
        "off_person": _number(0, 1),
        "contour": _number(0, 1e3),
        "keypoints": _number(0, 1e3),
        "occlusion_margin": _integer(0, 32),
        "moving_background": _boolean,
        "visible_next": _boolean,
        "refine": _integer(0, 2),
        "anchor_samples": _integer(0, 1_000_000),
        "anchor_depth_tol": _number(0, 1, lo_open=True),
        "anchor_squeeze": _number(0, 1e3),
        "reacquire": _boolean,
        "find_limbs": _boolean,
        "seed_step": _number(0, 1, lo_open=True),
        "seed_range": _integer(0, 50),
        "seed": _integer(0),
    },
    "pose": {},  # joint names: checked against the model
}

REQUIRED = {
    "sequence": ("frames", "fps"),
    "camera": ("width", "height", "position", "look_at"),
}


def read_settings(path: str | Path) -> dict:
    """Read and check a settings file; returns its tables as nested dicts.

    Raises
    ------
    MjtrackError
        The file is missing or unreadable, is not valid TOML (the message gives line and
        column), or a value is missing, unknown, of the wrong type or out of range.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise MjtrackError(f"{path}: no settings file (write one, or run mjtrack synth)") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise MjtrackError(f"{path}: cannot read the settings file: {exc}") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise MjtrackError(f"{path}: not valid TOML: {exc}") from None
    return check_settings(data, where=str(path))


def parse_override(text: str, *, table: str = "track") -> tuple[str, Any]:
    """``KEY=VALUE`` (a TOML value) from the command line, checked as ``[table] KEY`` is.

    >>> parse_override("silhouette=0")
    ('silhouette', 0)
    """
    key, sep, value = text.partition("=")
    key = key.strip()
    if not sep or not key:
        raise MjtrackError(f"--set {text}: expected KEY=VALUE (a [{table}] key)")
    try:
        parsed = tomllib.loads(f"v = {value.strip()}")["v"]
    except tomllib.TOMLDecodeError:
        parsed = value.strip()  # a bare word: a string
    check_value(table, key, parsed, where=f"--set {text}")
    return key, parsed


def check_value(table: str, key: str, value: Any, *, where: str) -> None:
    """Check one ``[table] key`` value (not [pose], not [body.size])."""
    keys = SCHEMA[table]
    if key not in keys:
        raise unknown_name("key", key, list(keys), where=f"{where}: [{table}]")
    problem = keys[key](value)
    if problem:
        raise MjtrackError(f"{where}: [{table}] {key}: expected {problem}, got {value!r}")


def check_settings(data: dict, *, where: str) -> dict:
    """Check parsed settings against :data:`SCHEMA` (see :func:`read_settings`)."""
    for table, value in data.items():
        if table not in SCHEMA:
            raise unknown_name("table", f"[{table}]", [f"[{t}]" for t in SCHEMA], where=where)
        if not isinstance(value, dict):
            raise MjtrackError(f"{where}: {table} must be a table ([{table}])")
    for table, keys in SCHEMA.items():
        section = data.get(table, {})
        if table == "pose":
            for key, v in section.items():
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise MjtrackError(f"{where}: [pose] {key}: expected a number, got {v!r}")
            continue
        for key, v in section.items():
            if key not in keys:
                raise unknown_name("key", key, list(keys), where=f"{where}: [{table}]")
            check = keys[key]
            if check is None:  # [body.size]: checked when the body is built
                if not isinstance(v, dict):
                    raise MjtrackError(f"{where}: [{table}] {key} must be a table")
                for sk, sv in v.items():
                    problem = _number(0, 5, lo_open=True)(sv)
                    if problem:
                        raise MjtrackError(
                            f"{where}: [body.size] {sk}: expected {problem}, got {sv!r}"
                        )
                continue
            check_value(table, key, v, where=where)
        for key in REQUIRED.get(table, ()):
            if key not in section:
                raise MjtrackError(f"{where}: [{table}] {key} is missing")
    camera = data["camera"]
    if ("fovy" in camera) == ("focal" in camera):
        raise MjtrackError(f"{where}: [camera] give one of fovy (degrees) and focal (pixels)")
    return data


def _toml_value(v) -> str:
    if hasattr(v, "item") and not isinstance(v, (list, tuple, str)):  # numpy scalars
        v = v.item()
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return repr(round(v, 6))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def format_settings(data: dict, comments: dict[str, str] | None = None) -> str:
    """Settings as TOML text, tables in schema order, with an optional comment per table."""
    comments = comments or {}
    lines = ["# mjtrack sequence settings. Units: m, degrees, pixels, frames per second.", ""]
    for table in SCHEMA:
        if table not in data:
            continue
        section = data[table]
        if table in comments:
            lines.append(f"# {comments[table]}")
        lines.append(f"[{table}]")
        subtables = {k: v for k, v in section.items() if isinstance(v, dict)}
        for key, v in section.items():
            if not isinstance(v, dict):
                lines.append(f"{key} = {_toml_value(v)}")
        for name, sub in subtables.items():
            lines.append("")
            lines.append(f"[{table}.{name}]")
            for key, v in sub.items():
                lines.append(f"{key} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)
