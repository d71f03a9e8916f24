"""Cracked EFG bodies: K from the solved approximation against handbook / exact values,
differentiability of K in load and material, no recompilation when the crack changes, and
the crack-aware node set (faces split, rings off the faces)."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax import efg
from mfjax.fracture import Diffraction, kink_angle, make_cracks, tip_mask
from mfjax.fracture.refinement import distance_to_cracks, refine_tips, split_face_nodes
from mfjax.fracture.tips import evaluate_tips, make_tip_sif
from mfjax.validation.cases import fracture_sif as F
from mfjax.validation.references import cracks as ref


def test_edge_crack_KI_within_one_percent_of_handbook():
    rows = F.edge_crack_rows([0.3], h=F.H_NODE)  # W/20: +0.42 % measured
    assert abs(rows[0]["err"]) < 0.01, rows
    assert abs(rows[0]["KII"]) < 1e-3 * rows[0]["K_ref"]


@pytest.fixture(scope="module")
def inclined30():
    prob, cracks = F.inclined_crack_model(30.0)
    sol = efg.solve_static(prob, F._params())
    return prob, cracks, sol


def test_inclined_crack_mixed_mode_K_and_kink_angle(inclined30):
    prob, cracks, sol = inclined30
    s = evaluate_tips(prob, sol.u, F._params(), cracks, F.R_Q)
    kI, kII = ref.inclined_crack_K(F.SIG, 0.3, np.deg2rad(30.0))
    k0 = F.SIG * np.sqrt(np.pi * 0.3)
    np.testing.assert_allclose(np.asarray(s.K_I)[0], kI, atol=0.01 * k0)
    np.testing.assert_allclose(np.asarray(s.K_II)[0], kII, atol=0.01 * k0)
    th = np.rad2deg(np.asarray(kink_angle(s.K_I, s.K_II)))[0]
    th_ref = np.rad2deg(float(kink_angle(jnp.asarray(kI), jnp.asarray(kII))))
    assert np.all(np.abs(th - th_ref) < 1.0), (th, th_ref)
    # J of the same domain equals (K_I² + K_II²)/E' of the exact K
    Ep = F.E / (1 - F.NU ** 2)
    np.testing.assert_allclose(np.asarray(s.J)[0], (kI ** 2 + kII ** 2) / Ep, rtol=0.01)


@pytest.fixture(scope="module")
def coarse_edge():
    prob, cracks = F.edge_crack_model(0.3, h=0.1)
    sif = make_tip_sif(prob, 0.2)
    traces = []

    # one compiled program for the gradient and the no-recompile tests (compiling is most of
    # their cost): K_I of the crack tip as a function of (E, ν, load scale) and the cracks
    @jax.jit
    def K(v, cr):
        traces.append(1)
        p = efg.ElasticParams(E=v[0], nu=v[1], load_scale=v[2])
        return sif(efg.solve_static(prob, p, aux=cr).u, p, cr).K_I[0, 1]

    return cracks, K, traces


def test_grad_K_wrt_load_E_nu_vs_central_differences(coarse_edge):
    cracks, K, _ = coarse_edge
    v0 = jnp.array([F.E, F.NU, 1.0])
    g = np.asarray(jax.grad(K)(v0, cracks))
    # ν step 1e-4, not 1e-6: K_I changes by only 1.2e-3 K per unit ν, so at 1e-6 the
    # solve's round-off (~1e-14 K) is amplified to 1e-5…2e-5 of the derivative (measured:
    # 8e-6 hand-built, 2.0e-5 from the scene, whose arrays differ in round-off only); at
    # 1e-4 the truncation error is 1.0e-6 and the round-off 1e-7 (both models)
    steps = np.array([1e-6 * F.E, 1e-4, 1e-6])
    fd = np.array([(float(K(v0.at[k].add(steps[k]), cracks))
                    - float(K(v0.at[k].add(-steps[k]), cracks))) / (2 * steps[k])
                   for k in range(3)])
    k0 = float(K(v0, cracks))
    # K_I of a traction-loaded body is linear in the load and independent of E
    np.testing.assert_allclose(g[2], k0, rtol=1e-8)
    assert abs(g[0]) * F.E < 1e-6 * k0 and abs(fd[0]) * F.E < 1e-5 * k0
    assert abs(fd[1]) > 1e-3 * k0  # ν matters (plane strain)
    np.testing.assert_allclose(g[1], fd[1], rtol=1e-5)


def test_grad_K_wrt_crack_length_vs_central_differences():
    # Diffraction makes K continuous in the tip position (visibility jumps where a
    # node–point line sweeps past the tip); it is smooth away from tip positions where such a
    # line passes exactly through the tip — a lattice-symmetric tip (a = 0.3 here) is one,
    # so the tip sits at a generic a = 0.3123 W.
    prob, cracks = F.edge_crack_model(0.3123, h=0.1, modifier=Diffraction(lam=2.0))
    sif = make_tip_sif(prob, 0.2)
    p = F._params()

    def crack(da):
        return cracks._replace(vertices=cracks.vertices.at[0, 1, 0].add(da))

    def K(da):
        cr = crack(da)
        return sif(efg.solve_static(prob, p, aux=cr).u, p, cr).K_I[0, 1]

    g = float(jax.jit(jax.grad(K))(0.0))  # through the traced solve (SuperLU callback)
    # the differences: u from eager solves (the problem's jitted assembly, persistently
    # cached, and SuperLU on the host) and one compiled tip rule, not a second compile of K
    tip_K = jax.jit(lambda u, da: sif(u, p, crack(da)).K_I[0, 1])

    def K_eager(da):
        return float(tip_K(efg.solve_static(prob, p, aux=crack(da)).u, da))

    e = 1e-6
    fd = (K_eager(e) - K_eager(-e)) / (2 * e)
    assert g > 0  # a longer edge crack: larger K_I
    np.testing.assert_allclose(g, fd, rtol=1e-5)


def test_changing_crack_does_not_recompile(coarse_edge):
    cracks, K, traces = coarse_edge
    v0 = jnp.array([F.E, F.NU, 1.0])
    k1 = K(v0, cracks)
    n = len(traces)
    longer = cracks._replace(vertices=cracks.vertices.at[0, 1, 0].add(0.02))
    k2 = K(v0, longer)
    assert len(traces) == n  # a new crack geometry is not traced again
    assert float(k2) > float(k1)  # a longer edge crack has a larger K_I


def test_crack_face_nodes_are_split_and_rings_avoid_faces():
    cr = make_cracks([np.array([[0.0, 0.0], [0.5, 0.0]])], tips=[(False, True)])
    x = efg.lattice_nodes(efg.rectangle((0, -0.5), (1, 0.5)), 0.05).x
    assert np.sum(distance_to_cracks(x, cr)[0] < 1e-12) > 0  # the lattice has nodes on it
    y = split_face_nodes(x, cr, 0.05)
    d, n = distance_to_cracks(y, cr)
    assert d.min() > 1e-6 and len(y) == len(x) + np.sum(distance_to_cracks(x, cr)[0] < 1e-12)
    z = refine_tips(x, cr, 0.05, 0.01, 3, 16, polygon=efg.rectangle((0, -0.5), (1, 0.5)))
    near = np.linalg.norm(z - [0.5, 0.0], axis=1) < 0.035
    assert near.sum() == 48 and distance_to_cracks(z, cr)[0].min() > 1e-6
    assert bool(np.asarray(tip_mask(cr))[0, 1])


@pytest.mark.parametrize("aw, h", [(0.3, 0.1), (0.6, 0.05)])
def test_edge_crack_case_runs_the_shipped_scene(aw, h):
    # the edge_crack case's model is the shipped scene edge_crack_plate.toml with only
    # geometry, h and constants overridden (F.edge_crack_scene): the same problem as a
    # hand-built strip (nodes, quadrature, loads, supports, crack). Tip disc: the hand-built
    # min(3, a/h - 2), the scene's "auto" min(3, d/h - 2), d the tip's distance to the
    # nearest edge: the same at the validated W/20 and W/40 for a/W = 0.2 ... 0.6 and for
    # a/W <= 0.5 at W/10
    from mfjax.fracture.model import TipRefinement, cracked_problem

    from efg_compare import assert_same_problem

    prob, cracks = F.edge_crack_model(aw, h=h)
    poly = efg.rectangle((0.0, -F.H), (F.W, F.H))
    cr = make_cracks([np.array([[-0.01 * F.W, 0.0], [aw * F.W, 0.0]])], tips=[(False, True)])
    top = efg.Traction(np.array([[F.W, F.H], [0.0, F.H]]),
                       value=lambda x, p: jnp.array([0.0, F.SIG]), ds=h)
    bot = efg.Traction(np.array([[0.0, -F.H], [F.W, -F.H]]),
                       value=lambda x, p: jnp.array([0.0, -F.SIG]), ds=h)
    sup = [efg.PointSupport((F.W, F.H), "xy"), efg.PointSupport((F.W, -F.H), "x")]
    ref_ = TipRefinement(radius=min(3.0, aw * F.W / h - 2.0))
    hand, _, _ = cracked_problem(poly, cr, h, [top, bot], sup, plane=F.PLANE, refinement=ref_)
    # (round-off only: the disc radius 1 h is max(1, 0.3/0.1 − 2) in the scene)
    # the same crack (the scene pads to the growth capacity only: 2 vertices, not 34)
    np.testing.assert_array_equal(np.asarray(cracks.n_vertices), np.asarray(cr.n_vertices))
    assert_same_problem(prob, hand, cracks, cr, F._params())
