"""The foothold notebook runs headless, end to end (executed, not just parsed)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NOTEBOOK = ROOT / "examples" / "notebooks" / "foothold_and_shift.ipynb"

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")


def _ensure_kernel() -> str:
    """Name of a kernel spec that runs this interpreter (installed into sys.prefix if absent)."""
    from jupyter_client.kernelspec import KernelSpecManager, NoSuchKernel

    try:
        spec = KernelSpecManager().get_kernel_spec("python3")
        if spec.argv and spec.argv[0] in ("python", "python3", sys.executable):
            return "python3"
    except NoSuchKernel:
        pass
    subprocess.run(
        [sys.executable, "-m", "ipykernel", "install", "--prefix", sys.prefix, "--name", "python3"],
        check=True,
        capture_output=True,
    )
    return "python3"


def test_notebook_executes(monkeypatch):
    monkeypatch.setenv("MPLBACKEND", "Agg")
    # the kernel imports athlete_opt from this checkout whatever the install looks like
    path = os.environ.get("PYTHONPATH", "")
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(p for p in (str(ROOT), path) if p))
    nb = nbformat.read(NOTEBOOK, as_version=4)
    client = nbclient.NotebookClient(
        nb,
        timeout=300,
        kernel_name=_ensure_kernel(),
        resources={"metadata": {"path": str(ROOT)}},
    )
    client.execute()
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.get("outputs", [])]
    text = "".join(o.get("text", "") for o in outputs if o.get("output_type") == "stream")
    assert not [o for o in outputs if o.get("output_type") == "error"]
    assert "foothold leg 0: OK" in text
    assert "shift for leg 0: OK" in text
    # every candidate foothold the notebook prints lies on the terrain
    on = [ln for ln in text.splitlines() if "on terrain:" in ln]
    assert on and all("on terrain: True" in ln for ln in on)
    # the solver table splits each call into build, QP and verification for all four calls
    table = text.split("median [ms]", 1)[1].splitlines()[1:5]
    assert [ln.split()[0] for ln in table] == [
        "solve_foothold",
        "FootholdSolver",
        "solve_shift",
        "ShiftSolver",
    ]
    for ln in table:
        total, build, qp, verify = (float(v) for v in ln.split()[1:])
        assert build + qp + verify <= total * 1.05 + 0.5  # the parts fit in the call
    assert "shift QP: cold" in text
    pytest.importorskip("viser")
    assert "viewer at http://127.0.0.1:" in text
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 4  # forces, Fig. 8 (twice), shift
