"""Package hygiene: public names resolve, version in one place, no output at import."""

from __future__ import annotations

import importlib
import subprocess
import sys

import athlete_opt as ao


def test_all_names_resolve():
    assert ao.__all__ == sorted(ao.__all__)
    for name in ao.__all__:
        assert getattr(ao, name) is not None, name


def test_subpackage_all_names_resolve():
    for mod in (
        "athlete_opt.errors",
        "athlete_opt.geometry",
        "athlete_opt.commands",
        "athlete_opt.terrain",
        "athlete_opt.robot",
        "athlete_opt.stance",
        "athlete_opt.status",
        "athlete_opt.viz",
    ):
        m = importlib.import_module(mod)
        assert list(m.__all__) == sorted(m.__all__), mod
        for name in m.__all__:
            assert hasattr(m, name), f"{mod}.{name}"


def test_version_single_source():
    from athlete_opt._version import __version__

    assert ao.__version__ == __version__
    from importlib.metadata import version

    assert version("athlete-opt") == __version__


def test_import_is_silent_and_lazy():
    code = "import sys, athlete_opt; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    assert out.stderr == ""


def test_unknown_attribute_raises():
    import pytest

    with pytest.raises(AttributeError):
        ao.no_such_thing  # noqa: B018


def test_errors_hierarchy():
    e = ao.errors
    assert issubclass(e.InvalidInput, e.AthleteOptError) and issubclass(e.InvalidInput, ValueError)
    assert issubclass(e.UnknownName, e.InvalidInput)
    assert issubclass(e.OffMap, e.InvalidInput)
    assert issubclass(e.Unreachable, e.SolveError)
    err = e.UnknownName("leg", 9, ["0", "1"])
    assert "valid legs: 0, 1" in str(err)
    assert ao.Status.OK.success and not ao.Status.INFEASIBLE.success
