"""EFG elastostatics on the Timoshenko cantilever: accuracy vs the exact solution,
convergence, Lagrange vs penalty, AD gradients vs central differences, bad input."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.efg import ElasticParams, build_problem, make_evaluator, solve_static
from mfjax.errors import ConfigError
from mfjax.validation.cases.timoshenko import (E_BEAM, NU_BEAM, beam_of, fitted_rate,
                                               timoshenko_errors, timoshenko_problem)
from mfjax.validation.references import timoshenko_beam as tb

PARAMS = ElasticParams(E=E_BEAM, nu=NU_BEAM)
TIP = np.array([[48.0, 0.0]])
PROBE = np.array([[12.3, 3.1]])


@pytest.fixture(scope="module")
def beam17x5():
    prob, nodes, quad = timoshenko_problem(17, 5, "quadratic")
    solve = jax.jit(lambda p: solve_static(prob, p))
    sol = solve(PARAMS)
    return prob, nodes, solve, sol


def test_timoshenko_accuracy_and_status(beam17x5):
    prob, nodes, _, sol = beam17x5
    assert int(sol.status) == 0
    e_l2, e_en = timoshenko_errors(prob, sol, PARAMS, h=3.0)
    # measured 3.5e-4 / 1.49e-2 at 85 nodes (17 × 5) with the quadratic basis
    assert e_l2 < 5e-4 and e_en < 2e-2
    ev = make_evaluator(prob, TIP)
    uy = float(ev(sol.u, PARAMS).u[0, 1])
    uy_ex = float(tb.displacement(beam_of(PARAMS), TIP)[0, 1])
    assert abs(uy - uy_ex) < 2e-3 * abs(uy_ex)


def test_timoshenko_convergence_quadratic_two_levels(beam17x5):
    prob5, _, _, sol5 = beam17x5
    e5 = timoshenko_errors(prob5, sol5, PARAMS, 3.0)
    prob3, _, _ = timoshenko_problem(9, 3, "quadratic")
    sol3 = solve_static(prob3, PARAMS)
    assert int(sol3.status) == 0
    e3 = timoshenko_errors(prob3, sol3, PARAMS, 6.0)
    # halving h: measured L2 rate 3.6 and energy rate 1.8 (expected ≈ 3 and 2)
    assert fitted_rate([6.0, 3.0], [e3[0], e5[0]]) > 3.0
    assert fitted_rate([6.0, 3.0], [e3[1], e5[1]]) > 1.6


@pytest.mark.slow
def test_timoshenko_convergence_quadratic_three_levels(beam17x5):
    prob5, _, _, sol5 = beam17x5
    rows = [(3.0,) + timoshenko_errors(prob5, sol5, PARAMS, 3.0)]
    for ny in (3, 9):
        nx = 4 * (ny - 1) + 1
        prob, _, _ = timoshenko_problem(nx, ny, "quadratic")
        sol = solve_static(prob, PARAMS)
        assert int(sol.status) == 0
        h = 12.0 / (ny - 1)
        rows.append((h,) + timoshenko_errors(prob, sol, PARAMS, h))
    rows.sort()
    h, el2, een = map(np.array, zip(*rows))
    assert np.all(np.diff(een) > 0) and np.all(np.diff(el2) > 0)  # error falls with h
    # expected p + 1 = 3 in L2 and p = 2 in energy (measured 3.9 and 2.1)
    assert fitted_rate(h, el2) > 2.8
    assert fitted_rate(h, een) > 1.8
    assert een[0] < 4e-3


@pytest.mark.slow
def test_lagrange_and_penalty_agree_on_timoshenko(beam17x5):
    prob_l, _, _, sol_l = beam17x5
    prob_p, _, _ = timoshenko_problem(17, 5, "quadratic", method="penalty")
    par = PARAMS._replace(penalty=1e3)
    sol_p = solve_static(prob_p, par)
    assert int(sol_p.status) == 0
    pts = np.array([[48.0, 0.0], [24.0, 6.0], [36.0, -3.0]])
    ul = make_evaluator(prob_l, pts)(sol_l.u, PARAMS).u
    up = make_evaluator(prob_p, pts)(sol_p.u, par).u
    ue = tb.displacement(beam_of(PARAMS), pts)
    scale = np.abs(ue).max()
    # both are within the discretisation error of the exact solution and of each other
    assert np.abs(ul - ue).max() < 2e-3 * scale
    assert np.abs(up - ue).max() < 2e-3 * scale
    assert np.abs(up - ul).max() < 2e-3 * scale


def test_grad_tip_deflection_and_stress_vs_central_differences(beam17x5):
    prob, nodes, _, _ = beam17x5
    ev = make_evaluator(prob, np.concatenate([TIP, PROBE]))
    x0 = jnp.asarray(prob.nodes)

    def outputs(E, nu, scale, nodes_x):
        p = PARAMS._replace(E=E, nu=nu, load_scale=scale)
        sol = solve_static(prob, p, nodes=nodes_x)
        f = ev(sol.u, p, nodes_x)
        return jnp.stack([f.u[0, 1], f.stress[1, 0]])

    # the differences from eager calls (the problem's jitted assembly, persistently cached,
    # and SuperLU on the host), the Jacobian through the traced solve: one program compiled
    f = outputs
    jac = jax.jit(jax.jacrev(outputs, argnums=(0, 1, 2, 3)))(E_BEAM, NU_BEAM, 1.0, x0)
    base = (E_BEAM, NU_BEAM, 1.0, x0)

    def fd(k, step, node=None, comp=None):
        args_p, args_m = list(base), list(base)
        if node is None:
            args_p[k] = base[k] + step
            args_m[k] = base[k] - step
        else:
            args_p[3] = x0.at[node, comp].add(step)
            args_m[3] = x0.at[node, comp].add(-step)
        return (f(*args_p) - f(*args_m)) / (2 * step)

    out0 = np.abs(np.asarray(f(*base)))
    for k, step in ((0, 1e-6 * E_BEAM), (1, 1e-6), (2, 1e-6)):
        g_fd = np.asarray(fd(k, step))
        g_ad = np.asarray(jac[k]).reshape(2)
        # relative to |g| or, where g ≈ 0 (the stress hardly depends on E: the beam is
        # loaded by a traction), to the natural scale |output| / |parameter|
        natural = out0 / abs(float(base[k]))
        assert np.all(np.abs(g_ad - g_fd) <= 1e-5 * np.maximum(np.abs(g_fd), natural)), \
            (k, g_ad, g_fd)
    # node positions: an interior node near the probe, one near the tip, one on Γ_u.
    # Step 3 mm (h = 3 m): truncation ~(step/h)² ≈ 1e-6 relative, output round-off
    # (~1e-12 relative) / step ≈ 1e-11 m/m. The tip deflection hardly depends on node
    # positions (|g| ~ 1e-7), so, as for E above, errors are measured relative to the
    # largest tested sensitivity or the natural scale |output| / h, whichever is larger.
    g_ad, g_fd = [], []
    for node in (int(np.argmin(np.sum((prob.nodes - [12.0, 3.0]) ** 2, 1))),
                 int(np.argmin(np.sum((prob.nodes - [45.0, 0.0]) ** 2, 1))),
                 int(np.argmin(np.sum((prob.nodes - [0.0, 3.0]) ** 2, 1)))):
        for comp in (0, 1):
            g_fd.append(np.asarray(fd(3, 3e-3, node, comp)))
            g_ad.append(np.asarray(jac[3])[:, node, comp])
    g_ad, g_fd = np.array(g_ad), np.array(g_fd)  # [6 coordinates, 2 outputs]
    natural = out0 / 3.0  # h = 3 m
    err = np.abs(g_ad - g_fd).max(0) / np.maximum(np.abs(g_fd).max(0), natural)
    assert np.all(err < 1e-5), (err, g_ad, g_fd)


def test_bad_params_and_static_input_raise(beam17x5):
    prob, nodes, _, _ = beam17x5
    with pytest.raises(ConfigError) as e:
        solve_static(prob, PARAMS._replace(nu=0.5))
    assert e.value.field == "nu"
    with pytest.raises(ConfigError) as e:
        solve_static(prob, PARAMS._replace(E=0.0))
    assert e.value.field == "E"
    with pytest.raises(ConfigError) as e:
        build_problem(nodes, prob.quad, basis="quartic")
    assert e.value.field == "basis"
    with pytest.raises(ConfigError) as e:
        build_problem(nodes, prob.quad, method="nitsche-ish")
    assert e.value.field == "method"
    with pytest.raises(ConfigError) as e:
        build_problem(nodes, prob.quad, integration="vci")  # needs the body polygon
    assert e.value.field == "body"


def test_default_penalty_close_to_lagrange():
    # the default penalty factor (1e3, chosen by the sweep in docs/validation/bench_efg.md)
    # must not lock the beam: energy error within 25 % of the Lagrange one and probe
    # displacements within 5e-4 (relative) of the Lagrange solution (measured at 85 nodes:
    # 1.68e-2 vs 1.50e-2, 8.9e-5; with the old default 1e7 the 297-node error was 9.4×)
    assert ElasticParams().penalty == 1e3
    prob_p, _, _ = timoshenko_problem(17, 5, "quadratic", method="penalty", order=6)
    prob_l6, _, _ = timoshenko_problem(17, 5, "quadratic", order=6)
    sol_p = solve_static(prob_p, PARAMS)
    sol_l6 = solve_static(prob_l6, PARAMS)
    assert int(sol_p.status) == 0 and int(sol_l6.status) == 0
    e_p = timoshenko_errors(prob_p, sol_p, PARAMS, h=3.0)[1]
    e_l = timoshenko_errors(prob_l6, sol_l6, PARAMS, h=3.0)[1]
    pts = np.array([[48.0, 0.0], [24.0, 6.0], [36.0, -3.0], [12.0, 0.0]])
    ul = make_evaluator(prob_l6, pts)(sol_l6.u, PARAMS).u
    up = make_evaluator(prob_p, pts)(sol_p.u, PARAMS).u
    du = float(np.abs(up - ul).max() / np.abs(ul).max())
    assert e_p < 1.25 * e_l
    assert du < 5e-4


def _default_energy_errors(nys):
    hs, es = [], []
    for ny in nys:
        nx = 4 * (ny - 1) + 1
        prob, _, quad = timoshenko_problem(nx, ny)  # all defaults
        assert quad.group == 36
        sol = solve_static(prob, PARAMS)
        assert int(sol.status) == 0
        h = 12.0 / (ny - 1)
        hs.append(h)
        es.append(timoshenko_errors(prob, sol, PARAMS, h)[1])
    return hs, es


def test_default_settings_converge_at_the_expected_energy_rate():
    """A new user's settings (timoshenko_problem → build_problem and domain_quadrature
    defaults: quadratic basis, its default 6×6 rule) converge in the energy norm at the
    order of the basis (≈ 2). The seed's 4×4 rule, the old default, measured at 85 / 297 /
    1105 nodes: 1.50e-2 / 2.89e-3 / 8.78e-4 (rate 2.05 here, but it stalls next: 6.3e-4
    at 4257 nodes, rate 0.3 — the slow test below); the 1105-node error separates them."""
    from mfjax.efg.quadrature import default_order

    assert default_order("quadratic") == 6
    hs, es = _default_energy_errors((5, 9, 17))
    assert fitted_rate(hs, es) > 1.6
    assert es[-1] < 7e-4  # 6×6: 5.5e-4 (docs/validation.md); 4×4: 8.8e-4


@pytest.mark.slow
def test_default_settings_energy_rate_does_not_stall():
    """The last refinement (1105 → 4257 nodes), where 4×4 gives rate 0.3."""
    hs, es = _default_energy_errors((9, 17, 33))
    assert fitted_rate(hs[1:], es[1:]) > 1.6
