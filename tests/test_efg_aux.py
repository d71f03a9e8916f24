"""A distance modifier (MLS hook) carried through EFG: problem set-up, assembly, solve,
post-processing and mass, with its data ``aux`` traced (no recompilation when a crack
grows) and differentiable (crack-tip coordinates vs central differences).

The hooks here are simple test modifiers written for this file (the fracture package
has its own): visibility (a node hidden behind a crack polyline is at r = ∞) and
diffraction around a straight crack's tip (seed 6.79 with λ = 1: r = s1 + s2 for hidden
pairs, continuous across the shadow's edge, so the solution is differentiable in the tip).
"""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.efg import ElasticParams, efg_mass, efg_mass_structure, make_evaluator, solve_static
from mfjax.validation.cases.timoshenko import E_BEAM, NU_BEAM, timoshenko_problem

PARAMS = ElasticParams(E=E_BEAM, nu=NU_BEAM)
XC = 25.5  # crack line (between node columns of the 17 × 5 beam, h = 3 m)
CAP = 6  # polyline capacity (points)


def _orient(p, q, r):
    return (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])


def _crosses(a, b, c, d):
    """Proper intersection of segments ab and cd."""
    return (_orient(a, b, c) * _orient(a, b, d) < 0) & (_orient(c, d, a) * _orient(c, d, b) < 0)


def _norm(v):
    r2 = jnp.sum(v * v)
    pos = r2 > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, r2, 1.0)), 0.0)


def visibility(x, xI, aux):
    """r = |x − x_I|, ∞ if the segment crosses an active segment of the polyline
    aux["pts"] [CAP, 2] (aux["n"] active segments)."""
    pts = aux["pts"]
    active = jnp.arange(pts.shape[0] - 1) < aux["n"]
    hit = jax.vmap(lambda c, d: _crosses(x, xI, c, d))(pts[:-1], pts[1:])
    r = _norm(x - xI)
    return jnp.where(jnp.any(hit & active), jnp.inf, r)


def diffraction(x, xI, aux):
    """Straight crack aux["pts"] [2, 2] with its tip at pts[1]: hidden pairs get
    r = |x_I − tip| + |x − tip| (6.79, λ = 1)."""
    a, tip = aux["pts"][0], aux["pts"][1]
    r = _norm(x - xI)
    return jnp.where(_crosses(x, xI, a, tip), _norm(xI - tip) + _norm(x - tip), r)


def edge_crack(length, n_active=None):
    """Vertical edge crack from below the bottom face (y = −6) up to y = −6 + length, as a
    CAP-point polyline in equal increments; the first n_active segments are active."""
    y = np.linspace(-6.5, -6.0 + length, CAP)
    pts = np.stack([np.full(CAP, XC), y], -1)
    return {"pts": jnp.asarray(pts), "n": jnp.asarray(CAP - 1 if n_active is None else n_active)}


@pytest.fixture(scope="module")
def cracked():
    prob, _, _ = timoshenko_problem(17, 5, "quadratic", order=6, distance_fn=visibility,
                                    aux=edge_crack(3.0))
    plain, _, _ = timoshenko_problem(17, 5, "quadratic", order=6)
    return prob, plain


def test_growth_does_not_retrace_and_changes_the_solution(cracked):
    prob, _ = cracked
    traces = []

    def f(p, aux):
        traces.append(1)  # runs at trace time only
        return solve_static(prob, p, aux=aux)

    jf = jax.jit(f)
    s1 = jf(PARAMS, edge_crack(3.0, n_active=3))  # crack grown to 3 of 5 increments
    s2 = jf(PARAMS, edge_crack(3.0, n_active=4))  # one increment more
    s3 = jf(PARAMS, edge_crack(4.0))  # other geometry, same shapes
    assert len(traces) == 1
    assert all(int(s.status) == 0 for s in (s1, s2, s3))
    ev = make_evaluator(prob, np.array([[48.0, 0.0]]))
    tip = [float(ev(s.u, PARAMS, aux=a).u[0, 1]) for s, a in
           ((s1, edge_crack(3.0, 3)), (s2, edge_crack(3.0, 4)), (s3, edge_crack(4.0)))]
    # a longer crack makes the beam more compliant (tip deflection is negative)
    assert tip[0] > tip[1] > tip[2]


