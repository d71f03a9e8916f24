"""Fast paths of the SPH step: fluid-first row split, trimmed neighbour slots, freezing a
failed run (the results must equal the generic path to round-off)."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.errors import ConfigError, Status
from mfjax.neighbors import grid
from mfjax.sph import SPHConfig, allocate, make_params, make_rates, make_runner, make_state
from mfjax.sph.cache import make_neighbor_fns
from mfjax.sph.rates import fluid_count
from test_sph_run import CHUNK, cfg_for, column, params, spec_for

VARIANTS = [dict(), dict(delta_sph="molteni"), dict(delta_sph="fourtakas"),
            dict(kernel_correction="none"), dict(delta_sph="antuono", xsph=True),
            dict(density="summation"), dict(no_slip=True, viscosity=("monaghan", "laminar")),
            dict(wall_pressure="continuity"),
            dict(wall_pressure="continuity", density="summation"),
            dict(viscosity=("vnr",), repulsion="lj_particles"),
            dict(wall_pressure="none", repulsion="lj_particles")]


def _perturbed(s):
    f = (s.kind == 0)[:, None]
    v = jnp.where(f, 0.3 * jax.random.normal(jax.random.PRNGKey(0), s.v.shape, s.v.dtype), 0.0)
    rho = s.rho * (1 + 0.01 * jax.random.normal(jax.random.PRNGKey(1), s.rho.shape, s.rho.dtype))
    return v, rho


@pytest.mark.parametrize("kw", VARIANTS, ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items()) or "default")
def test_fluid_first_split_rates_equal_generic(kw):
    cfg = cfg_for(**kw)
    s = column(6, 6, v=[0.2, -0.1])
    nf = fluid_count(s.kind)
    assert nf == 36 and nf < s.n
    build, _ = make_neighbor_fns(cfg, spec_for(cfg, s))
    idx = build(s.x).idx
    v, rho = _perturbed(s)
    p = params(lj_D=1.0, lj_r0=0.1, a1=1.0, a2=1.0, nu=1e-3, delta=0.1, eps_xsph=0.5)
    args = (s.x, v, rho, s.mass, s.kind, s.t, idx, p)
    ref = make_rates(cfg)(*args)
    # one fluid block, and the fluid rows in 4 blocks of 9 (as at 20k particles)
    for rb in (2560, 10):
        out = make_rates(cfg, n_fluid=nf, row_block=rb)(*args)
        for name in ref._fields:
            a, b = np.asarray(getattr(out, name)), np.asarray(getattr(ref, name))
            if name == "mu_max":  # only fluid rows are computed (walls: 0, unused)
                a, b = a[:nf], b[:nf]
            np.testing.assert_allclose(a, b, rtol=1e-12,
                                       atol=1e-12 * (np.abs(b).max() + 1e-30),
                                       err_msg=f"{name}, row_block={rb}")


def test_fluid_blocks_cover_the_fluid_rows():
    from mfjax.sph.rates import fluid_blocks

    assert fluid_blocks(0) == []
    assert fluid_blocks(2048) == [(0, 2048)]
    assert fluid_blocks(5000) == [(0, 2500), (2500, 5000)]
    assert fluid_blocks(36, row_block=10) == [(0, 9), (9, 18), (18, 27), (27, 36)]
    for nf in (1, 7, 2561, 20000, 10**6):
        bl = fluid_blocks(nf)
        assert len(bl) <= 4 and bl[0][0] == 0 and bl[-1][1] == nf
        assert all(a[1] == b[0] and a[1] > a[0] for a, b in zip(bl, bl[1:]))
    for kw in (dict(row_block=0), dict(max_blocks=0)):
        with pytest.raises(ConfigError, match=next(iter(kw))):
            fluid_blocks(100, **kw)


def test_fluid_count_detects_order():
    assert fluid_count(np.array([0, 0, 1, 2, 1])) == 2
    assert fluid_count(np.array([0, 1, 0])) is None
    assert fluid_count(np.array([1, 1])) == 0
    assert fluid_count(np.array([0, 0])) == 2


def test_runner_on_any_particle_order_matches_fluid_first():
    cfg = cfg_for(delta_sph="molteni")
    s = column(5, 5, v=[0.3, 0.0])
    p = params()
    spec = spec_for(cfg, s)
    perm = np.random.default_rng(3).permutation(s.n)  # walls and fluid mixed: generic path
    assert fluid_count(s.kind) is not None and fluid_count(np.asarray(s.kind)[perm]) is None
    sp = jax.tree_util.tree_map(lambda a: a[perm] if a.ndim and a.shape[0] == s.n else a, s)
    run = make_runner(cfg, spec, CHUNK)
    a, b = run(s, p), run(sp, p)
    assert int(a.status) == 0 and int(b.status) == 0
    for name in ("x", "v", "rho", "dvdt", "drhodt"):
        np.testing.assert_allclose(np.asarray(getattr(b, name)),
                                   np.asarray(getattr(a, name))[perm], rtol=1e-10, atol=1e-12,
                                   err_msg=name)


def test_failed_run_is_frozen_at_first_failing_step():
    cfg = cfg_for(lo=(-0.4, -0.4), hi=(1.4, 1.2))
    s = column(4, 4, v=[0.0, 30.0])  # shot upward out of the box within the chunk
    out = make_runner(cfg, allocate(cfg, np.asarray(s.x), capacity_factor=2.0), 4 * CHUNK)(
        s, params(dt=5e-4))
    assert Status.OUT_OF_DOMAIN in Status(int(out.status))
    fs = int(out.fail_step)
    assert 1 < fs < 4 * CHUNK
    assert int(out.step) == fs  # nothing advanced past the failure
    i = int(out.fail_index)
    assert 0 <= i < 16 and float(out.x[i, 1]) >= 1.2  # the first particle out is a fluid one


def test_neighbor_slots_use_their_own_head_room():
    cfg = cfg_for()
    s = column(6, 6)
    x = np.asarray(s.x)
    ref = grid.allocate(x, cfg.cutoff, cfg.lo, cfg.hi, cfg.periodic, capacity_factor=1.0)
    spec = allocate(cfg, x)
    assert spec.max_neighbors == math.ceil(ref.max_neighbors * cfg.neighbor_factor)
    assert spec.cell_capacity == math.ceil(ref.cell_capacity * cfg.capacity_factor)
    both = allocate(cfg, x, capacity_factor=2.0)  # explicit factor: both capacities
    assert both.max_neighbors == 2 * ref.max_neighbors
    with pytest.raises(ConfigError, match="neighbor_factor"):
        cfg_for(neighbor_factor=0.9)


def test_runner_lower_matches_call():
    """``make_runner(...).lower(state, params).compile()`` (AOT, used by the benchmarks)
    runs the same program as calling the runner."""
    from mfjax.scenes import build, load_scene
    from mfjax.sph import allocate, make_runner

    cfg, params, state, _ = build(load_scene("dam_break", {"resolution.dx": 0.05}))
    run = make_runner(cfg, allocate(cfg, state.x), 3)
    s_aot = run.lower(state, params).compile()(state, params)
    s_call = run(state, params)
    assert int(s_aot.step) == 3
    assert float(abs(s_aot.x - s_call.x).max()) == 0.0


@pytest.mark.parametrize("kw", VARIANTS, ids=lambda kw: ",".join(f"{k}={v}" for k, v in kw.items()) or "default")
def test_split_wall_lists_give_the_generic_rates(kw):
    """Wall rows holding only their fluid neighbours (allocate with ``kind``) give the
    rates of the full list (continuity walls too: their density rate sums fluid neighbours
    only); walls whose summation density sums all neighbours get no split."""
    from mfjax.sph.cache import wall_slots, walls_read_fluid_only

    cfg = cfg_for(**kw)
    s = column(6, 6, v=[0.2, -0.1])
    nf = fluid_count(s.kind)
    spec = allocate(cfg, np.asarray(s.x), capacity_factor=2.0, kind=s.kind)
    slots = wall_slots(cfg, spec, nf)
    if not walls_read_fluid_only(cfg):  # continuity walls with summation density
        assert spec.tail_neighbors is None and slots is None
        return
    assert 0 < slots < spec.max_neighbors
    full = make_neighbor_fns(cfg, spec)[0](s.x).idx
    split = make_neighbor_fns(cfg, spec, nf)[0](s.x).idx
    assert np.all(np.asarray(split)[nf:, slots:] == s.n)  # wall rows: fluid only
    assert np.all(np.asarray(split)[nf:, :slots][np.asarray(split)[nf:, :slots] < s.n] < nf)
    v, rho = _perturbed(s)
    p = params(lj_D=1.0, lj_r0=0.1, a1=1.0, a2=1.0, nu=1e-3, delta=0.1, eps_xsph=0.5)
    ref = make_rates(cfg)(s.x, v, rho, s.mass, s.kind, s.t, full, p)
    out = make_rates(cfg, n_fluid=nf, wall_slots=slots)(s.x, v, rho, s.mass, s.kind, s.t,
                                                         split, p)
    for name in ref._fields:
        a, b = np.asarray(getattr(out, name)), np.asarray(getattr(ref, name))
        if name == "mu_max":
            a, b = a[:nf], b[:nf]
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * (np.abs(b).max() + 1e-30),
                                   err_msg=name)


def test_split_run_equals_full_list_run_and_regrows_wall_slots():
    """simulate with split lists (the default for fluid-first states) equals a run with
    one list; too few wall slots overflow, are re-allocated and the chunk re-run."""
    from mfjax.sph import simulate

    cfg = cfg_for()
    p = params()
    s = column(4, 4, v=[0.4, 0.0])
    full = allocate(cfg, np.asarray(s.x), capacity_factor=2.0)
    split = allocate(cfg, np.asarray(s.x), capacity_factor=2.0, kind=s.kind)
    assert full.tail_neighbors is None and split.tail_neighbors is not None
    ref, _ = simulate(cfg, s, p, 2 * CHUNK, chunk=CHUNK, spec=full)
    out, info = simulate(cfg, s, p, 2 * CHUNK, chunk=CHUNK, spec=split)
    assert info.n_reallocations == 0
    np.testing.assert_allclose(out.x, ref.x, rtol=0, atol=1e-12)
    np.testing.assert_allclose(out.rho, ref.rho, rtol=1e-12)
    tight = type(split)(**{**split.__dict__, "tail_neighbors": 1})
    raw = make_runner(cfg, tight, CHUNK)(s, p)
    assert Status.NEIGHBOR_OVERFLOW in Status(int(raw.status))
    out2, info2 = simulate(cfg, s, p, 2 * CHUNK, chunk=CHUNK, spec=tight)
    assert info2.n_reallocations >= 1 and info2.spec.tail_neighbors > 1
    np.testing.assert_allclose(out2.x, ref.x, rtol=0, atol=1e-12)
