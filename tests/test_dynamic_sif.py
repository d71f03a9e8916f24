"""The body-force, inertia and loaded-face terms of the interaction integral on cracked EFG
bodies (``make_tip_sif(..., body_force=…, face_pressure=…)``, ``sif(..., accel=…)``).

References:
- body force: the single-edge-cracked strip (W = 1, half-length H = 2 W, a/W = 0.5)
  under b = ρ(−a_h, −g) (self-weight and a pseudo-static horizontal acceleration, the
  dam's load), hanging from its top end (traction 2ρgH there, the bottom free) with the
  traction ρ a_h W on its right edge. The uncracked field σ_yy = ρg(y + H), σ_xx = ρ a_h x,
  σ_xy = 0 is exact; on the crack line it leaves the traction σ_yy = ρgH, uniform in x,
  so by superposition K_I = ρgH √(πa) F(a/W), Tada's F of the strip in tension (0.5 %);
  the horizontal part adds nothing to K but (u^aux_1,1 being even in x2 for mode I) all
  of the domain term: the static form drifts with the disc radius. (For b ⊥ crack the
  term vanishes by symmetry, for K_I.)
- dynamics: Freund's semi-infinite crack under a suddenly applied face pressure σ0,
  K_I(t) = 2σ0/(1 − ν) √(c_d t (1 − 2ν)/π) (Freund 1990 §2.5), in the plate of
  ``scripts/dynamic_sif.py`` before the boundary waves reach the tip.
"""
import sys
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.errors import ConfigError

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "scripts"))
import dynamic_sif as D  # noqa: E402

W, H, AW, RHO, GRAV, AH = 1.0, 2.0, 0.5, 2400.0, 9.81, 3 * 9.81
E, NU = 30.0e9, 0.2


def _hanging_strip(h):
    from mfjax.efg import ElasticParams, PointSupport, Traction, rectangle
    from mfjax.fracture import make_cracks
    from mfjax.fracture.model import cracked_problem

    poly = rectangle((0.0, -H), (W, H))
    cracks = make_cracks([[[-0.01 * W, 0.0], [AW * W, 0.0]]], tips=[(False, True)])
    # ds: a Traction without it gets one Gauss segment per polyline edge
    top = Traction(np.array([[W, H], [0.0, H]]), value=lambda x, p: jnp.array(
        [0.0, 2.0 * p.rho * p.g * H]), ds=h / 4)
    right = Traction(np.array([[W, -H], [W, H]]), value=lambda x, p: jnp.array(
        [p.rho * p.a_h * W, 0.0]), ds=h / 4)
    sup = [PointSupport((W, H), "xy"), PointSupport((W, -H), "x")]
    prob, _, _ = cracked_problem(poly, cracks, h, [top, right], sup, plane="strain",
                                 body_force=True)
    return prob, cracks, ElasticParams(E=E, nu=NU, rho=RHO, g=GRAV, a_h=AH), poly


@pytest.fixture(scope="module")
def strip():
    from mfjax.efg import solve_static
    from mfjax.errors import raise_on_failure

    prob, cracks, p, poly = _hanging_strip(W / 20)
    sol = solve_static(prob, p)
    raise_on_failure(sol.status, detail="hanging strip")
    return prob, cracks, p, sol.u


# measured 2026-12-18 (h = W/20, discs 0.1, 0.2, 0.3 m): full load, K_I/K_ref − 1 =
# +0.0098, +0.0120, +0.0135 with the term (the same as under gravity alone, whose domain
# term vanishes by symmetry), +0.0085, +0.0082, +0.0064 without; the a_h part alone
# (K = 0 exactly): K/(ρ a_h W √(πa)) = +2e-4 with the term, −0.0023, −0.0070, −0.0131
# without (drifting with the radius). Slow (a 2000-node solve); the term itself is checked
# on exact fields in the default run (tests/test_sif_body_force.py)
@pytest.mark.slow
def test_body_force_edge_crack_vs_tada(strip):
    from mfjax.efg import solve_static
    from mfjax.fracture.tips import evaluate_tips
    from mfjax.validation.references.cracks import edge_crack_F

    prob, cracks, p, u = strip
    K_ref = RHO * GRAV * H * np.sqrt(np.pi * AW * W) * float(edge_crack_F(AW))
    p_h = p._replace(g=0.0)  # the horizontal part alone: K_I = 0, K_II = 0 exactly
    u_h = solve_static(prob, p_h).u
    scale = RHO * AH * W * np.sqrt(np.pi * AW * W)
    e, e0, kh, kh0 = [], [], [], []
    for r in (0.1, 0.2, 0.3):
        e.append(float(evaluate_tips(prob, u, p, cracks, r, body_force=True).K_I[0, 1]))
        e0.append(float(evaluate_tips(prob, u, p, cracks, r).K_I[0, 1]))
        kh.append(float(evaluate_tips(prob, u_h, p_h, cracks, r, body_force=True).K_I[0, 1]))
        kh0.append(float(evaluate_tips(prob, u_h, p_h, cracks, r).K_I[0, 1]))
    e, e0 = np.asarray(e) / K_ref - 1, np.asarray(e0) / K_ref - 1
    kh, kh0 = np.asarray(kh) / scale, np.asarray(kh0) / scale
    print("full load, K/K_ref - 1: with the term", e, "static form", e0)
    print("a_h part, K/(rho a_h W sqrt(pi a)): with the term", kh, "static form", kh0)
    # Tada's 0.5 % plus the discretisation's (+1.0..1.3 % at W/20 in tension, edge_crack)
    assert np.all(np.abs(e) <= 0.02), e
    assert np.ptp(e) <= 0.005, e
    # the part whose K is 0: zero with the term at every radius, drifting without
    assert np.all(np.abs(kh) <= 1e-3), kh
    assert abs(kh0[-1]) >= 5e-3 and abs(kh0[0]) < abs(kh0[1]) < abs(kh0[2]), kh0


