"""Safe output files: checked before any work, written atomically, never over what they must not replace.

Every file snakeplan writes goes through :func:`atomic_path`: readers see the old file or the
new one, never half of one, and an interrupted or failed write leaves the old file as it was.
What a path may name is decided by :func:`check_output`, which the CLI calls on ``-o`` and
``--plot`` before any work, and again (through :func:`atomic_path`) at the moment of writing:

* the folder must exist and be writable;
* the target must be absent or a regular file, and never one of the command's input files;
* an existing file is replaced only if it is of the kind being written (a snakeplan JSON file
  for a solution, a picture of the same format for a picture), so that a typo in ``-o`` does
  not destroy a problem file, a picture or a paper;
* a symbolic link, a device file or a FIFO is refused. With ``force`` a link is replaced by
  the new file (its target is left alone) and a device or FIFO is written in place, never
  replaced by a rename; a directory is always refused.
"""

from __future__ import annotations

import json
import os
import stat
import tempfile
from contextlib import contextmanager

from .bounds import MAX_FILE_BYTES, MAX_JSON_DEPTH
from .errors import InputError, input_error

#: Leading bytes of the picture formats snakeplan writes, to recognise a picture it may replace.
_MAGIC = {"png": (b"\x89PNG",), "pdf": (b"%PDF",), "gif": (b"GIF87a", b"GIF89a"), "jpg": (b"\xff\xd8\xff",),
          "jpeg": (b"\xff\xd8\xff",), "eps": (b"%!PS",), "ps": (b"%!PS",), "tif": (b"II*\x00", b"MM\x00*"),
          "tiff": (b"II*\x00", b"MM\x00*"), "webp": (b"RIFF",)}
#: How much of an existing file is read to decide whether it is of the kind being written.
_SNIFF_BYTES = 4096


def _kind_of(head: bytes) -> str:
    """Return ``"json"`` (a snakeplan JSON file), a picture format, or ``"other"``."""
    text = head.lstrip()
    if text.startswith(b"{") and b'"snakeplan.' in head:
        return "json"
    for fmt, magics in _MAGIC.items():
        if any(head.startswith(m) for m in magics):
            return fmt
    if b"<svg" in head:
        return "svg"
    return "other"


def _same_kind(kind: str, suffix: str) -> bool:
    suffix = suffix.lower().lstrip(".")
    if kind == "json":
        return suffix in ("json", "")
    if kind in ("jpg", "jpeg"):
        return suffix in ("jpg", "jpeg")
    if kind in ("tif", "tiff"):
        return suffix in ("tif", "tiff")
    if kind in ("eps", "ps"):
        return suffix in ("eps", "ps")
    return kind == suffix


def check_output(path, *, suffix: str | None = None, inputs=(), others=(), force: bool = False) -> bool:
    """Check that ``path`` may be written (see the module docstring), before any work.

    Parameters
    ----------
    path : str or os.PathLike
        The file to be written.
    suffix : str, optional
        The kind being written (``"json"``, ``"png"``, ...); default from ``path``'s suffix.
    inputs : iterable of paths
        The command's input files: the target must not be one of them.
    others : iterable of paths
        The command's other outputs: the target must not be one of them either.
    force : bool
        Replace a symbolic link, write into a device or FIFO, replace a file of another kind.

    Returns
    -------
    bool
        True when the target is a device or FIFO to be written in place (only with ``force``).

    Raises
    ------
    InputError
        One line naming the path and the reason.
    """
    path = os.fspath(path)
    if not path:
        raise InputError("the output path is empty")
    suffix = (suffix if suffix is not None else os.path.splitext(path)[1]).lstrip(".")
    folder = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(folder):
        raise InputError(f"{path}: folder {folder} does not exist")
    if not os.access(folder, os.W_OK | os.X_OK):
        raise InputError(f"{path}: folder {folder} is not writable")
    real = os.path.realpath(path)
    for other in others:
        if other is not None and os.path.realpath(other) == real:
            raise InputError(f"{path}: is also the command's output {other}; give each output its own path")
    for inp in inputs:  # by name first: an input that cannot be stat'ed is still never written
        if inp is not None and os.path.realpath(inp) == real:
            raise InputError(f"{path}: is the input file {inp}; write the output elsewhere (-o)")
    try:
        st = os.lstat(path)
    except FileNotFoundError:
        return False
    except OSError as exc:
        raise InputError(f"{path}: cannot be written ({exc.strerror})") from None
    for inp in inputs:
        try:
            if inp is not None and os.path.exists(inp) and os.path.samefile(path, inp):
                raise InputError(f"{path}: is the input file {inp}; write the output elsewhere (-o)")
        except OSError:
            continue
    if stat.S_ISDIR(st.st_mode):
        raise InputError(f"{path}: is a directory")
    if stat.S_ISLNK(st.st_mode):
        if not force:
            raise InputError(f"{path}: is a symbolic link (to {os.readlink(path)}); snakeplan does not write through "
                             "links (--force replaces the link itself)")
        return False
    if not stat.S_ISREG(st.st_mode):
        if not force:
            raise InputError(f"{path}: is not a regular file (a device, FIFO or socket); --force writes into it "
                             "in place")
        return True
    if st.st_size == 0:
        return False  # an empty file holds nothing to lose
    try:
        with open(path, "rb") as fh:
            head = fh.read(_SNIFF_BYTES)
    except OSError as exc:
        raise InputError(f"{path}: cannot be read to check what it holds ({exc.strerror})") from None
    kind = _kind_of(head)
    checked = suffix.lower() in ("json", "svg") or suffix.lower() in _MAGIC  # the kinds users name with -o
    if checked and not _same_kind(kind, suffix) and not force:
        what = "a snakeplan file" if kind == "json" else f"a {kind} picture" if kind != "other" else "not a snakeplan file"
        raise InputError(f"{path}: exists and is {what}; refusing to replace it with a {suffix or 'new'} file "
                         "(--force replaces it)")
    return False


