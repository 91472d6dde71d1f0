"""The compiled-code cache (athlete_opt.trajectory.compiled), with the system C compiler.

A compiled CasADi function must give what CasADi's virtual machine gives on the same inputs
(values written out by hand here: the function is a small polynomial); a compiled C library
must compute what its C source says; the cache must be reused, keyed and placed as the module
docstring says, and every way of not compiling must return None and say why.
"""

from __future__ import annotations

import math
import shutil

import casadi as ca
import numpy as np
import pytest

from athlete_opt.trajectory import compiled

needs_cc = pytest.mark.skipif(shutil.which("cc") is None, reason="no C compiler 'cc' on the PATH")


@pytest.fixture
def cache(tmp_path, monkeypatch):
    d = tmp_path / "cache"
    monkeypatch.setenv("ATHLETE_OPT_CACHE", str(d))
    monkeypatch.delenv("ATHLETE_OPT_COMPILE", raising=False)
    monkeypatch.delenv("CC", raising=False)
    return d


def _poly() -> ca.Function:
    x = ca.SX.sym("x", 2)
    y = ca.vertcat(x[0] ** 2 * x[1] + 3.0 * x[1], ca.sin(x[0]) - x[1] ** 3)
    return ca.Function("poly", [x], [y, ca.jacobian(y, x)], ["x"], ["y", "jac"])


def test_the_cache_directory_follows_the_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("ATHLETE_OPT_CACHE", str(tmp_path / "here"))
    assert compiled.cache_dir() == tmp_path / "here"
    monkeypatch.delenv("ATHLETE_OPT_CACHE")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compiled.cache_dir() == tmp_path / "xdg" / "athlete_opt"


@pytest.mark.parametrize("value", ["0", "off", "FALSE", " no "])
def test_compiling_can_be_turned_off(cache, monkeypatch, value):
    monkeypatch.setenv("ATHLETE_OPT_COMPILE", value)
    assert not compiled.compiling_enabled()
    assert compiled.compiled_functions([_poly()]) is None
    assert "turned off" in compiled.LAST_ERROR
    assert not cache.exists()  # nothing was written


def test_without_a_compiler_nothing_compiles_and_the_error_says_which(cache, monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    assert compiled.compiled_functions([_poly()]) is None
    assert "no-such-compiler-xyz" in compiled.LAST_ERROR
    assert compiled.compiled_library("int f(void) { return 1; }", "f") is None


@needs_cc
def test_a_compiled_function_gives_the_virtual_machines_values(cache):
    f = _poly()
    out = compiled.compiled_functions([f])
    assert out is not None, compiled.LAST_ERROR
    assert compiled.LAST_ERROR == ""
    (g,) = out
    assert g.name_in() == ["x"] and g.name_out() == ["y", "jac"]
    for x0, x1 in [(0.5, -2.0), (1.3, 0.7), (-3.0, 0.0)]:
        y, jac = g(np.array([x0, x1]))
        want = [x0**2 * x1 + 3.0 * x1, math.sin(x0) - x1**3]
        want_jac = [[2.0 * x0 * x1, x0**2 + 3.0], [math.cos(x0), -3.0 * x1**2]]
        assert np.allclose(np.array(y).ravel(), want, rtol=1e-14, atol=1e-14)
        assert np.allclose(np.array(jac), want_jac, rtol=1e-14, atol=1e-14)
    libs = sorted(cache.glob("casadi-*.so"))
    assert len(libs) == 1
    # the same functions load the same file again; another function gets another file
    stamp = libs[0].stat().st_mtime_ns
    assert compiled.compiled_functions([_poly()]) is not None
    assert libs[0].stat().st_mtime_ns == stamp
    x = ca.SX.sym("x")
    other = ca.Function("poly", [x], [2.0 * x])
    (h,) = compiled.compiled_functions([other])
    assert float(h(4.0)) == 8.0
    assert len(list(cache.glob("casadi-*.so"))) == 2


@needs_cc
def test_a_compiled_library_runs_its_c_source(cache):
    import ctypes

    src = "double hyp(double a, double b) { return a * a + b * b; }\n"
    lib = compiled.compiled_library(src, "hyp")
    assert lib is not None, compiled.LAST_ERROR
    lib.hyp.restype = ctypes.c_double
    lib.hyp.argtypes = [ctypes.c_double, ctypes.c_double]
    assert lib.hyp(3.0, 4.0) == 25.0
    assert [p.name.startswith("hyp-") for p in cache.glob("*.so")] == [True]
    # source that does not compile: None, and the compiler's complaint
    assert compiled.compiled_library("this is not C", "broken") is None
    assert "failed" in compiled.LAST_ERROR
    assert not list(cache.glob("broken-*.so"))
