"""The open EFG step (issue 12 §0): ``step(dyn_state, f_ext, dt)`` with dt traced, the run
as a scan over it, the quasi-static ``solve(params, f_ext)``, and AD vs central FD of the
step w.r.t. dt, f_ext and E (float64)."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.efg import dynamics as dyn
from mfjax.errors import SimulationError, Status

from test_efg_dynamics import chain, wmax_exact


def _chain_system(lumped):
    K, m, G = chain(6, masses=np.linspace(1.0, 2.0, 8))
    M = jnp.asarray(m) if lumped else jnp.diag(jnp.asarray(m))
    return dyn.StructuralSystem(M, jnp.asarray(K), 0.1, 1e-3), G, np.sin(np.linspace(0, np.pi, 8))


def _force(t):
    return 0.3 * jnp.sin(3.0 * t) * jnp.ones(8)


@pytest.mark.parametrize("scheme,lumped", [(dyn.AVERAGE_ACCELERATION, False),
                                           (dyn.CENTRAL_DIFFERENCE, True)])
def test_run_is_a_scan_of_the_step(scheme, lumped):
    """The whole-run factory and the open step with a traced dt give the same numbers
    (bit for bit), and one compiled step serves any dt."""
    sysm, G, u0 = _chain_system(lumped)
    dt, n = 0.01, 120
    _, ref = dyn.integrate(sysm, u0, np.zeros(8), scheme, dt, n, constraints=G, force=_force,
                           observe=lambda s: s.u)
    integ = dyn.NewmarkIntegrator(scheme, sysm, G)
    traces = []

    def step(s, f, d):
        traces.append(1)
        return integ.step(s, f, d)

    jstep = jax.jit(step)
    s = integ.init(u0, np.zeros(8), _force(0.0))
    us = []
    for _ in range(n):
        s = jstep(s, _force(s.t + dt), dt)
        us.append(np.asarray(s.u))
    assert int(s.status) == 0 and int(s.step) == n
    assert np.array_equal(np.stack(us), np.asarray(ref))
    jstep(s, _force(s.t), 0.5 * dt)  # another dt: no new trace
    assert len(traces) == 1


def test_variable_dt_matches_the_analytic_oscillator():
    """A step sequence with dt varying ±50 % (traced) on u'' + ω² u = 0: average
    acceleration keeps second order — error inside the trapezoidal phase-error bound
    (ω dt_max)²/12 per radian (Hughes 1987, §9.1) and halving all steps quarters it."""
    w = 2 * np.pi
    sysm = dyn.StructuralSystem(jnp.array([[1.0]]), jnp.array([[w * w]]))
    integ = dyn.NewmarkIntegrator(dyn.AVERAGE_ACCELERATION, sysm)

    @jax.jit
    def run(dts):
        def body(s, d):
            s = integ.step(s, jnp.zeros(1), d)
            return s, (s.t, s.u[0])
        return jax.lax.scan(body, integ.init(jnp.ones(1), jnp.zeros(1)), dts)[1]

    errs = []
    for base in (0.004, 0.002):
        k = np.arange(int(2.0 / base))
        dts = base * (1 + 0.5 * np.sin(0.7 * k))
        t, u = (np.asarray(a) for a in run(jnp.asarray(dts)))
        err = np.max(np.abs(u - np.cos(w * t)))
        assert err < (w * dts.max()) ** 2 / 12 * w * t[-1]
        errs.append(err)
    assert 3.6 < errs[0] / errs[1] < 4.4


def test_step_flags_an_unstable_dt_with_its_step():
    sysm, G, u0 = _chain_system(True)
    sysm = sysm._replace(alpha=0.0, beta=0.0)
    K, m, _ = chain(6, masses=np.linspace(1.0, 2.0, 8))
    dtc = 2.0 / wmax_exact(K, m)
    integ = dyn.NewmarkIntegrator(dyn.CENTRAL_DIFFERENCE, sysm, G, n_power=500)
    np.testing.assert_allclose(float(integ.dt_crit()), dtc, rtol=1e-8)
    step = jax.jit(integ.step)
    s = integ.init(u0, np.zeros(8))
    for k, d in enumerate([0.5 * dtc, 0.9 * dtc, 1.05 * dtc, 0.5 * dtc]):
        s = step(s, jnp.zeros(8), d)
    assert Status.CFL in Status(int(s.status)) and int(s.fail_step) == 3
    with pytest.raises(SimulationError) as e:
        dyn.check_state(s)
    assert e.value.step == 3


@pytest.fixture(scope="module")
def beam():
    from mfjax.efg import ElasticParams
    from mfjax.efg import mass as ms
    from mfjax.validation.cases import cantilever_vibration as cv

    prob, split = cv.beam_problem(11, 3, "linear", with_load=False)
    _, G0, _, _ = dyn.efg_stiffness(prob, split, ElasticParams(E=3e10, nu=0.2))
    x = np.asarray(prob.nodes)
    tip = 2 * int(np.argmin(np.sum((x - np.array([10.0, 0.0])) ** 2, 1))) + 1
    return prob, split, np.asarray(G0), ms.efg_mass_structure(prob), tip


def test_grad_step_wrt_dt_f_ext_and_E_vs_fd(beam):
    """Tip u_y after three average-acceleration steps of the EFG cantilever (consistent
    mass, Lagrange constraints, Rayleigh damping) from rest under a tip load f_ext:
    d/dt, d/dE and the derivative along a direction of f_ext, AD vs central FD."""
    from mfjax.efg import ElasticParams
    from mfjax.efg import mass as ms

    prob, split, G0, mst, tip = beam
    n = 2 * prob.n_nodes
    f0 = np.zeros(n)
    f0[tip] = -1e6
    df = np.random.default_rng(1).standard_normal(n)

    def tip_u(dt, E, s_f):
        K, _, _, _ = dyn.efg_stiffness(prob, split, ElasticParams(E=E, nu=0.2))
        M = ms.efg_mass(prob, mst, 2400.0).todense()
        integ = dyn.NewmarkIntegrator(dyn.AVERAGE_ACCELERATION,
                                      dyn.StructuralSystem(M, K.todense(), 0.5, 1e-4), G0)
        f = jnp.asarray(f0) + s_f * jnp.asarray(df) * 1e5
        s = integ.init(jnp.zeros(n), jnp.zeros(n))
        for _ in range(3):
            s = integ.step(s, f, dt)
        return s.u[tip]

    vg = jax.jit(jax.value_and_grad(tip_u, argnums=(0, 1, 2)))
    x0 = (2e-3, 3e10, 0.0)
    val, g = vg(*x0)
    assert float(val) < 0
    hs = (1e-7, 3e5, 1e-3)
    for i in range(3):
        xp = list(x0)
        xm = list(x0)
        xp[i] += hs[i]
        xm[i] -= hs[i]
        fd = (float(vg(*xp)[0]) - float(vg(*xm)[0])) / (2 * hs[i])
        assert float(g[i]) == pytest.approx(fd, rel=1e-6), i
        assert abs(float(g[i])) > 0


def test_quasi_static_solve_takes_an_injected_load(beam):
    """solve(params, f_ext): the cantilever's parabolic end shear given as nodal forces
    (the f of the loaded problem's own assembly) gives the loaded problem's solution; AD
    vs FD in E and along f_ext."""
    from mfjax.efg import ElasticParams, assemble_system, solve_static
    from mfjax.validation.cases import cantilever_vibration as cv

    prob, _, _, _, tip = beam
    loaded, _ = cv.beam_problem(11, 3, "linear", with_load=True)
    par = ElasticParams(E=3e10, nu=0.2)
    n = 2 * prob.n_nodes
    f_load = assemble_system(loaded, par)[1][:n]
    solve = jax.jit(dyn.make_quasi_static(prob))
    sol = solve(par, f_load)
    ref = solve_static(loaded, par)
    assert int(sol.status) == 0
    np.testing.assert_allclose(np.asarray(sol.u), np.asarray(ref.u), rtol=1e-9,
                               atol=1e-12 * float(np.abs(np.asarray(ref.u)).max()))
    np.testing.assert_allclose(np.asarray(solve(par, f_load.reshape(-1, 2)).u),
                               np.asarray(sol.u), rtol=0, atol=0)  # [N, 2] layout too

    df = jnp.asarray(np.random.default_rng(2).standard_normal(n)) * 1e4

    def tip_u(E, s):
        return solve(par._replace(E=E), f_load + s * df).u.reshape(-1)[tip]

    vg = jax.jit(jax.value_and_grad(tip_u, argnums=(0, 1)))
    _, (gE, gs) = vg(3e10, 0.0)
    fdE = (float(vg(3e10 * (1 + 1e-5), 0.0)[0]) - float(vg(3e10 * (1 - 1e-5), 0.0)[0])) \
        / (2 * 3e10 * 1e-5)
    fds = (float(vg(3e10, 1e-3)[0]) - float(vg(3e10, -1e-3)[0])) / 2e-3
    assert float(gE) == pytest.approx(fdE, rel=1e-6)
    assert float(gs) == pytest.approx(fds, rel=1e-7)
    # linear elasticity: u ∝ 1/E
    assert float(gE) == pytest.approx(-float(sol.u.reshape(-1)[tip]) / 3e10, rel=1e-8)