@contextmanager
def atomic_path(path, suffix: str = "", *, force: bool = False, inputs=()):
    """Yield a temporary path in ``path``'s folder that replaces ``path`` when the block succeeds.

    When the block succeeds the temporary file gets ordinary permissions (0666 & ~umask) and
    replaces ``path`` in one rename; when it fails (or is interrupted) the temporary file is
    removed and ``path`` is untouched.

    The target is checked with :func:`check_output` first (the ``force`` and ``inputs``
    arguments are its). A device or FIFO (``force`` only) is written in place: its content
    is copied into it after the block, and it is never replaced by a rename; its temporary
    file is made in the system's temporary folder instead.

    Parameters
    ----------
    path : str or os.PathLike
        The file to be written.
    suffix : str
        Suffix of the temporary file, and the kind being written for :func:`check_output`
        (``".json"``, ``".png"``, ...; empty: from ``path``'s suffix).
    force : bool
        As for :func:`check_output`.
    inputs : iterable of paths
        The command's input files: the target must not be one of them.

    Yields
    ------
    str
        The temporary file's path, to be written by the block.

    Raises
    ------
    InputError
        The target may not be written (see :func:`check_output`).
    """
    path = os.fspath(path)
    in_place = check_output(path, suffix=suffix or None, inputs=inputs, force=force)
    # a device's folder (/dev) is no place for a temporary file
    folder = tempfile.gettempdir() if in_place else os.path.dirname(os.path.abspath(path))
    fd, tmp = tempfile.mkstemp(prefix=".tmp-snakeplan-", suffix=suffix, dir=folder)
    os.close(fd)
    try:
        yield tmp
        if in_place:
            with open(tmp, "rb") as src, open(path, "wb") as dst:
                dst.write(src.read())
            os.unlink(tmp)
            return
        umask = os.umask(0)
        os.umask(umask)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; a saved file should be like any other
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def cache_root():
    """Return the folder of snakeplan's caches: ``$SNAKEPLAN_CACHE`` or ``~/.cache/snakeplan``.

    An empty ``$SNAKEPLAN_CACHE`` counts as unset; the folder is not created here.

    Returns
    -------
    pathlib.Path
        The folder.
    """
    from pathlib import Path

    return Path(os.environ.get("SNAKEPLAN_CACHE") or os.path.join(os.path.expanduser("~"), ".cache", "snakeplan"))


def is_private(path) -> bool:
    """Return whether ``path`` is private: a file or folder of this user that nobody else can write.

    Private means a regular file or folder (not a link, device or pipe) owned by this user
    that nobody else can write: what a cache may load (loading a compiled library runs its
    code; a gait library another user could have written is not trusted either).

    Parameters
    ----------
    path : str or os.PathLike
        The file or folder; a link is not followed.

    Returns
    -------
    bool
        True when it is private.

    Raises
    ------
    OSError
        ``path`` does not exist.
    """
    st = os.lstat(path)
    kind = stat.S_ISDIR(st.st_mode) or stat.S_ISREG(st.st_mode)
    return kind and st.st_uid == os.getuid() and not st.st_mode & (stat.S_IWGRP | stat.S_IWOTH)


