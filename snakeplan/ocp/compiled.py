"""Small CasADi functions compiled to machine code, cached on disk.

The NLP's second derivatives are assembled from one *point* function evaluated at every
collocation point (see :func:`snakeplan.ocp.derivatives.derivative_functions`). In CasADi's virtual
machine that function costs most of an IPOPT iteration (8.6 ms of ~20 ms for the named
kinematic problem at N = 60); compiled with the C compiler it costs 0.7 ms. Only these few
small functions are compiled (about 1.5 s with ``-O1``, once per machine: the shared library
is kept under the cache folder, keyed by the SHA-256 of its C source, the compiler, the flags
and the CasADi version), never the whole NLP, whose generated code takes minutes to compile.

A cached library is loaded only if it is trusted: the folder, the library and its checksum
file belong to this user and nobody else can write them, and the library's bytes have the
SHA-256 recorded when it was built. Anything else (truncated, replaced, foreign) is rebuilt.

Set ``SNAKEPLAN_JIT=0`` to keep everything in the virtual machine; without a C compiler the
functions are used as they are, with one warning. ``SNAKEPLAN_CACHE`` moves the cache folder
(default ``~/.cache/snakeplan``).
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from contextlib import contextmanager
from pathlib import Path

import casadi as ca

from ..files import cache_root, is_private

#: Compiler flags: -O1 gives nearly all of -O2's speed (0.74 vs 0.73 ms) at 3/4 of its compile time.
CFLAGS = ("-O1", "-fPIC", "-shared")
#: Flags of large functions (the joint torques' point Hessian, 34 000 instructions for the
#: variable inertia snakeboard): -O1 takes 39 s to compile it, -O0 3.5 s, and the -O0 code is
#: still about 17 times faster than CasADi's virtual machine on it.
LARGE_CFLAGS = ("-O0", "-fPIC", "-shared")

_LOADED: dict[str, dict[str, ca.Function]] = {}
_OVERRIDE: list[bool] = []
_WARNED = False


def enabled() -> bool:
    """Return whether point functions are compiled.

    Inside :func:`jit` as it says, else unless ``SNAKEPLAN_JIT`` is 0 (or ``false``, ``no``,
    ``off``); never without a C compiler.

    Returns
    -------
    bool
        True when NLPs built under the current setting compile their point functions to machine code.
    """
    wanted = _OVERRIDE[-1] if _OVERRIDE else os.environ.get("SNAKEPLAN_JIT", "1") not in ("0", "false", "no", "off")
    return wanted and _compiler() is not None


@contextmanager
def jit(flag: bool):
    """Compile (True) or not (False) the point functions of NLPs built inside the block.

    The block's choice holds whatever ``SNAKEPLAN_JIT`` says. Sweeps turn compiling off: each
    parameter value is a new NLP structure, and its ~1.4 s compile costs more than a warm
    start's iterations save.

    Parameters
    ----------
    flag : bool
        Compile (True) or keep the point functions in CasADi's virtual machine (False).
        Without a C compiler nothing is compiled either way.

    Yields
    ------
    None
        Blocks nest: the innermost one decides, and leaving it restores the choice outside.
    """
    _OVERRIDE.append(bool(flag))
    try:
        yield
    finally:
        _OVERRIDE.pop()


def cache_dir() -> Path:
    """Return the folder of compiled libraries.

    It follows ``SNAKEPLAN_CACHE`` (:func:`snakeplan.files.cache_root`); the libraries are built
    into it by :func:`compile_functions`, which makes it private to this user.

    Returns
    -------
    pathlib.Path
        ``$SNAKEPLAN_CACHE/jit`` or ``~/.cache/snakeplan/jit`` (it may not exist yet).
    """
    return cache_root() / "jit"


def _compiler() -> str | None:
    return os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")


def compile_functions(functions: list[ca.Function], cflags: tuple = CFLAGS) -> list[ca.Function]:
    """Return the same functions, evaluated by compiled code (same names, inputs and outputs).

    All of them go into one shared library, built once per machine under :func:`cache_dir`
    and keyed by the SHA-256 of its C source, the compiler, :data:`CFLAGS` and the CasADi
    version; a cached library is loaded only if it is trusted, and rebuilt otherwise (see the
    module docstring).

    Parameters
    ----------
    functions : list of casadi.Function
        SX or MX functions with distinct names.
    cflags : tuple of str
        The compiler's flags (:data:`CFLAGS`; :data:`LARGE_CFLAGS` for large functions);
        part of the cache key.

    Returns
    -------
    list of casadi.Function
        ``casadi.external`` functions loaded from one shared library, or the inputs
        themselves when compiling is disabled or fails (a warning says why, once).
    """
    global _WARNED
    if not functions or not enabled():
        return list(functions)
    gen = ca.CodeGenerator("snakeplan_points.c", {"with_header": False})
    for f in functions:
        gen.add(f)
    source = gen.dump()
    cc = _compiler()
    key = hashlib.sha256("\0".join([source, cc, *cflags, ca.__version__]).encode()).hexdigest()[:24]
    try:
        lib = cache_dir() / f"points-{key}.so"
        if key not in _LOADED:
            if not _trusted(lib):
                _build(source, lib, cc, cflags)
            try:
                _LOADED[key] = {f.name(): ca.external(f.name(), str(lib)) for f in functions}
            except RuntimeError:  # a library that does not load (or lacks a function): rebuilt once
                _build(source, lib, cc, cflags)
                _LOADED[key] = {f.name(): ca.external(f.name(), str(lib)) for f in functions}
        return [_LOADED[key][f.name()] for f in functions]
    except (OSError, RuntimeError, subprocess.CalledProcessError) as exc:
        if not _WARNED:
            warnings.warn(f"snakeplan: compiling derivative functions failed ({exc}); using CasADi's "
                          "virtual machine (slower; set SNAKEPLAN_JIT=0 to silence)", RuntimeWarning, stacklevel=2)
            _WARNED = True
        return list(functions)


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _trusted(lib: Path) -> bool:
    """Return whether a cached library may be loaded.

    It, its checksum file and its folder are private (:func:`snakeplan.files.is_private`), and
    its bytes have the SHA-256 recorded when it was built. A truncated, replaced or foreign
    entry is not trusted, and is rebuilt.
    """
    sums = lib.with_suffix(".sha256")
    try:
        return (is_private(lib.parent) and is_private(lib) and is_private(sums)
                and sums.read_text().strip() == _digest(lib))
    except OSError:
        return False


def _build(source: str, lib: Path, cc: str, cflags: tuple = CFLAGS) -> None:
    """Compile into a temporary file beside ``lib`` and move it into place with its SHA-256.

    The move is atomic, so concurrent processes never load a half-written library. The folder
    is made private to this user.
    """
    lib.parent.mkdir(parents=True, exist_ok=True, mode=0o700)
    if not is_private(lib.parent):
        raise OSError(f"the cache folder {lib.parent} is writable by other users; not using it")
    with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
        src = Path(tmp) / "points.c"
        src.write_text(source)
        out = Path(tmp) / lib.name
        subprocess.run([cc, *cflags, str(src), "-o", str(out), "-lm"], check=True,
                       stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        os.chmod(out, 0o700)
        sums = Path(tmp) / lib.with_suffix(".sha256").name
        sums.write_text(_digest(out) + "\n")
        os.chmod(sums, 0o600)
        os.replace(out, lib)  # the library first: a checksum never names a library not yet in place
        os.replace(sums, lib.with_suffix(".sha256"))
