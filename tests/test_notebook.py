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
    images = [o for o in outputs if "image/png" in o.get("data", {})]
    assert len(images) >= 4  # forces, Fig. 8 (twice), shift