def json_text(data: dict, path="") -> str:
    """Return ``data`` as JSON text: floats with full precision, NaN and Inf refused.

    NaN and Inf are refused with an error that names ``path`` and the first key holding one.

    Parameters
    ----------
    data : dict
        The data to write.
    path : str or os.PathLike
        The file it is meant for, named in the error.

    Returns
    -------
    str
        The JSON text (indented by one space).

    Raises
    ------
    SnakeplanError
        A value is NaN or Inf.
    """
    import json

    from .errors import SnakeplanError

    try:
        return json.dumps(data, indent=1, allow_nan=False)
    except ValueError:
        where = _first_non_finite(data)
        raise SnakeplanError(f"refusing to write {path}: {where} is not a finite number (NaN or Inf)") from None


def write_text(path, text: str) -> None:
    """Write ``text`` to ``path`` and flush it to the disk (for a temporary file of :func:`atomic_path`).

    The file is written directly, not atomically: the caller's :func:`atomic_path` makes the
    write atomic.

    Parameters
    ----------
    path : str or os.PathLike
        The file to write.
    text : str
        Its content.
    """
    with open(path, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())


def write_json(path, data: dict, *, force: bool = False, inputs=()) -> None:
    """Write ``data`` as JSON atomically (see :func:`atomic_path` and :func:`json_text`).

    The text is made before the target is touched, so a NaN or Inf leaves the file as it was.

    Parameters
    ----------
    path : str or os.PathLike
        The JSON file to write.
    data : dict
        The data.
    force : bool
        As for :func:`check_output`.
    inputs : iterable of paths
        The command's input files: the target must not be one of them.

    Raises
    ------
    InputError
        The target may not be written (see :func:`check_output`).
    SnakeplanError
        A value is NaN or Inf (see :func:`json_text`).
    """
    text = json_text(data, path)
    with atomic_path(path, ".json", force=force, inputs=inputs) as tmp:
        write_text(tmp, text)


def _first_non_finite(data, prefix: str = "") -> str:
    """Return the dotted key of the first NaN or Inf in nested data (iteratively: no recursion limit)."""
    import math

    stack = [(prefix, data)]
    while stack:
        key, v = stack.pop()
        if isinstance(v, float) and not math.isfinite(v):
            return key or "a value"
        if isinstance(v, dict):
            stack.extend((f"{key}.{k}" if key else str(k), x) for k, x in reversed(list(v.items())))
        elif isinstance(v, (list, tuple)):
            stack.extend((f"{key}[{i}]", x) for i, x in reversed(list(enumerate(v))))
    return "a value"


# -- reading untrusted JSON files -------------------------------------------------------
def load_json(path, schema: str) -> dict:
    """Read an untrusted JSON file of the given schema (e.g. a solution file's).

    The file is untrusted: anything but a readable regular file of at most
    ``bounds.MAX_FILE_BYTES`` bytes of UTF-8 JSON, nested at most ``bounds.MAX_JSON_DEPTH``
    deep, holding at most ``bounds.MAX_JSON_CONTAINERS`` tables and lists (counted as
    ``{`` and ``[`` in the text before it is parsed: an empty one costs some 50 bytes parsed),
    with no key twice in one table and no NaN or Infinity, whose top-level ``schema``
    is ``schema``, is an :class:`InputError` of one line naming the file. A FIFO or a device
    is refused from its ``stat`` and never opened (reading a FIFO would block).

    Parameters
    ----------
    path : str or os.PathLike
        The file.
    schema : str
        The top-level ``schema`` the file must name (e.g. :data:`snakeplan.solution.SCHEMA`).

    Returns
    -------
    dict
        The parsed document (its values are checked by the reader: :mod:`snakeplan.structure`).

    Raises
    ------
    InputError
        One line naming the file: it cannot be read, or breaks one of the rules above.
    """
    return parse_json(_read_text(path), path, schema)


