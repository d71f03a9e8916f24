"""Execute the notebooks end to end (nbclient) and check what they printed."""
import os
import re
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
NB = ROOT / "notebooks" / "quickstart.ipynb"


def _execute(monkeypatch, path, timeout):
    """(executed notebook, its printed stream text)."""
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    # the kernel inherits the environment: make the checkout importable without an install
    monkeypatch.setenv("PYTHONPATH", str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(nb, timeout=timeout, kernel_name="python3",
                                     resources={"metadata": {"path": str(ROOT / "notebooks")}})
    client.execute()
    text = "\n".join(o.get("text", "") for c in nb.cells if c.cell_type == "code"
                      for o in c.get("outputs", []) if o.get("output_type") == "stream")
    return nb, text


def test_quickstart_notebook_executes(monkeypatch):
    nb, text = _execute(monkeypatch, NB, 600)
    assert "particles" in text and "steps" in text
    # the surge-front table: simulated fronts within 15 % of Martin & Moyce (a = 2.25 in)
    rows = re.findall(r"^\s*([\d.]+)\s+([\d.]+)\s+([\d.]+)\s*$", text, re.M)
    assert len(rows) >= 2
    for _, ze, zs in rows:
        assert abs(float(zs) / float(ze) - 1) < 0.15
    # the gradient agrees with its finite difference
    m = re.search(r"dE/dalpha = (\S+) \(finite difference (\S+)\)", text)
    assert m is not None
    g, fd = float(m.group(1).rstrip(",")), float(m.group(2).rstrip(")"))
    assert g == pytest.approx(fd, rel=1e-4)
    # figures were produced
    imgs = [o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(imgs) == 2


@pytest.mark.slow
def test_dam_reservoir_notebook_executes(monkeypatch):
    """notebooks/dam_reservoir.ipynb (the coupled case at small size) runs end to end; the
    initial face load is the hydrostatic ρ g H²/2 and the force balance is printed."""
    nb, text = _execute(monkeypatch, ROOT / "notebooks" / "dam_reservoir.ipynb", 900)
    m = re.search(r"base shear at t = 0: (\S+) kN/m \(hydrostatic rho g H\^2/2 = (\S+)\)", text)
    assert m is not None and float(m.group(1)) == pytest.approx(float(m.group(2)), rel=0.01)
    m = re.search(r"interface force mismatch max (\S+)", text)
    assert m is not None and float(m.group(1)) < 0.05
    imgs = [o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(imgs) == 2


@pytest.mark.slow
def test_calibration_notebook_executes(monkeypatch):
    """notebooks/calibration.ipynb fits c0 and α of a small dam break to a noisy record made
    at c0 = 15 m/s, α = 0.1 (data from run_scene, not from the calibration's own rollout):
    both recovered within 5 % and within 3 of their reported standard errors."""
    nb, text = _execute(monkeypatch, ROOT / "notebooks" / "calibration.ipynb", 900)
    for name, truth in (("c0", 15.0), ("alpha", 0.1)):
        m = re.search(rf"^{name}: fit (\S+) ± (\S+) \(truth", text, re.M)
        assert m is not None, text
        val, se = float(m.group(1)), float(m.group(2))
        assert abs(val / truth - 1) < 0.05 and abs(val - truth) <= 3 * se
    imgs = [o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(imgs) == 2


@pytest.mark.slow
def test_scenario_sweep_notebook_executes(monkeypatch):
    """notebooks/scenario_sweep.ipynb: one batched coupled sweep of a_h (dam_reservoir at
    dx = 0.5 m; ~140 s on the 2-core machine, hence slow). Every member runs, one compile;
    the dynamic base pressure at 0.17 s is within 10 % of the exact acoustic closed-tank
    reference for every a_h (measured +4.8 … +5.8 %) and linear in a_h (the deviation's
    spread over a_h measured 0.009); the DIN 19700 table has a row per member."""
    nb, text = _execute(monkeypatch, ROOT / "notebooks" / "scenario_sweep.ipynb", 900)
    assert re.search(r"mode batched, 5 members, 1 compile\(s\)", text), text
    rows = re.findall(r"^\s*([\d.]+)\s+ok\s+(ok|FAIL)\s+([\d.]+)\s+([\d.]+)\s+([\d.]+)\s*$",
                      text, re.M)
    assert [float(r[0]) for r in rows] == [0.0, 0.5, 1.0, 2.0, 4.0], text
    dev = re.findall(r"^\s*([\d.]+)\s+(\S+)\s+(\S+)\s+([+-]\S+)\s+(\S+)\s+(\S+)\s+([+-]\S+)"
                     r"\s+(\S+)\s*$", text, re.M)
    assert len(dev) == 4, text
    for a, pd, pc, d, *_ in dev:
        assert float(pd) / float(pc) - 1 == pytest.approx(float(d), abs=1e-3)
        assert abs(float(d)) < 0.10
    m = re.search(r"max \|dev\| (\S+), spread over a_h (\S+) ", text)
    assert m is not None and float(m.group(2)) < 0.03
    imgs = [o for c in nb.cells for o in c.get("outputs", []) if "image/png" in o.get("data", {})]
    assert len(imgs) == 1
