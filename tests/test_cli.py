"""The mfjax command line: run (subprocess, default scene at a tiny resolution), bad input,
validate (--list, --json, exit codes)."""
import json
import os
import subprocess
import sys
from pathlib import Path

import h5py
import pytest

from mfjax import cli

ROOT = Path(__file__).resolve().parents[1]


def _run(args, tmp_path, timeout=300):
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""),
               MFJAX_CACHE_DIR=str(tmp_path / "xla"))
    return subprocess.run([sys.executable, "-m", "mfjax.cli", *args], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=timeout)


def test_run_dam_break_scene_tiny(tmp_path):
    # a shipped scene by name, made tiny by overrides (the no-argument default is the coupled
    # dam_reservoir: tests/test_coupled.py::test_scene_kind_and_default and its runner test)
    r = _run(["run", "dam_break", "--out", "out", "--set", "resolution.dx=0.025", "--set", "time.t_end=0.01",
              "--set", "output.interval=0.005"], tmp_path)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out"
    for f in ("results.h5", "results.xdmf", "metrics.json", "pressure.png", "probes.png"):
        assert (out / f).is_file(), f
        assert str(out / f) in r.stdout or f"out/{f}" in r.stdout
    assert "steps/s" in r.stderr and "ETA" in r.stderr and "t = 0.01/0.01 s" in r.stderr
    m = json.loads((out / "metrics.json").read_text())
    assert m["scene"] == "dam_break" and m["status"] == "ok" and m["n_frames"] == 3
    assert m["n_fluid"] == 10 * 20 and m["n_steps"] > 0
    with h5py.File(out / "results.h5") as f:
        assert 'name = "dam_break"' in f.attrs["scene"] and "dx = 0.025" in f.attrs["scene"]
        assert f["frames/time"].shape == (3,) and f["frames/000002/x"].shape == (m["n_particles"], 2)
        assert set(f["probes"].keys()) == {"time", "H_back_wall", "p_back_wall", "surge_front"}
        # the front has not moved backwards; the back-wall column is below its initial height
        assert f["probes/surge_front"][-1] >= f["probes/surge_front"][0]
        assert 0.4 < f["probes/H_back_wall"][0] <= 0.52
        # initial pressure at the foot of the back wall is hydrostatic (seed 4.46)
        assert f["probes/p_back_wall"][0] == pytest.approx(1000 * 9.81 * (0.5 - 0.02), rel=0.1)


@pytest.mark.parametrize("args, needle", [
    (["run", "dam_break", "--set", "physics.viscosity.alpha=-1"], "physics.viscosity.alpha"),
    (["run", "dam_break", "--set", "physics.viscosity.alfa=0.1"], "physics.viscosity.alfa"),
    (["run", "no_such_scene"], "shipped scene name"),
    (["run", "dam_break", "--set", "resolution.dx"], "KEY=VALUE"),
])
def test_bad_input_clear_error(args, needle, capsys):
    assert cli.main(args) == 2
    err = capsys.readouterr().err
    assert needle in err and err.startswith("mfjax: error:") and len(err.splitlines()) == 1


def test_bad_input_subprocess_no_traceback(tmp_path):
    (tmp_path / "bad.toml").write_text("[scene]\nname = \"x\"\n[resolution]\ndx = 0.1\n[time\n")
    r = _run(["run", "bad.toml"], tmp_path, timeout=120)
    assert r.returncode == 2 and "valid TOML" in r.stderr
    assert r.stderr.startswith("mfjax: error:") and "Traceback" not in r.stderr


def test_validate_list_and_unknown(capsys):
    from mfjax.validation import list_cases

    assert cli.main(["validate", "--list"]) == 0
    assert capsys.readouterr().out.split() == list_cases()
    assert cli.main(["validate", "no_such_case"]) == 2
    err = capsys.readouterr().err
    assert "no_such_case" in err and "hydrostatic" in err
    assert cli.main(["validate"]) == 2


@pytest.mark.parametrize("value, passed", [(0.01, True), (0.5, False)])
def test_validate_json_one_line_and_exit_code(monkeypatch, capsys, value, passed):
    import mfjax.validation as V

    def fake_run_case(name, quick=False):
        print("chatter from the case")  # must not reach stdout in --json mode
        return V.CaseResult(case=name, reference="analytic", metrics={"err": value},
                            thresholds={"err": 0.05}, n_particles=12, wall_s=0.5)

    monkeypatch.setattr(V, "run_case", fake_run_case)
    monkeypatch.setattr(V, "list_cases", lambda: ["toy"])
    code = cli.main(["validate", "toy", "--json", "--quick"])
    out, err = capsys.readouterr()
    assert code == (0 if passed else 1)
    lines = out.splitlines()
    assert len(lines) == 1
    d = json.loads(lines[0])
    assert set(d) == {"case", "reference", "metrics", "thresholds", "passed", "wall_s", "n_particles"}
    assert d["passed"] is passed and d["metrics"] == {"err": value} and d["n_particles"] == 12
    assert "chatter" in err


def test_scenes_command(capsys):
    assert cli.main(["scenes"]) == 0
    out = capsys.readouterr().out
    assert "dam_break" in out and "couette" in out


def test_readme_error_example_is_real(capsys):
    readme = (ROOT / "README.md").read_text()
    line = next(ln.strip() for ln in readme.splitlines() if ln.strip().startswith("mfjax: error:"))
    assert cli.main(["run", "dam_break", "--set", "physics.viscosity.alpha=-1"]) == 2
    assert capsys.readouterr().err.strip() == line


def test_readme_quickstart_matches_ci():
    readme = (ROOT / "README.md").read_text()
    ci = (ROOT / ".ci" / "run").read_text()
    cmds = [ln.strip() for ln in readme.split("## User guide")[0].splitlines()
            if ln.startswith("    python3 -m pip")]
    assert cmds == ['python3 -m pip install -e . && mfjax run',
                    'python3 -m pip install -e ".[test]" && python3 -m pytest -q']
    assert cmds[1] in ci.splitlines()
