"""Finding and reading a problem file: the shipped names, a name's path, the text and its TOML.

The named problems are the files of ``snakeplan._problems`` (the top-level ``problems/``
folder, installed with the package); :func:`problem_path` gives the file a name or a path
reads. A problem file is untrusted input: reading it runs no code and writes nothing. Only a
regular file is opened (a directory, FIFO or device is refused from its ``stat``), at most
:data:`~snakeplan.bounds.MAX_PROBLEM_BYTES` (1 MiB) of it, as UTF-8 text
(:func:`read_problem_text`); TOML that is not valid, nested too deeply or holds an integer
beyond Python's int-to-str limit is a one-line error naming the file (:func:`parse_toml`).
"""

from __future__ import annotations

import os
import stat
import sys
import tomllib
from importlib import resources
from pathlib import Path

from ..bounds import MAX_PROBLEM_BYTES
from ..errors import InputError, did_you_mean, shown


def _packaged() -> dict[str, Path]:
    """Return the shipped problem files by name.

    The installed ``snakeplan._problems`` package data, or the top-level ``problems/``
    folder when snakeplan is imported from a source checkout (there the source
    ``snakeplan/`` folder shadows the installed package).
    """
    try:
        folder = resources.files("snakeplan._problems")
    except ModuleNotFoundError:
        folder = Path(__file__).resolve().parents[2] / "problems"
    return {Path(p.name).stem: Path(str(p)) for p in folder.iterdir() if p.name.endswith(".toml")}


def names() -> list[str]:
    """Return the names of the shipped problems.

    Returns
    -------
    list of str
        The names (file stems of the shipped ``.toml`` files), sorted.
    """
    return sorted(_packaged())


def _shown(path) -> str:
    """Return a path as messages show it: as is, or quoted when it holds a control character.

    So that a message stays one line.
    """
    text = str(path)
    return text if text.isprintable() else repr(text)


def read_problem_text(path, source: str | None = None) -> str:
    """Return the text of a problem file, read as untrusted input.

    Only a regular file is opened: a directory, FIFO, device or socket is refused from its
    ``stat`` (opening a FIFO would block, reading a device might never end). The size is
    checked before reading, then at most ``MAX_PROBLEM_BYTES + 1`` bytes are read (the file may
    grow meanwhile). NUL bytes (a binary file) and bytes that are not UTF-8 are one-line
    errors naming the file.

    Parameters
    ----------
    path : str or path-like
        The problem file.
    source : str, optional
        How messages name the file (default: the path, quoted if it holds a control
        character).

    Returns
    -------
    str
        The UTF-8 text, without a leading byte-order mark.

    Raises
    ------
    InputError
        If the file does not exist or cannot be read, is not a regular file, is larger than
        MAX_PROBLEM_BYTES (1 MiB), holds a NUL byte or is not UTF-8.
    """
    source = _shown(path) if source is None else source
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise InputError(f"{source}: no such problem file") from None
    except (OSError, ValueError) as exc:  # ValueError: a NUL in the path
        raise InputError(f"{source}: cannot read ({getattr(exc, 'strerror', None) or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{source}: is a directory, not a problem file")
    if not stat.S_ISREG(st.st_mode):
        raise InputError(f"{source}: not a regular file (a FIFO, device or socket): refused without opening it")
    if st.st_size > MAX_PROBLEM_BYTES:
        raise InputError(f"{source}: {st.st_size} bytes is more than snakeplan reads ({MAX_PROBLEM_BYTES} bytes)")
    try:
        # O_NONBLOCK: should the path have become a FIFO since the stat, the open does not
        # wait for a writer, and the fstat below refuses it
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_NOCTTY", 0))
        with os.fdopen(fd, "rb") as f:
            if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
                raise InputError(f"{source}: not a regular file (a FIFO, device or socket)")
            raw = f.read(MAX_PROBLEM_BYTES + 1)
    except OSError as exc:
        raise InputError(f"{source}: cannot read ({exc.strerror})") from None
    if len(raw) > MAX_PROBLEM_BYTES:
        raise InputError(f"{source}: more than snakeplan reads ({MAX_PROBLEM_BYTES} bytes)")
    nul = raw.find(b"\0")
    if nul >= 0:
        raise InputError(f"{source}: a binary file, not TOML text (a NUL byte at offset {nul})")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"{source}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None
    return text.removeprefix("\ufeff")  # a byte-order mark, as some editors write


def parse_toml(text: str, source: str) -> dict:
    """Parse TOML text; a one-line InputError names ``source`` if it is not valid.

    Parameters
    ----------
    text : str
        The TOML text.
    source : str
        Names the file in errors.

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    InputError
        If the text is not valid TOML, its arrays or tables are nested too deeply, or it has
        an integer beyond Python's int-to-str limit.
    """
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{source}: not valid TOML ({' '.join(str(exc).split())})") from None
    except RecursionError:  # tomllib parses nested arrays and tables recursively
        raise InputError(f"{source}: not valid TOML (arrays or tables nested too deeply)") from None
    except ValueError as exc:  # an integer literal beyond Python's int-to-str limit
        raise InputError(f"{source}: {_too_long(exc)}") from None


def _too_long(exc: ValueError) -> str:
    """Return the reason of a ValueError tomllib raised besides a TOMLDecodeError, in one line.

    Such an error is an integer of more than sys.get_int_max_str_digits() digits.
    """
    if "integer string conversion" in str(exc):
        return f"an integer of more than {sys.get_int_max_str_digits()} digits (far beyond any number a key takes)"
    return f"not valid TOML ({shown(' '.join(str(exc).split()), 200)})"


def problem_path(name_or_path) -> Path:
    """Return the file a problem name or path reads.

    A named problem's installed file first (as ``snakeplan list`` names them), else the
    path itself, when it ends in ``.toml`` or exists.

    Parameters
    ----------
    name_or_path : str or path-like
        A named problem (``"vis-kinematic-x"``) or a path.

    Returns
    -------
    pathlib.Path
        The file (not checked to exist for a path ending in ``.toml``).

    Raises
    ------
    InputError
        If it is neither a named problem nor a path that ends in ``.toml`` or exists (the
        message suggests the closest name and lists the valid ones).
    """
    text = str(name_or_path)
    shipped = _packaged()
    if text in shipped:
        return shipped[text]
    if text.endswith(".toml") or "\0" in text or os.path.lexists(text):
        return Path(text)
    raise InputError(f"unknown problem {shown(text)}{did_you_mean(text, shipped)}; valid: {', '.join(sorted(shipped))} "
                     "(or a path to a .toml file)")