@pytest.mark.slow
def test_body_force_options(strip):
    from mfjax.fracture.tips import make_tip_sif

    prob, cracks, p, u = strip
    with pytest.raises(ConfigError, match="body_force"):
        make_tip_sif(prob, 0.1, body_force="yes")
    with pytest.raises(ConfigError, match="face_pressure"):
        make_tip_sif(prob, 0.1, face_pressure=1.0)
    # the problem's body force and the same function passed in agree
    from mfjax.efg.problem import gravity_body_force
    a = make_tip_sif(prob, 0.15, body_force=True)(u, p, cracks)
    b = make_tip_sif(prob, 0.15, body_force=gravity_body_force)(u, p, cracks)
    np.testing.assert_array_equal(np.asarray(a.K_I), np.asarray(b.K_I))
    # a uniform acceleration ü = (a_h, g) and no body force: b = ρ(−a_h, −g) (d'Alembert)
    from mfjax.efg import ElasticParams
    acc = jnp.broadcast_to(jnp.array([AH, GRAV]), u.shape)
    c = make_tip_sif(prob, 0.15)(u, p, cracks, accel=acc)
    np.testing.assert_allclose(np.asarray(c.K_I), np.asarray(a.K_I), rtol=1e-6)
    assert isinstance(p, ElasticParams)


@pytest.fixture(scope="module")
def freund_coarse():
    return D.build(D.A / 10)


@pytest.fixture(scope="module")
def freund_history(freund_coarse):
    # one Newmark run (h = a/10, Δt = h/c_d, generalized α) for both tests below: D.run is
    # D.simulate + D.tip_history, and the gradient test reads the states of the same run
    return D.simulate(freund_coarse, D.A / 10, 1.0, "galpha:0.5")


def test_freund_coarse(freund_coarse, freund_history):
    """h = a/10, Δt = h/c_d, generalized α (ρ∞ = 0.5), disc 0.25 a: K_I(t) within 7 % of
    Freund over 0.3 ≤ c_d t/a ≤ 0.9 (measured 4.9 %); the same solution without the
    inertia term is 17 % off (a missing term or a wrong factor fails)."""
    ts, us, acs, _ = freund_history
    res = D.tip_history(freund_coarse, ts, us, acs, 0.25, n_out=10)
    err, bias = D.window_error(res, 0.3, 0.9)
    err0, _ = D.window_error(res, 0.3, 0.9, "K_static")
    print(f"max err {err:.4f}, mean {bias:+.4f}; static form {err0:.4f}")
    assert err <= 0.07 and abs(bias) <= 0.03, (err, bias)
    assert err0 >= 0.1, err0


def test_freund_sif_gradient_vs_fd(freund_coarse, freund_history):
    """d K_I / dθ through the new inputs (θ scales ρ via params, the acceleration field
    and the face pressure) — autodiff vs central differences (float64)."""
    from mfjax.fracture.tips import make_tip_sif

    prob, cracks, params = freund_coarse[:3]
    ts, us, acs, _ = freund_history
    # c_d t = 0.3 a: the inertia term is 13 % of K there (0.7 a: ≈ 0)
    u, acc = us[2].reshape(-1, 2), acs[2].reshape(-1, 2)
    sif = make_tip_sif(prob, 0.25, face_pressure=lambda x, p: p.load_scale * D.SIG0)

    @jax.jit
    def K(th):
        p = params._replace(rho=params.rho * th[0], load_scale=th[1], E=params.E * th[2])
        return sif(u, p, cracks, accel=th[3] * acc).K_I[0, 1]

    x0 = jnp.array([1.1, 0.9, 1.05, 0.95])
    gr = np.asarray(jax.grad(K)(x0))
    for k in range(4):
        e = jnp.zeros(4).at[k].set(1e-5)
        fd = float(K(x0 + e) - K(x0 - e)) / 2e-5
        np.testing.assert_allclose(gr[k], fd, rtol=1e-6, atol=1e-9 * abs(float(K(x0))))
    assert abs(gr[0]) > 1e-3 * abs(float(K(x0)))  # the inertia term matters here


@pytest.mark.slow
def test_freund_finer():
    """h = a/20, Δt = h/(2 c_d): within 3 % over the window (measured 2026-12-18: max
    1.57 %, mean −0.13 %; without the inertia term 7.7 %; docs/validation/dynamic_sif.md)."""
    res = D.run(D.A / 20, 0.5, 0.2, "galpha:0.5", n_out=24)
    err, bias = D.window_error(res, 0.3, 0.9)
    err0, _ = D.window_error(res, 0.3, 0.9, "K_static")
    print(f"max err {err:.4f}, mean {bias:+.4f}; static form {err0:.4f}")
    assert err <= 0.03 and abs(bias) <= 0.01, (err, bias)
    assert err0 >= 0.05, err0  # 5× the error with the term
