"""Crack dynamics (mfjax.fracture.dynamic) on a small clamped block with an edge crack
(a 1 m × 2 m "mini dam": base clamped, face pressure on the left face, body forces):
K(t) = L u(t) against the tip rule, a damped step response settling to the static K, a
slow ramp reproducing the quasi-static growth loop, jax.grad of K(t) in E vs central
differences, and the argument checks."""
import numpy as np
import pytest

import jax
import jax.numpy as jnp

from mfjax.efg import Dirichlet, ElasticParams, Pressure, rectangle
from mfjax.errors import ConfigError
from mfjax.fracture import make_cracks
from mfjax.fracture.dynamic import DynamicLoad, DynamicStage, grow_dynamic, k_response, \
    stationary_response
from mfjax.fracture.loop import GrowthSettings, _params64, grow
from mfjax.fracture.model import TipRefinement

jax.config.update("jax_enable_x64", True)
W, H, HN = 1.0, 2.0, 0.2
POLY = rectangle((0.0, 0.0), (W, H))
BASE = [Dirichlet(np.array([[W, 0.0], [0.0, 0.0]]), "xy", ds=HN)]
FACE = np.array([[0.0, H], [0.0, 0.0]])
FY = np.linspace(0.0, H, 5)
P0 = 2.0e5  # face pressure at the base [Pa], linear to 0 at the top: the hats reproduce it
REF = TipRefinement(radius=1.0, factor=4)


def crack(a=0.35, y=0.6):
    return make_cracks([np.array([[-0.01, y], [a, y]])], tips=[[False, True]])


def params(E=21e9, g=9.81):
    return ElasticParams(E=E, nu=0.2, rho=2400.0, g=g, a_h=0.0)


def settings(**kw):
    return GrowthSettings(**{"K_Ic": 1e9, "da": 0.05, "window": 0.0, **kw})


HYD = [Pressure(FACE, value=lambda x, p: 1e4 * jnp.maximum(1.5 - x[1], 0.0), ds=HN, name="hyd")]


@pytest.fixture(scope="module")
def stage():
    """One node set and compiled crack-state program for the stationary tests."""
    return DynamicStage(POLY, crack(), HN, HYD, BASE, _params64(params()), settings(),
                        "quadratic", "strain", None, REF, 2 * HN, None, FACE, FY)


@pytest.fixture(scope="module")
def step_run(stage):
    load = DynamicLoad.step(-10.0, FY, P0 * (1.0 - FY / H))
    return stationary_response(POLY, crack(), HN, HYD, BASE, params(), settings(), [load], FACE,
                               t_end=0.012, dt=4e-4, refinement=REF, keep_u=True, chunk=10,
                               stage=stage)


def test_Lu_equals_tip_rule(step_run):
    """K = L u + L_a ü + a_h k_ah + g k_g (the dynamic interaction integral is affine in
    u, ü and the body force for a fixed crack) at several steps of a step response,
    against the tip rule with the body force b = ρ(−a_h, −g) and ``accel=`` evaluated on
    the same (u, ü); the static rows L alone against the static tip rule."""
    from mfjax.fracture.dynamic import _load_at
    from mfjax.fracture.tips import make_tip_sif

    r = step_run
    st = settings()
    N = r.stage.problem.n_nodes
    p = _params64(params())
    rule = make_tip_sif(r.stage.problem, 2 * HN, capacity_factor=r.stage.sif_capacity,
                        kink_fraction=st.kink_fraction, kink_tol_deg=st.kink_tol_deg,
                        polygon=POLY, boundary_fraction=st.boundary_fraction,
                        body_force=lambda x, q: q.rho * jnp.stack([-q.a_h, -q.g]))
    x = jnp.asarray(r.nodes)
    m = r.matrices
    for j in (0, 7, 19, len(r.t) - 1):
        u = jnp.asarray(r.u[0, j])
        # index 0 is the static state before the step: at rest, no ground acceleration
        acc = jnp.zeros_like(u) if j == 0 else jnp.asarray(r.a[0, j])
        a_h = 0.0 if j == 0 else float(_load_at(r.tables[0], r.t[j])[0])
        s = rule(u.reshape(N, 2), p._replace(a_h=a_h), r.cracks, x, accel=acc.reshape(N, 2))
        ref = [float(s.K_I[0, 1]), float(s.K_II[0, 1])]
        np.testing.assert_allclose([r.K_I[0, j, 0, 1], r.K_II[0, j, 0, 1]], ref, rtol=1e-10,
                                   atol=1e-12 * abs(ref[0]))
        s0 = r.stage.base.sif(u.reshape(N, 2), p, r.cracks, x)
        Lu = np.asarray(jnp.einsum("kcen,n->kce", m.L, u))[:, 0, 1]
        np.testing.assert_allclose(Lu, [float(s0.K_I[0, 1]), float(s0.K_II[0, 1])],
                                   rtol=1e-10, atol=1e-12 * abs(float(s0.K_I[0, 1])))
    # the inertia/body-force term is not negligible here (else the check above is void)
    k_dyn = np.asarray(m.k(u * 0.0, acc, a_h, p.g))[:, 0, 1]
    assert abs(k_dyn[0]) > 1e-3 * abs(r.K_I[0, -1, 0, 1])
    # the step excites the block: K leaves its static value and overshoots the load's
    # pseudo-static one (undamped)
    assert np.max(r.K_I[0, :, 0, 1]) > r.K_pseudo[0, 0, 0, 1] > r.K_static[0, 0, 1]