def test_inactive_crack_equals_the_plain_problem(cracked):
    prob, plain = cracked
    s0 = solve_static(prob, PARAMS, aux=edge_crack(3.0, n_active=0))
    sp = solve_static(plain, PARAMS)
    assert int(s0.status) == 0
    np.testing.assert_allclose(np.asarray(s0.u), np.asarray(sp.u), rtol=0, atol=1e-12)


def test_crack_opens_a_displacement_jump_and_fields_see_it(cracked):
    prob, plain = cracked
    aux = edge_crack(3.0)
    sol = solve_static(prob, PARAMS, aux=aux)
    sp = solve_static(plain, PARAMS)
    pts = np.array([[XC - 1e-3, -5.0], [XC + 1e-3, -5.0]])
    ev = make_evaluator(prob, pts)
    fc = ev(sol.u, PARAMS)  # default aux = the problem's
    fp = make_evaluator(plain, pts)(sp.u, PARAMS)
    jump_c = float(fc.u[1, 0] - fc.u[0, 0])
    jump_p = float(fp.u[1, 0] - fp.u[0, 0])
    # hogging at the crack (root at x = 0, load down at x = 48): the bottom face is in
    # compression, so the visible-only faces overlap (negative opening); the uncracked
    # field is continuous (jump ∝ 2e-3 m × strain)
    assert abs(jump_c) > 100 * abs(jump_p)
    # ∇u is consistent with the strain, and the crack faces are traction-free-ish: σ_xx
    # at the faces is far below the uncracked value
    g = np.asarray(fc.grad_u)
    np.testing.assert_allclose(np.asarray(fc.strain),
                               np.stack([g[:, 0, 0], g[:, 1, 1], g[:, 0, 1] + g[:, 1, 0]], -1))
    assert np.all(np.abs(np.asarray(fc.stress[:, 0])) < 0.5 * np.abs(np.asarray(fp.stress[:, 0])))


def test_mass_with_aux_keeps_total_mass(cracked):
    prob, _ = cracked
    st = efg_mass_structure(prob)
    m = efg_mass(prob, st, 2400.0, lumped=True, aux=edge_crack(3.0))
    m0 = efg_mass(prob, st, 2400.0, lumped=True, aux=edge_crack(3.0, 0))
    # partition of unity (MLS reproduces constants also with hidden nodes)
    assert float(jnp.sum(m)) == pytest.approx(2 * 2400.0 * 48.0 * 12.0, rel=1e-10)
    assert float(jnp.max(jnp.abs(m - m0))) > 1.0  # the crack changed the distribution


def test_grad_wrt_crack_tip_vs_central_differences():
    aux0 = {"pts": jnp.array([[XC, -6.5], [XC, -3.4]])}
    prob, _, _ = timoshenko_problem(17, 5, "quadratic", order=6, distance_fn=diffraction,
                                    aux=aux0)
    ev = make_evaluator(prob, np.array([[48.0, 0.0], [XC + 0.4, -4.5]]))

    def g(tip):
        aux = {"pts": aux0["pts"].at[1].set(tip)}
        sol = solve_static(prob, PARAMS, aux=aux)
        f = ev(sol.u, PARAMS, aux=aux)
        return f.u[0, 1] * 1e3 + f.stress[1, 0] / E_BEAM * 1e2

    tip = aux0["pts"][1]
    grad = np.asarray(jax.jit(jax.grad(g))(tip))  # the traced solve (SuperLU callback)
    # the differences from eager calls: the problem's own jitted assembly (persistently
    # cached, no callback) and SuperLU on the host, instead of compiling g a second time
    h = 1e-5
    fd = [(float(g(tip.at[k].add(h))) - float(g(tip.at[k].add(-h)))) / (2 * h) for k in (0, 1)]
    assert abs(fd[1]) > 1e-4  # the tip height matters
    # component-wise 1e-5, or 1e-6 of the gradient's size: the FD quotient carries the
    # solve's round-off / h ≈ 1e-7 (measured x-component difference 6e-8 of 0.5)
    np.testing.assert_allclose(grad, fd, rtol=1e-5, atol=1e-6 * max(abs(v) for v in fd))