def parse_json(text: str, source, schema: str) -> dict:
    """Return the JSON document ``text``, checked as :func:`load_json` checks a file's text.

    Its size, its count of tables and lists, its depth, no key twice, no NaN or Infinity,
    and its ``schema``.

    Parameters
    ----------
    text : str
        The JSON text.
    source : str or os.PathLike
        Where the text is from, named in errors.
    schema : str
        The top-level ``schema`` the document must name.

    Returns
    -------
    dict
        The parsed document.

    Raises
    ------
    InputError
        One line naming ``source``: the text breaks one of the rules above.
    """
    from . import bounds  # (read at the call: tests lower the bound)

    size = len(text.encode("utf-8", "surrogatepass"))
    if size > MAX_FILE_BYTES:
        raise input_error(source, None, f"is {size} bytes; snakeplan reads at most {MAX_FILE_BYTES}")
    containers = text.count("{") + text.count("[")  # an over-count (brackets in strings): never less
    if containers > bounds.MAX_JSON_CONTAINERS:
        raise input_error(source, None, f"holds {containers} tables and lists ('{{' and '['); a snakeplan file "
                                      f"holds at most {bounds.MAX_JSON_CONTAINERS}")
    try:
        data = json.loads(text, parse_constant=_refuse_constant, object_pairs_hook=_unique_keys)
    except RecursionError:  # the C scanner recurses once per level: a deep file ends here
        raise input_error(source, None, f"nested deeper than {MAX_JSON_DEPTH} levels") from None
    except (json.JSONDecodeError, ValueError) as exc:
        raise input_error(source, None, f"not valid JSON ({exc})") from None
    if _depth(data) > MAX_JSON_DEPTH:
        raise input_error(source, None, f"nested deeper than {MAX_JSON_DEPTH} levels")
    found = data.get("schema") if isinstance(data, dict) else None
    if found != schema:
        raise input_error(source, None, f"schema {found!r} is not {schema!r}")
    return data


def _read_text(path) -> str:
    """Return the text of a regular file of at most MAX_FILE_BYTES bytes, decoded as UTF-8."""
    try:
        st = os.stat(path)
    except FileNotFoundError:
        raise input_error(path, None, "no such file") from None
    except OSError as exc:
        raise input_error(path, None, f"cannot read ({exc.strerror or exc})") from None
    if stat.S_ISDIR(st.st_mode):
        raise input_error(path, None, "is a directory, not a file")
    if not stat.S_ISREG(st.st_mode):
        raise input_error(path, None, "not a regular file (a FIFO, socket or device)")
    if st.st_size > MAX_FILE_BYTES:
        raise input_error(path, None, f"is {st.st_size} bytes; snakeplan reads at most {MAX_FILE_BYTES}")
    try:
        # O_NONBLOCK: should the path be swapped for a FIFO after the stat, open does not wait
        # for a writer; fstat of the open descriptor then says what was opened
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0))
    except OSError as exc:
        raise input_error(path, None, f"cannot read ({exc.strerror or exc})") from None
    with os.fdopen(fd, "rb") as fh:
        if not stat.S_ISREG(os.fstat(fh.fileno()).st_mode):
            raise input_error(path, None, "not a regular file (a FIFO, socket or device)")
        raw = fh.read(MAX_FILE_BYTES + 1)  # the file may have grown since the stat
    if len(raw) > MAX_FILE_BYTES:
        raise input_error(path, None, f"is more than {MAX_FILE_BYTES} bytes; snakeplan reads at most that")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise input_error(path, None, f"not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start})") from None


def _refuse_constant(name):
    raise ValueError(f"{name} is not allowed")


def _unique_keys(pairs) -> dict:
    """Return a JSON object as a dict, refusing a key twice in one object.

    Readers disagree on which value counts, so a certificate must not have two.
    """
    out = dict(pairs)
    if len(out) != len(pairs):
        seen = set()
        dup = next(k for k, _ in pairs if k in seen or seen.add(k))
        raise ValueError(f"key {dup!r} appears twice in one table")
    return out


def _depth(data) -> int:
    """Return the nesting depth of parsed JSON (a scalar is 0, ``[]`` is 1), without recursion."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        node, level = stack.pop()
        if isinstance(node, (dict, list)):
            deepest = max(deepest, level)
            if deepest > MAX_JSON_DEPTH:
                return deepest
            stack.extend((v, level + 1) for v in (node.values() if isinstance(node, dict) else node)
                         if isinstance(v, (dict, list)))
    return deepest