def test_damped_step_settles_to_static_K(stage):
    """With Rayleigh damping a step load's K(t) settles to the static K of the full load
    (the static solve of the same matrices, and the quasi-static loop's tip rule)."""
    load = DynamicLoad.step(-10.0, FY, P0 * (1.0 - FY / H))
    r = stationary_response(POLY, crack(), HN, HYD, BASE, params(), settings(), [load], FACE,
                            t_end=0.1, dt=5e-4, refinement=REF, damping=(1500.0, 0.0),
                            chunk=50, stage=stage)
    K_end = np.array([r.K_I[0, -1, 0, 1], r.K_II[0, -1, 0, 1]])
    K_ps = r.K_pseudo[0, :, 0, 1]
    np.testing.assert_allclose(K_end, K_ps, rtol=1e-3, atol=1e-3 * abs(K_ps[0]))
    # the quasi-static program of the growth loop under the same (pseudo-static) loads
    hyd_w = HYD + [Pressure(FACE, value=lambda x, p: P0 * (1.0 - x[1] / H), ds=HN, name="w")]
    q = grow(POLY, crack(), HN, hyd_w, BASE, params()._replace(a_h=-10.0), settings(
        max_increments=1), refinement=REF, body_force=True)
    np.testing.assert_allclose(K_ps, [q.K_I[0, 0, 1], q.K_II[0, 0, 1]], rtol=2e-3,
                               atol=2e-3 * abs(q.K_I[0, 0, 1]))


@pytest.mark.slow  # 302 s at load ≈ 8 on the shared 2-core machine (two growth runs)
def test_slow_ramp_reproduces_quasi_static_growth():
    """A load ramped over many periods (proportional: no static part) grows the crack
    along the quasi-static loop's path: the same kink angles and vertices (tolerance
    2 % of Δa), K_eq at growth ≈ K_Ic."""
    da = 0.05
    K_Ic = 2.0e5
    face_p = P0 * (1.0 - FY / H)
    w = [Pressure(FACE, value=lambda x, p: P0 * (1.0 - x[1] / H), ds=HN, name="w")]
    p = params(g=0.0)
    # a window holding both increments: one node set, one compile
    st = settings(K_Ic=K_Ic, da=da, max_increments=2, window=0.15)
    q = grow(POLY, crack(), HN, w, BASE, p._replace(a_h=-10.0), st, refinement=REF,
             body_force=True)
    assert q.stop_reason == "limit" and q.n_increments == 2
    r = grow_dynamic(POLY, crack(), HN, [], BASE, p, st,
                     DynamicLoad.ramp(-10.0, 0.6, FY, face_p), FACE, t_end=0.6, dt=1e-3,
                     v_max=da / 0.06, refinement=REF, damping=(600.0, 0.0), chunk=50)
    assert r.n_increments == 2, (r.stop_reason, r.n_increments)
    np.testing.assert_allclose(r.path(), q.path(), atol=0.02 * da)


def test_grad_K_wrt_E_matches_finite_differences(stage):
    load = DynamicLoad.step(-10.0, FY, P0 * (1.0 - FY / H))
    cr = crack()
    from mfjax.fracture.loop import nudge_face_nodes

    nodes, _ = nudge_face_nodes(stage.nodes.copy(), cr, stage.base.h_fine)
    G = stage.matrices(_params64(params()), cr, nodes).G

    @jax.jit
    def k_at(logE):
        p = _params64(params())._replace(E=jnp.exp(logE))
        _, KI, _ = k_response(stage, p, cr, nodes, load, dt=4e-4, n_steps=12, G=G)
        return KI[-1, 0, 1]

    x0 = jnp.log(21e9)
    g = float(jax.jit(jax.grad(k_at))(x0))
    eps = 1e-4
    fd = (float(k_at(x0 + eps)) - float(k_at(x0 - eps))) / (2 * eps)
    assert np.isfinite(g) and abs(g) > 0
    np.testing.assert_allclose(g, fd, rtol=1e-4)


def test_argument_checks():
    with pytest.raises(ConfigError, match="a_t"):
        DynamicLoad(np.array([0.0, 1.0]), np.array([1.0]))
    with pytest.raises(ConfigError, match="face_p"):
        DynamicLoad(np.array([0.0]), np.array([1.0]), np.array([0.0, 1.0]), FY, np.zeros((3, 5)))
    load = DynamicLoad.step(-10.0)
    for kw, name in ((dict(t_end=-1.0, dt=1e-3), "t_end"), (dict(t_end=0.1, dt=0.0), "dt"),
                     (dict(t_end=0.1, dt=1e-3, v_max=0.0), "v_max"),
                     (dict(t_end=0.1, dt=1e-3, chunk=0), "chunk")):
        with pytest.raises(ConfigError, match=name):
            grow_dynamic(POLY, crack(), HN, [], BASE, params(), settings(), load, FACE, **kw)
    with pytest.raises(ConfigError, match="face_polyline"):
        grow_dynamic(POLY, crack(), HN, [], BASE, params(), settings(),
                     DynamicLoad.step(-10.0, FY, FY), None, t_end=0.1, dt=1e-3)


def test_sliced_support_query_equals_one_query():
    """Support lists queried in slices of groups (bounded memory; project_l2's query) are
    the one-query lists."""
    from mfjax.mls.support import block_supports, support_neighbors

    rng = np.random.default_rng(0)
    nodes = np.concatenate([rng.uniform(0, 1, (200, 2)), rng.uniform(0.4, 0.6, (300, 2))])
    radii = np.where(np.arange(500) < 200, 0.2, 0.05)
    pts = rng.uniform(0, 1, (1000, 2))
    ref, _ = block_supports(pts, nodes, radii, cand_groups=len(pts))
    got, _ = block_supports(pts, nodes, radii, cand_groups=128)
    assert got.dtype == np.int32 and got.shape == ref.shape
    np.testing.assert_array_equal(support_neighbors(pts, nodes, radii), ref)
    np.testing.assert_array_equal(got, ref)
