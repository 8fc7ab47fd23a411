"""Compiled point functions: same numbers as CasADi's virtual machine, cached on disk, and a
clean fallback when compiling is off or impossible."""

import casadi as ca
import numpy as np
import pytest

from snakeplan.ocp import compiled

#: Compiled C and the virtual machine run the same operations in the same order.
SAME_TOL = 1e-14


def _functions(scale):
    p = ca.SX.sym("p", 3)
    nu = ca.SX.sym("nu", 2)
    phi = ca.vertcat(ca.sin(p[0]) * p[1] ** 2 / (1 + p[2] ** 2), scale * ca.exp(-p[0] * p[2]))
    H = ca.hessian(ca.dot(nu, phi), p)[0]
    return [ca.Function("point_hessian", [p, nu], [ca.vertcat(*H.nonzeros())]),
            ca.Function("point_jacobian", [p], [ca.vertcat(*ca.jacobian(phi, p).nonzeros())])]


@pytest.fixture
def cache(tmp_path, monkeypatch):
    monkeypatch.setenv("SNAKEPLAN_CACHE", str(tmp_path))
    monkeypatch.setenv("SNAKEPLAN_JIT", "1")
    return tmp_path / "jit"


def test_compiled_functions_give_the_virtual_machines_numbers(cache, rng):
    if not compiled.enabled():
        pytest.skip("no C compiler on this machine")
    fns = _functions(1.7)
    out = compiled.compile_functions(fns)
    assert [f.name() for f in out] == ["point_hessian", "point_jacobian"]
    assert all(f.class_name() == "External" for f in out)
    for _ in range(5):
        p, nu = rng.standard_normal(3), rng.standard_normal(2)
        for f, g, args in ((fns[0], out[0], (p, nu)), (fns[1], out[1], (p,))):
            a, b = np.array(f(*args)).ravel(), np.array(g(*args)).ravel()
            np.testing.assert_allclose(b, a, rtol=SAME_TOL, atol=SAME_TOL)
    # and mapped over many points, as the Hessian assembly uses them
    P, NU = rng.standard_normal((3, 40)), rng.standard_normal((2, 40))
    np.testing.assert_allclose(np.array(out[0].map(40)(P, NU)), np.array(fns[0].map(40)(P, NU)), rtol=SAME_TOL,
                               atol=SAME_TOL)


def test_a_library_is_built_once_and_reused(cache):
    if not compiled.enabled():
        pytest.skip("no C compiler on this machine")
    compiled.compile_functions(_functions(2.3))
    libs = sorted(cache.glob("*.so"))
    assert len(libs) == 1
    stamp = libs[0].stat().st_mtime_ns
    compiled._LOADED.clear()  # as in a new process
    compiled.compile_functions(_functions(2.3))
    assert sorted(cache.glob("*.so")) == libs and libs[0].stat().st_mtime_ns == stamp
    compiled.compile_functions(_functions(2.4))  # a different function is a different library
    assert len(list(cache.glob("*.so"))) == 2
    assert not [p for p in cache.iterdir() if p.is_dir()]  # no build folders left behind


def test_switched_off_returns_the_functions_themselves(cache, monkeypatch):
    monkeypatch.setenv("SNAKEPLAN_JIT", "0")
    fns = _functions(1.0)
    assert compiled.compile_functions(fns) == fns
    assert not cache.exists()


def test_a_broken_compiler_warns_once_and_falls_back(cache, monkeypatch, rng):
    monkeypatch.setenv("CC", "false")  # exists, always fails
    monkeypatch.setattr(compiled, "_WARNED", False)
    fns = _functions(3.1)
    with pytest.warns(RuntimeWarning, match="compiling derivative functions failed"):
        out = compiled.compile_functions(fns)
    assert out == fns
    p = rng.standard_normal(3)
    np.testing.assert_array_equal(np.array(out[1](p)), np.array(fns[1](p)))
    assert not list(cache.glob("*.so"))


@pytest.mark.parametrize("damage", ["truncated", "replaced", "checksum missing", "group-writable"])
def test_a_damaged_or_foreign_cache_entry_is_rebuilt_not_loaded(cache, rng, damage):
    import os

    if not compiled.enabled():
        pytest.skip("no C compiler on this machine")
    fns = _functions(4.2)
    compiled._LOADED.clear()  # each case builds into its own cache folder
    compiled.compile_functions(fns)
    lib = next(cache.glob("*.so"))
    good = lib.read_bytes()

    def put(data):  # a new file in its place (this process has the library mapped: never write into it)
        tmp = lib.with_name("damaged")
        tmp.write_bytes(data)
        os.chmod(tmp, 0o700)
        os.replace(tmp, lib)

    if damage == "truncated":
        put(good[: len(good) // 3])
    elif damage == "replaced":
        put(good[:-1] + bytes([good[-1] ^ 1]))  # one bit: still a file, not the one built
    elif damage == "checksum missing":
        lib.with_suffix(".sha256").unlink()
    else:
        os.chmod(lib, 0o775)
    compiled._LOADED.clear()  # as in a new process
    out = compiled.compile_functions(fns)
    assert lib.read_bytes() == good  # rebuilt (the build is deterministic), never loaded as it was
    assert (lib.stat().st_mode & 0o077) == 0 and (cache.stat().st_mode & 0o077) == 0
    p = rng.standard_normal(3)
    np.testing.assert_allclose(np.array(out[1](p)), np.array(fns[1](p)), rtol=SAME_TOL, atol=SAME_TOL)
