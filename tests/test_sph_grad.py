"""SPH gradients: jax.grad of a rollout vs central finite differences (float64), NaN-free
gradients with coincident particles, jax.checkpoint blocks give the same gradient."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.kernels import get_kernel
from mfjax.sph import SPHConfig, allocate, make_params, make_runner, make_state
from mfjax.sph import builders as B

DX, H_SUP, C0, N = 0.1, 0.2, 10.0, 20


def _setup(v=None, split=False):
    k = get_kernel("cubic_spline", 2)
    fl = B.fluid_block([0.0, 0.0], [0.4, 0.4], DX, kernel=k, h=H_SUP)
    walls, _ = B.tank_walls(0.6, 0.6, DX, 2, mass=float(fl.mass[0]))
    ps = B.concat(fl, walls)
    n_f = fl.x.shape[0]
    vel = np.zeros_like(ps.x)
    # a swirl so that viscosity (α and ν) matters, not just the collapse (c0)
    c = fl.x - 0.2
    vel[:n_f] = 0.5 * np.c_[-c[:, 1], c[:, 0]] / 0.2
    s = make_state(ps.x, v=vel, rho=ps.rho, mass=ps.mass, kind=ps.kind, dtype=jnp.float64)
    cfg = SPHConfig(dim=2, kernel="cubic_spline", h=H_SUP, dx=DX, lo=(-0.3, -0.3),
                    hi=(0.9, 0.9), dtype="float64", viscosity=("monaghan", "laminar"),
                    no_slip=True)
    # split: wall rows hold only their fluid neighbours (the default of simulate/scenes)
    spec = allocate(cfg, np.asarray(s.x), capacity_factor=2.0, kind=s.kind if split else None)
    assert (spec.tail_neighbors is not None) == split
    return cfg, spec, s, n_f


def _loss_fn(cfg, spec, s, n_f, checkpoint_every=None):
    run = make_runner(cfg, spec, N, checkpoint_every=checkpoint_every)

    def loss(theta):
        c0, alpha, nu = theta
        p = make_params(dtype=jnp.float64, c0=c0, alpha=alpha, nu=nu, dt=0.1 * 0.5 * H_SUP / C0)
        out = run(s, p)
        # centre of mass (x, y) of the fluid, weighted, plus its kinetic energy
        m = out.mass[:n_f]
        com = jnp.sum(m[:, None] * out.x[:n_f], axis=0) / jnp.sum(m)
        ke = 0.5 * jnp.sum(m * jnp.sum(out.v[:n_f] ** 2, axis=1))
        return com[0] + 2.0 * com[1] + 1e-2 * ke

    return loss


@pytest.mark.parametrize("split,row_block", [(False, None), (True, None), (True, 5)],
                         ids=["full_lists", "split_wall_lists", "split_fluid_blocks"])
def test_grad_of_rollout_matches_central_differences(split, row_block, monkeypatch):
    if row_block is not None:  # 16 fluid rows in 4 blocks, as 20k rows run by default
        from mfjax.sph import rates
        monkeypatch.setattr(rates, "ROW_BLOCK", row_block)
        assert len(rates.fluid_blocks(16)) == 4
    cfg, spec, s, n_f = _setup(split=split)
    assert n_f == 16
    loss = _loss_fn(cfg, spec, s, n_f)
    theta = jnp.array([C0, 0.3, 1e-3])
    g = jax.jit(jax.grad(loss))(theta)
    f = jax.jit(loss)
    for k, rel_step in enumerate((1e-5, 1e-5, 1e-4)):
        e = jnp.zeros(3).at[k].set(rel_step * theta[k])
        fd = (f(theta + e) - f(theta - e)) / (2 * e[k])
        assert abs(float(g[k])) > 0, k
        assert abs(float(g[k] - fd)) <= 1e-4 * abs(float(fd)), (k, float(g[k]), float(fd))


@pytest.mark.slow  # four compilations (~2 min on a loaded 2-core machine)
def test_checkpointed_rollout_gives_the_same_gradient_with_less_memory():
    cfg, spec, s, n_f = _setup()
    theta = jnp.array([C0, 0.3, 1e-3])
    plain = jax.jit(jax.grad(_loss_fn(cfg, spec, s, n_f)))
    ckpt = jax.jit(jax.grad(_loss_fn(cfg, spec, s, n_f, checkpoint_every=5)))
    np.testing.assert_allclose(ckpt(theta), plain(theta), rtol=1e-10)
    # compiled temporary memory: 4 stored block states + 5 replayed steps instead of 20
    mem = [fn.lower(theta).compile().memory_analysis() for fn in (plain, ckpt)]
    if mem[0] is None or getattr(mem[0], "temp_size_in_bytes", None) is None:
        pytest.skip("backend reports no memory analysis")
    assert mem[1].temp_size_in_bytes < 0.75 * mem[0].temp_size_in_bytes, (
        mem[0].temp_size_in_bytes, mem[1].temp_size_in_bytes)


def test_grad_is_finite_with_coincident_particles():
    cfg, spec, s, n_f = _setup()
    # particle 1 put exactly on particle 0: r = 0 pairs in every term
    s = s._replace(x=s.x.at[1].set(s.x[0]), v=s.v.at[1].set(s.v[0]))
    loss = _loss_fn(cfg, spec, s, n_f)
    g = jax.jit(jax.grad(loss))(jnp.array([C0, 0.3, 1e-3]))
    assert np.all(np.isfinite(np.asarray(g))), g
