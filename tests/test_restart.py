"""Restart: a run continued from its checkpoint equals the uninterrupted run bit for bit;
checkpoints are written atomically; bad restart input is a ConfigError naming the path."""
from __future__ import annotations

import numpy as np
import pytest

from mfjax.errors import ConfigError
from mfjax.io import read_results
from mfjax.scenes import build, load_scene
from mfjax.scenes.run import run_scene
from mfjax.sph import checkpoint as ckm
from mfjax.sph.run import init_state, simulate

# a small dam break, adaptive step, Verlet skin (list rebuilds depend on the history),
# probes of every kind: everything that could make a split run differ
BASE = {"resolution.dx": 0.05, "time.dt_mode": "adaptive", "time.skin": 0.01,
        "output.interval": 0.02, "output.figures": False, "output.xdmf": False}


def _scene(t_end, **kw):
    return load_scene("dam_break", {**BASE, "time.t_end": t_end, **kw})


def _assert_states_equal(a, b):
    for name in a._fields:
        x, y = np.asarray(getattr(a, name)), np.asarray(getattr(b, name))
        assert x.dtype == y.dtype and np.array_equal(x, y), name


def test_simulate_restart_is_bit_identical(tmp_path):
    cfg, params, state, _ = build(_scene(0.06))
    state = init_state(cfg, state, params)
    ref, ref_info = simulate(cfg, state, params, 60, chunk=15, initialise=False)

    class Stop(Exception):
        pass

    seen = []

    def interrupt(s):  # the "crash" after the second chunk (its checkpoint is written)
        seen.append(int(s.step))
        if len(seen) == 2:
            raise Stop

    with pytest.raises(Stop):
        simulate(cfg, state, params, 60, chunk=15, initialise=False, callback=interrupt,
                 checkpoint=tmp_path)
    ck = ckm.load_checkpoint(tmp_path)
    assert int(ck.state.step) == 30 and ck.meta["done"] == 30
    # the cached midpoint rates and the adaptive dt are part of the checkpoint
    assert float(np.abs(np.asarray(ck.state.dvdt)).max()) > 0 and float(ck.state.dt) > 0
    out, info = simulate(cfg, None, params, 60, chunk=15, restart_from=tmp_path)
    _assert_states_equal(out, ref)
    assert info.n_chunks == ref_info.n_chunks and info.spec == ref_info.spec
    # the test can tell: continuing from the checkpoint's positions and velocities alone
    # (the frames' content, no cached rates or dt) is not the same run
    bare = ck.state._replace(dvdt=0 * ck.state.dvdt, drhodt=0 * ck.state.drhodt,
                             dxdt=0 * ck.state.dxdt, dt=0 * ck.state.dt)
    hand, _ = simulate(cfg, bare, params, 30, chunk=15, spec=ck.spec, initialise=False)
    assert not np.array_equal(np.asarray(hand.v), np.asarray(ref.v))
    # a different chunk schedule would not be the same run: refused
    with pytest.raises(ConfigError, match="chunk"):
        simulate(cfg, None, params, 60, chunk=10, restart_from=tmp_path)


def test_run_scene_split_equals_uninterrupted_run(tmp_path):
    from mfjax.cli import main

    full = run_scene(_scene(0.1), tmp_path / "full", progress=False)
    part = tmp_path / "part"
    run_scene(_scene(0.04), part, progress=False)  # the run "stopped" at t1 = 0.04 s
    # continued to t2 through the command line, scene taken from the checkpoint
    assert main(["run", "--restart", str(part), "--set", "time.t_end=0.1", "--quiet",
                 "--no-figures"]) == 0
    # and through the Python API from the same t1 checkpoint (copy of the t1 directory)
    run_scene(_scene(0.04), tmp_path / "part2", progress=False)
    res = run_scene(_scene(0.1), restart=tmp_path / "part2", progress=False)
    _assert_states_equal(res.state, full.state)
    assert np.array_equal(res.frame_times, full.frame_times)
    assert res.signals.keys() == full.signals.keys() and len(full.signals) >= 3
    for k in full.signals:
        assert np.array_equal(res.signals[k], full.signals[k]), k
    for d in (part, tmp_path / "part2"):
        a, b = read_results(tmp_path / "full" / "results.h5"), read_results(d / "results.h5")
        assert np.array_equal(a["time"], b["time"]) and np.array_equal(a["step"], b["step"])
        assert len(a["frames"]) == len(b["frames"]) == 6
        for fa, fb in zip(a["frames"], b["frames"]):
            for k in fa:
                assert np.array_equal(fa[k], fb[k]), k
        for k in a["probes"]:
            assert np.array_equal(a["probes"][k], b["probes"][k]), k
    # frames land on the output times with the adaptive step
    np.testing.assert_allclose(full.frame_times, np.arange(6) * 0.02, rtol=0, atol=1e-7)


def test_interrupted_checkpoint_write_keeps_the_last_good_one(tmp_path, monkeypatch):
    cfg, params, state, _ = build(_scene(0.02))
    state = init_state(cfg, state, params)
    path = ckm.save_checkpoint(tmp_path, state, ckm_spec(cfg, state), cfg=cfg, params=params,
                               meta={"n": 1})
    good = path.read_bytes()

    def torn_savez(f, **arrays):  # the process dies half way through the write
        f.write(b"PK\x03\x04 half a zip file")
        raise KeyboardInterrupt

    monkeypatch.setattr(ckm.np, "savez", torn_savez)
    later = state._replace(t=state.t + 1.0)
    with pytest.raises(KeyboardInterrupt):
        ckm.save_checkpoint(tmp_path, later, ckm_spec(cfg, state), cfg=cfg, params=params,
                            meta={"n": 2})
    monkeypatch.undo()
    assert path.read_bytes() == good
    assert sorted(p.name for p in tmp_path.iterdir()) == [ckm.CHECKPOINT_NAME]  # no temp left
    ck = ckm.load_checkpoint(tmp_path, cfg=cfg, params=params)
    assert ck.meta == {"n": 1}
    _assert_states_equal(ck.state, state)
    # a torn file in place of the checkpoint (not written by save_checkpoint) is refused
    path.write_bytes(good[: len(good) // 2])
    with pytest.raises(ConfigError) as e:
        ckm.load_checkpoint(tmp_path)
    assert str(path) in str(e.value)


def ckm_spec(cfg, state):
    from mfjax.sph.cache import allocate

    return allocate(cfg, np.asarray(state.x), kind=state.kind)


def test_bad_restart_input_names_the_path(tmp_path):
    empty = tmp_path / "empty"
    empty.mkdir()
    with pytest.raises(ConfigError) as e:
        run_scene(restart=empty, progress=False)
    assert str(empty) in str(e.value)
    run_scene(_scene(0.02), tmp_path / "a", progress=False)
    # another resolution: other particles, other constants
    with pytest.raises(ConfigError) as e:
        run_scene(_scene(0.04, **{"resolution.dx": 0.025}), restart=tmp_path / "a",
                  progress=False)
    assert str(tmp_path / "a" / ckm.CHECKPOINT_NAME) in str(e.value)
    # another structure (a term switched on)
    with pytest.raises(ConfigError, match="config.xsph"):
        run_scene(_scene(0.04, **{"physics.xsph.enabled": True}), restart=tmp_path / "a",
                  progress=False)


def test_cli_restart_without_checkpoint_is_bad_input(tmp_path, capsys):
    from mfjax.cli import main

    assert main(["run", "--restart", str(tmp_path), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "restart" in err and str(tmp_path) in err
