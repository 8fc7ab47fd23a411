"""The planner's gait libraries on disk, so that a new process does not solve them again.

A library (per family: the capability along x, y, theta and a guess gait for each, plus the
traced junction polygons with their displacements) costs 3 one-cycle optima per family (for
the families with momentum each solved twice, once from a coarse start), 10-20 s for the
three families at N = 40-60. It depends on the system and its parameters, the
limits, the junction, the transcription (N, degree, scheme, period), the solver options and
the planner's own rules; all of these are in the key the planner passes
(:func:`snakeplan.planning.gait_library`), and the entry also records the snakeplan version
and this format. The file is ``$SNAKEPLAN_CACHE/library/library-<sha256 of the key>.json``
(default ``~/.cache/snakeplan``; the first 40 hex digits of the SHA-256).

An entry is plain JSON (numbers only, never code) and is used only if it is trusted: a
regular file and folder owned by this user that nobody else can write, at most
``MAX_ENTRY_BYTES``, valid UTF-8 JSON without NaN, of this format, version and key, with the
SHA-256 of its content it records, and curves that make valid gaits of the right shape. A
corrupt, stale or foreign entry is rebuilt (and replaced atomically), never trusted.
Libraries whose base problem has custom constraints or costs (Python callables) stay in
memory only: their key has no stable text.

The steady reference phases (:func:`snakeplan.planning.steady_reference`: one three-cycle
curve per family with momentum and body direction, solved when a plan first needs it) are
entries of their own, of format ``REFERENCE_FORMAT``, under the library's key and the
direction, with the same checks.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from ..errors import SnakeplanError
from ..files import atomic_path, cache_root, is_private, json_text, write_text
from ..gaits import HermiteGait

#: Format of an entry; bumped when the planner's library rules change what an entry means.
FORMAT = "snakeplan.gait-library/1"
#: Format of a steady reference phase's entry.
REFERENCE_FORMAT = "snakeplan.steady-reference/1"
#: Largest entry read (a library of 16 polygons at N = 480 is about 2 MB).
MAX_ENTRY_BYTES = 32 * 2**20
DIRECTIONS = ("x", "y", "theta")
#: What reading a well-signed entry of the wrong shape raises: the entry is not trusted.
_MALFORMED = (ValueError, TypeError, KeyError, IndexError, AttributeError, SnakeplanError)


def folder() -> Path:
    """Return the folder of the gait library entries.

    Returns
    -------
    pathlib.Path
        ``library`` in snakeplan's cache folder (:func:`snakeplan.files.cache_root`); not
        created here.
    """
    return cache_root() / "library"


def key_text(key) -> str | None:
    """Return the key as stable text, or None when it has none.

    The text is the key's repr (numbers, strings, tuples); a key holding objects whose repr
    names an address (custom constraints and costs) has no stable text.

    Parameters
    ----------
    key : tuple
        The planner's key of a library or steady reference.

    Returns
    -------
    str or None
        The text, or None when the repr holds ``" at 0x"`` or ``"<"``.
    """
    text = repr(key)
    return None if " at 0x" in text or "<" in text else text


def path_for(text: str) -> Path:
    """Return the file of the entry stored under a key's text.

    Parameters
    ----------
    text : str
        The key as stable text (:func:`key_text`).

    Returns
    -------
    pathlib.Path
        ``library-<the first 40 hex digits of the text's SHA-256>.json`` in :func:`folder`.
    """
    return folder() / f"library-{hashlib.sha256(text.encode()).hexdigest()[:40]}.json"


def _gait_data(g: HermiteGait) -> dict:
    return {"breaks": g.breaks.tolist(), "r": np.asarray(g.knot_r).tolist(), "rdot": np.asarray(g.knot_rdot).tolist(),
            "name": g.name}


def _content_digest(body: dict) -> str:
    return hashlib.sha256(json.dumps(body, sort_keys=True, allow_nan=False).encode()).hexdigest()


def save(text: str, lib: dict, version: str) -> None:
    """Write a gait library under the key ``text``, atomically, in a folder private to this user.

    The entry holds, per body direction, the capability and the guess gait, and the traced
    polygons with their one-cycle displacements, with the format, version, key and the
    SHA-256 of its content; the file is made readable and writable by this user only.

    Parameters
    ----------
    text : str
        The key as stable text (:func:`key_text`).
    lib : dict
        The library as :func:`snakeplan.planning.gait_library` makes it: ``"x"``, ``"y"``,
        ``"theta"`` -> (capability (m or rad per cycle), guess HermiteGait), and ``"seeds"``
        -> list of (HermiteGait, (3,) one-cycle displacement (m, m, rad)).
    version : str
        The snakeplan version the entry records.

    Raises
    ------
    OSError
        If the folder or the file cannot be written.
    SnakeplanError
        If a number is NaN or Inf (:func:`snakeplan.files.json_text`).
    """
    _write(text, FORMAT, version, {
        "directions": {d: {"capability": float(lib[d][0]), "guess": _gait_data(lib[d][1])} for d in DIRECTIONS},
        "seeds": [{"gait": _gait_data(g), "displacement": [float(v) for v in mv]} for g, mv in lib["seeds"]]})


def load(text: str, version: str, m: int):
    """Return the library stored under the key ``text``, or None.

    None when there is no entry or it is not trusted (see the module docstring): a file
    that is not private, too large, not valid JSON, of another format, version, key or
    checksum, or whose content is malformed.

    Parameters
    ----------
    text : str
        The key as stable text (:func:`key_text`).
    version : str
        The snakeplan version the entry must record.
    m : int
        The number of base joints the curves must have.

    Returns
    -------
    dict or None
        ``"x"``, ``"y"``, ``"theta"`` -> (capability (m or rad per cycle), guess
        HermiteGait), and ``"seeds"`` -> list of (HermiteGait, (3,) ndarray one-cycle
        displacement (m, m, rad)); or None.
    """
    data = _read(text, FORMAT, version)
    try:
        return None if data is None else _checked(data, m)
    except _MALFORMED:
        return None


def save_reference(text: str, gait: HermiteGait | None, version: str) -> None:
    """Write a steady reference phase under the key ``text``, atomically.

    The steady reference phase (:func:`snakeplan.planning.steady_reference`): its three-cycle
    curve, or None when its NLP did not converge (so that a new process does not try it
    again).

    Parameters
    ----------
    text : str
        The key as stable text (:func:`key_text`).
    gait : HermiteGait or None
        The three-cycle curve a, s, b, or None.
    version : str
        The snakeplan version the entry records.

    Raises
    ------
    OSError
        If the folder or the file cannot be written.
    SnakeplanError
        If a number is NaN or Inf (:func:`snakeplan.files.json_text`).
    """
    _write(text, REFERENCE_FORMAT, version, {"gait": None if gait is None else _gait_data(gait)})


def load_reference(text: str, version: str, m: int):
    """Return the steady reference stored under ``text`` for a base of ``m`` joints.

    Parameters
    ----------
    text : str
        The key as stable text (:func:`key_text`).
    version : str
        The snakeplan version the entry must record.
    m : int
        The number of base joints the curve must have.

    Returns
    -------
    found : bool
        False when there is no entry or it is not trusted (see the module docstring).
    gait : HermiteGait or None
        The three-cycle curve a, s, b; None when it is not found or its NLP did not converge.
    """
    data = _read(text, REFERENCE_FORMAT, version)
    try:
        if data is None:
            return False, None
        return True, None if data["gait"] is None else _gait(data["gait"], m)
    except _MALFORMED:
        return False, None


def _write(text: str, fmt: str, version: str, content: dict) -> None:
    body = {"format": fmt, "snakeplan_version": version, "key": text, **content}
    data = {**body, "content_sha256": _content_digest(body)}
    path = path_for(text)
    path.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    with atomic_path(path, ".json", force=True) as tmp:
        write_text(tmp, json_text(data, path))
    os.chmod(path, 0o600)  # (whatever the umask: load trusts only what nobody else can write)


def _read(text: str, fmt: str, version: str) -> dict | None:
    """Return the entry under ``text`` if it is trusted, else None.

    Trusted and of this format, version, key and checksum (its content still to be
    checked).
    """
    path = path_for(text)
    try:
        if not (is_private(path.parent) and is_private(path)) or path.stat().st_size > MAX_ENTRY_BYTES:
            return None
        with open(path, "rb") as fh:
            data = json.loads(fh.read().decode("utf-8"), parse_constant=_no_constant)
    except (OSError, UnicodeDecodeError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != fmt or data.get("snakeplan_version") != version:
        return None
    if data.get("key") != text:
        return None
    body = {k: v for k, v in data.items() if k != "content_sha256"}
    if data.get("content_sha256") != _content_digest(body):
        return None
    return data


def _no_constant(name):
    raise ValueError(f"{name} in a library entry")


def _checked(data: dict, m: int):
    lib = {}
    for d in DIRECTIONS:
        entry = data["directions"][d]
        cap = entry["capability"]
        if isinstance(cap, bool) or not isinstance(cap, (int, float)) or not math.isfinite(cap) or cap < 0:
            return None
        lib[d] = (float(cap), _gait(entry["guess"], m))
    seeds = data["seeds"]
    if not isinstance(seeds, list):
        return None
    lib["seeds"] = []
    for s in seeds:
        mv = np.asarray(s["displacement"], dtype=float)
        if mv.shape != (3,) or not np.all(np.isfinite(mv)):
            return None
        lib["seeds"].append((_gait(s["gait"], m), mv))
    return lib


def _gait(d: dict, m: int) -> HermiteGait:
    """Return a Hermite gait from an entry's curve; ValueError unless it is well formed."""
    breaks = np.asarray(d["breaks"], dtype=float)
    r, rd = np.asarray(d["r"], dtype=float), np.asarray(d["rdot"], dtype=float)
    k = breaks.size - 1
    if k < 1 or r.shape != (k, m) or rd.shape != (k, m) or not isinstance(d["name"], str):
        raise ValueError("a library curve of the wrong shape")
    if not (np.all(np.isfinite(breaks)) and np.all(np.isfinite(r)) and np.all(np.isfinite(rd))):
        raise ValueError("a library curve with a non-finite number")
    if np.max(np.abs(r)) > 1e3 or np.max(np.abs(rd)) > 1e6:
        raise ValueError("a library curve out of range")
    return HermiteGait(breaks, r, rd, name=d["name"])
