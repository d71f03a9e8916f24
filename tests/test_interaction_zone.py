"""The interaction-zone coupling variant (seed §5.2, 5.8–5.10; mfjax.coupling.interaction).

Fast: the pressure read-out 5.10 on a fluid lattice (a uniform field is read exactly with the
Shepard normalisation, the plain sum reads it times the filled fraction of the support; a
hydrostatic field is exact by symmetry in the bulk) and the moving virtual line (4.28).
Slow: the small coupled case against the hybrid variant (same scene, same cycles).
"""
from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from mfjax.errors import ConfigError
from mfjax.scenes import load_scene

DX = 10.0 / 33.0
SMALL = {"resolution.dx": 0.5, "solid.h": 1.0, "time.t_end": 0.04,
         "physics.body.amplitude": [5.0, 0.0]}


def _zone(dx=DX):
    from mfjax.coupling.interaction import InteractionZone
    from mfjax.kernels import get_kernel

    return InteractionZone(vertices=np.array([[0.0, 0.0], [0.0, 12.0]]),
                           vertex_kinematics=None, face_points=np.zeros((1, 2)),
                           offsets=np.zeros((1, 2)), point_kinematics=None, width=dx,
                           kernel=get_kernel("wendland_c2", 2), h=2.6 * dx,
                           normal=np.array([-1.0, 0.0]), order=np.array([0, 1]))


def _lattice(dx=DX, H=10.0):
    """Fluid columns at x = −dx, −2dx, … (the scene's lattice after the zone's dx/2 shift),
    rows at dx/2 … H − dx/2."""
    xs = -dx * np.arange(1, 25)
    ys = dx * (np.arange(int(round(H / dx))) + 0.5)
    g = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
    return g, np.full(len(g), 1000.0 * dx * dx), np.full(len(g), 1000.0)


def test_5_10_reads_a_uniform_field_exactly_with_shepard_and_the_filled_fraction_without():
    from mfjax.coupling.interaction import make_izone_sampler

    x, m, rho = _lattice()
    pts = np.c_[np.full(5, -DX), np.linspace(2.0, 8.0, 5)]  # the sampling line, bulk heights
    p = np.full(len(x), 5.0e4)
    valid = jnp.ones(len(x), bool)
    args = (jnp.asarray(pts), jnp.asarray(x), jnp.asarray(m), jnp.asarray(rho), jnp.asarray(p), valid)
    val, wet, c = make_izone_sampler(_zone(), shepard=True)(*args)
    np.testing.assert_allclose(np.asarray(val), 5.0e4, rtol=1e-12)
    raw, _, c2 = make_izone_sampler(_zone(), shepard=False)(*args)
    np.testing.assert_allclose(np.asarray(raw), 5.0e4 * np.asarray(c2), rtol=1e-12)
    # the support is cut by the zone on the face side: the plain 5.10 reads 0.79 of p there
    # (measured), the deficiency the Shepard division removes
    assert np.all(wet) and np.all((np.asarray(c) > 0.75) & (np.asarray(c) < 0.85))
    # a fluid-only mask: wall rows (valid False) do not count (5.10: "ausschließlich")
    half = jnp.asarray(np.arange(len(x)) % 2 == 0)
    v3, _, _ = make_izone_sampler(_zone())(*args[:5], half)
    np.testing.assert_allclose(np.asarray(v3), 5.0e4, rtol=1e-12)


def test_wall_sums_tend_to_the_continuum_behind_the_edge():
    """With many lattice points per support (dx → 0 at fixed h) the virtual lattice's sum
    becomes the continuum integral over the empty plane behind the edge: far above the bed
    −S_n → the marginal kernel W̄(s) = ∫ W(√(s² + η²)) dη (fine trapezoid), ∫_0^∞ W̄ ds = 1/2
    (half the kernel's mass), S_t → 0 and M → −½ diag(1, 1) at the edge (∫ x ⊗ ∇W = −I)."""
    from mfjax.coupling.interaction import wall_sums

    iz = _zone()
    s = np.linspace(0.0, 1.05 * iz.h, 43)
    ws = wall_sums(iz.kernel, iz.h, iz.h / 60.0, jnp.asarray(s), jnp.full(s.shape, 5.0))
    eta = np.linspace(-iz.h, iz.h, 20001)
    ref = np.trapezoid(np.asarray(iz.kernel.w(jnp.sqrt(s[:, None] ** 2 + eta[None] ** 2), iz.h)),
                       eta, axis=1)
    np.testing.assert_allclose(-np.asarray(ws.S_n), ref, atol=2e-3 * ref.max())
    assert abs(np.trapezoid(ref, s) - 0.5) < 1e-4
    assert np.abs(np.asarray(ws.S_t)).max() < 1e-3 * ref.max()
    np.testing.assert_allclose([float(ws.M_nn[0]), float(ws.M_tt[0])], [-0.5, -0.5], atol=5e-3)


@pytest.mark.slow  # 112 s on the loaded 2-core machine (eager float64 lattice sums)
def test_wall_term_completes_the_kernel_sum_at_the_line_and_the_corner():
    """The missing-support term is the fluid's lattice continued behind its edge (dx/2 from
    the line) and above the bed: at the scene's first fluid columns next to the line, in
    the bulk and at the bed corner (the bed's wall rows below, y < 0, also under the zone
    and the solid), Σ_j V_j ∇_i W_ij over fluid and bed plus S vanishes and dx² Σ F x_ij ⊗
    x_ij plus M is the full lattice's −I (what Adami's extrapolated pressure needs), to
    1e-6 of the term (without it the sum next to the line is the whole S: the layer's
    cause); the continuum integral behind the edge would leave +2.5 % / −39 % of it at the
    first and second column."""
    from mfjax.coupling.interaction import wall_sums

    dx = DX
    iz = _zone(dx)
    n_hat, t_hat = np.array([-1.0, 0.0]), np.array([0.0, 1.0])
    g = dx * np.arange(-12, 13)

    def lattice_sums(xi, behind=False):
        X, Y = np.meshgrid(xi[0] + g, xi[1] + g)  # the lattice through xi
        P = np.stack([X.ravel(), Y.ravel()], 1)
        q = (P[:, 0] > -0.5 * dx) & (P[:, 1] > 0)  # behind the edge, above the bed
        dd = xi[None] - P[q if behind else ~q]
        r = np.linalg.norm(dd, axis=1)
        F = np.where(r > 0, np.asarray(iz.kernel.f_ij(jnp.asarray(np.where(r > 0, r, 1.0)),
                                                      iz.h)), 0.0)
        return dx * dx * (F[:, None] * dd).sum(0), dx * dx * np.einsum("k,ki,kj->ij", F, dd, dd)

    R = np.stack([n_hat, t_hat])  # rows: the face frame
    s1 = -float(wall_sums(iz.kernel, iz.h, dx, jnp.asarray(0.5 * dx), jnp.asarray(5.0)).S_n)
    assert s1 > 1.0 / iz.h  # the term is not small where it acts
    I_full = lattice_sums(np.array([-12 * dx, 5.0]))[1]  # the bulk's full lattice
    ky = [(k, y) for k in range(1, 5)
          for y in (0.5 * dx, 1.5 * dx, 2.5 * dx, 5.0)]  # rows at (r + ½) dx: 5 m = 16.5 dx
    W = wall_sums(iz.kernel, iz.h, dx, jnp.asarray([k * dx - 0.5 * dx for k, _ in ky]),
                  jnp.asarray([y for _, y in ky]))
    W = [np.asarray(v) for v in W]
    for n, (k, y) in enumerate(ky):
        if True:
            xi = np.array([-k * dx, y])
            S = np.array([W[0][n], W[1][n]]) @ R
            M = R.T @ np.array([[W[2][n], W[3][n]], [W[3][n], W[4][n]]]) @ R
            Sl, Ml = lattice_sums(xi)
            np.testing.assert_allclose(Sl + S, 0.0, atol=1e-6 * s1)
            np.testing.assert_allclose(Ml + M, I_full, atol=1e-6)
            np.testing.assert_allclose(S, lattice_sums(xi, behind=True)[0], atol=1e-6 * s1)
    c_n = -np.asarray(wall_sums(iz.kernel, iz.h, dx / 48, jnp.asarray([0.5 * dx, 1.5 * dx]),
                                jnp.asarray([5.0, 5.0])).S_n)
    l_n = [-lattice_sums(np.array([-k * dx, 5.0]))[0][0] for k in (1, 2)]
    np.testing.assert_allclose(np.array(l_n) / np.array(c_n) - 1, [0.025, -0.389], atol=0.01)


def test_wall_accel_hydrostatic_first_column_as_the_bulk_and_no_water_above_the_surface():
    """In a hydrostatic field p = ρ g (H − y) (plus a body acceleration along the face
    normal, the earthquake's) the pressure acceleration of the first columns — the fluid
    lattice's sum plus the wall term with Adami's extrapolated pressure — is the bulk's to
    1e-6 (the lattice's own gradient, not ρ g exactly: its second moment is 0.974 at h =
    2.6 dx); above the water next to the face no virtual water pushes down (the virtual
    points end with their extrapolated pressure)."""
    from mfjax.coupling.interaction import wall_accel

    dx, H, rho0 = DX, 10.0, 1000.0
    iz = _zone(dx)
    g = np.array([-5.0, -9.81])  # gravity + a body acceleration toward the face (−n̂)
    V = jnp.array([[0.0, 12.0], [0.0, 0.0]])
    z = jnp.zeros_like(V)
    q = g  # face at rest
    gd = dx * np.arange(-12, 13)

    def p_of(P):  # the exact linear field of the momentum balance, −∇p/ρ + q = 0
        return rho0 * (-q[1]) * (H - P[:, 1]) + rho0 * (-q[0]) * (-P[:, 0])

    def sph_accel(xi):
        X, Y = np.meshgrid(xi[0] + gd, xi[1] + gd)
        P = np.stack([X.ravel(), Y.ravel()], 1)
        P = P[(P[:, 0] < -0.5 * dx) & (P[:, 1] > 0) & (P[:, 1] < H)]  # fluid rows only
        dd = xi[None] - P
        r = np.linalg.norm(dd, axis=1)
        F = np.where(r > 0, np.asarray(iz.kernel.f_ij(jnp.asarray(np.where(r > 0, r, 1.0)),
                                                      iz.h)), 0.0)
        pi, pj = p_of(xi[None])[0], p_of(P)
        fl = -(dx * dx / rho0) * ((pi + pj)[:, None] * F[:, None] * dd).sum(0)
        wa = np.asarray(wall_accel(iz, jnp.asarray(xi[None]), jnp.asarray([pi]),
                                   jnp.asarray([rho0]), jnp.asarray(g), V, z, z))[0]
        return fl, wa

    bulk = sum(sph_accel(np.array([-12 * dx, 5.0])))
    for k in (1, 2, 3):
        for y in (10.5 * dx, 5.0, 22.5 * dx, 5.0 + 0.37 * dx):  # rows, and off the rows
            fl, wa = sph_accel(np.array([-k * dx, y]))
            assert np.abs(wa).max() > 1.0 if k == 1 else True  # the term acts
            np.testing.assert_allclose(fl + wa, bulk, atol=1e-6 * 9.81)
    # above the water (gravity only): the top particle of the first column, dx/2 below the
    # surface, gets the virtual lattice behind the edge filled up to the surface only —
    # the sum over those points with the hydrostatic pressure — not virtual water above
    top = np.array([-dx, H - 0.5 * dx])
    g0 = np.array([0.0, -9.81])
    X, Y = np.meshgrid(top[0] + gd, top[1] + gd)
    P = np.stack([X.ravel(), Y.ravel()], 1)
    P = P[(P[:, 0] > -0.5 * dx) & (P[:, 1] > 0) & (P[:, 1] < H)]
    dd = top[None] - P
    r = np.linalg.norm(dd, axis=1)
    F = np.asarray(iz.kernel.f_ij(jnp.asarray(r), iz.h))
    pp = rho0 * 9.81 * (H - np.concatenate([top[None], P])[:, 1])
    want = -(dx * dx / rho0) * ((pp[0] + pp[1:])[:, None] * F[:, None] * dd).sum(0)
    got = np.asarray(wall_accel(iz, jnp.asarray(top[None]), jnp.asarray(pp[:1]),
                                jnp.asarray([rho0]), jnp.asarray(g0), V, z, z))[0]
    np.testing.assert_allclose(got, want, atol=1e-6 * np.abs(want).max())
    assert np.abs(want).max() > 1.0


def _gauss_line(H=12.0, ds=0.5):
    """4-point Gauss points [nq, 2] and weights on the face x = 0, y in [0, H]."""
    xg, wg = np.polynomial.legendre.leggauss(4)
    lo = np.arange(0.0, H, ds)
    y = (lo[:, None] + 0.5 * ds * (xg[None] + 1)).ravel()
    return np.c_[np.zeros_like(y), y], np.tile(0.5 * ds * wg, len(lo))


def _pressure_field(x, q, H=10.0, rho0=1000.0):
    """p of −∇p/ρ + q = 0, p = 0 at (0, H) (hydrostatic plus a body acceleration)."""
    return rho0 * (-q[1]) * (H - x[:, 1]) + rho0 * (-q[0]) * (-x[:, 0])


def test_line_load_is_the_reaction_pair_by_pair_with_its_moment():
    """line_load hands the solid exactly what the line terms do to the fluid: Σ_q F_q =
    −Σ_i m_i (a_LJ,i + a_wall,i) (computed here from lines_accel and wall_accel) to
    round-off, with the first moment about the foot of the line of the pair forces where
    they act (the hat split between Gauss points keeps it), and a particle's load only on
    Gauss points within its kernel support of it (the wall term's reach)."""
    from mfjax.coupling.interaction import _wall_pairs, line_load, wall_accel
    from mfjax.sph.physics.repulsion import lines_accel

    import jax

    iz = _zone()
    x, m, rho = _lattice()
    near = x[:, 0] > -2.0 * iz.h  # the columns the wall term reaches (and two more)
    x, m, rho = x[near].copy(), m[near], rho[near]
    x[np.isclose(x[:, 0], -DX), 0] = -0.9 * DX  # the first column inside r0: the repulsion acts
    g = np.array([-5.0, -9.81])
    pres = _pressure_field(x, g)
    V = jnp.asarray(iz.vertices)  # the line at rest, bottom to top (iz.order)
    z = jnp.zeros_like(V)
    D, r0 = 196.2, DX
    gp, _ = _gauss_line()
    args = (jnp.asarray(x), jnp.asarray(m), jnp.asarray(pres), jnp.asarray(rho), jnp.asarray(g),
            V, z, z, D, r0)
    load = jax.jit(lambda *a: line_load(iz, gp, jnp.asarray(gp), *a))
    Fq, F = load(*args)
    Fq, F = np.asarray(Fq), np.asarray(F)
    a = np.asarray(jax.jit(lambda y: lines_accel(y, V[:-1], V[1:], D, r0))(jnp.asarray(x)))
    a_lj = a.copy()
    a = a + np.asarray(jax.jit(lambda *b: wall_accel(iz, *b, V, z, z))(
        jnp.asarray(x), jnp.asarray(pres), jnp.asarray(rho), jnp.asarray(g)))
    want = -(m[:, None] * a).sum(0)
    assert np.abs(a_lj).max() > 1.0 and want[0] > 1e5  # both terms act; the load presses the face
    tol = 1e-12 * np.abs(want).max()  # round-off of the sums (F_y is 3e-6 of F_x here)
    np.testing.assert_allclose(F, want, rtol=0, atol=tol)
    np.testing.assert_allclose(Fq.sum(0), want, rtol=0, atol=tol)
    an, at, tj, _, _ = (np.asarray(v) for v in jax.jit(lambda *b: _wall_pairs(iz, *b, V, z, z))(
        jnp.asarray(x), jnp.asarray(pres), jnp.asarray(rho), jnp.asarray(g)))
    # Σ F_x t: the repulsion at the foot, the pair force −m a_ij (n̂ = −x̂) at t_j
    mom = -(m * a_lj[:, 0] * x[:, 1]).sum() + (m[:, None, None] * an * tj).sum()
    np.testing.assert_allclose((Fq[:, 0] * gp[:, 1]).sum(), mom, rtol=1e-10)
    # one particle at 5 m: its load stays within its support h of it
    one = np.abs(x[:, 1] - 5.0).argmin()
    sel = np.zeros(len(x))
    sel[np.nonzero(np.isclose(x[:, 1], x[one, 1]) & np.isclose(x[:, 0], -2 * DX))[0]] = 1.0
    Fq1 = np.asarray(load(args[0], jnp.asarray(m * sel), *args[2:])[0])
    hit = np.abs(Fq1[:, 0]) > 0
    assert hit.sum() >= 4 and np.all(np.abs(gp[hit, 1] - x[one, 1]) < iz.h + 0.5)


def test_nodal_forces_keep_resultant_and_moment_and_match_the_traction():
    """nodal_forces (f_I = Σ_q Φ_I(x_q) F_q): Σ_I f_I = Σ_q F_q and Σ_I x_I × f_I = Σ_q x_q ×
    F_q (partition of unity and linear reproduction of the MLS shape functions), and for
    F_q = w_q (−p_q n_q) the pressure traction of 5.9 (traction_force) exactly."""
    from mfjax.coupling import build_wetted_face, traction_force
    from mfjax.coupling.interaction import nodal_forces
    from mfjax.efg import Dirichlet, build_problem, domain_quadrature, lattice_nodes

    dam = np.array([[0.0, 0.0], [3.0, 0.0], [1.2, 4.0], [0.4, 4.0], [0.0, 2.0]])
    nodes = lattice_nodes(dam, 0.25, perturb=0.2, seed=1)
    prob = build_problem(nodes, domain_quadrature(dam, 0.25, basis="linear"), [],
                         [Dirichlet(np.array([[0.0, 0.0], [3.0, 0.0]]), "xy")], basis="linear")
    face = build_wetted_face(prob, np.array([[0.0, 0.0], [0.0, 2.0]]), dam)
    rng = np.random.default_rng(3)
    Fq = rng.normal(size=(face.n_points, 2)) * 1e3
    f = np.asarray(nodal_forces(face, jnp.asarray(Fq))).reshape(-1, 2)
    xn, xq = np.asarray(prob.nodes), np.asarray(face.points)
    np.testing.assert_allclose(f.sum(0), Fq.sum(0), rtol=1e-11, atol=1e-9)
    cross = lambda r, F: r[:, 0] * F[:, 1] - r[:, 1] * F[:, 0]  # noqa: E731
    np.testing.assert_allclose(cross(xn, f).sum(), cross(xq, Fq).sum(), rtol=1e-10, atol=1e-8)
    p = 1000.0 * 9.81 * (2.0 - xq[:, 1])
    Fp = np.asarray(face.weights)[:, None] * (-p[:, None] * np.asarray(face.normals))
    np.testing.assert_allclose(np.asarray(nodal_forces(face, jnp.asarray(Fp))),
                               np.asarray(traction_force(face, jnp.asarray(p))), rtol=1e-12,
                               atol=1e-9)


def test_adami_read_out_at_the_edge_is_exact_for_the_momentum_balance_gradient():
    """The face read-out (make_izone_sampler with q): at the fluid's edge (dx/2 from the
    line) a field whose gradient is ρ q (hydrostatic plus a body acceleration toward the
    face) is read exactly in the bulk, at the bed corner and dx/2 below the surface, where
    the Shepard sum alone (the one-sided support) misses it by the centroid's offset."""
    from mfjax.coupling.interaction import make_izone_sampler

    x, m, rho = _lattice()
    q = np.array([-5.0, -9.81])
    p = _pressure_field(x, q)
    ys = np.array([0.5 * DX, 3.3, 16.5 * DX, 10.0 - 0.5 * DX])
    pts = np.c_[np.full(len(ys), -0.5 * DX), ys]
    args = (jnp.asarray(pts), jnp.asarray(x), jnp.asarray(m), jnp.asarray(rho), jnp.asarray(p),
            jnp.ones(len(x), bool))
    sample = make_izone_sampler(_zone())
    val, wet, _ = sample(*args, jnp.asarray(np.tile(q, (len(ys), 1))))
    exact = _pressure_field(pts, q)
    assert np.all(np.asarray(wet))
    np.testing.assert_allclose(np.asarray(val), exact, rtol=1e-10)
    plain = np.asarray(sample(*args)[0])
    # in the bulk the one-sided Shepard sum reads the field at its support's centroid,
    # 0.62 dx inside the edge (measured): what the previous read-out (5.10 at dx, carried
    # dx/2) missed of the face-normal gradient
    off = (plain - exact)[1:3] / (1000.0 * 5.0 * DX)
    assert np.all((off > 0.55) & (off < 0.7)), off


def test_5_10_hydrostatic_profile_bulk_exact_surface_biased():
    """p = ρ g (H − y): in the bulk the lattice is symmetric in y about each point, so the
    Shepard estimate is exact; within the support h = 2.6 dx of the surface it reads the
    pressure at the centroid of the cut support (too high) and the plain sum too low."""
    from mfjax.coupling.interaction import make_izone_sampler

    x, m, rho = _lattice()
    p = 1000.0 * 9.81 * (10.0 - x[:, 1])
    ys = np.array([10.5 * DX, 16.5 * DX, 9.9])  # two lattice rows (symmetric), the surface
    pts = np.c_[np.full(3, -DX), ys]
    args = (jnp.asarray(pts), jnp.asarray(x), jnp.asarray(m), jnp.asarray(rho), jnp.asarray(p),
            jnp.ones(len(x), bool))
    val = np.asarray(make_izone_sampler(_zone())(*args)[0])
    raw = np.asarray(make_izone_sampler(_zone(), shepard=False)(*args)[0])
    exact = 1000.0 * 9.81 * (10.0 - ys)
    np.testing.assert_allclose(val[:2], exact[:2], rtol=1e-9)
    assert val[2] > exact[2] and raw[2] < val[2]


def test_moving_line_repulsion():
    """4.28 from a segment: D[(r0/r)¹² − (r0/r)⁴]/r along the normal inside r0, 0 beyond
    r0 and where the foot is off the segment; the coupled line term evaluates the segment
    at V0 + Vv τ + Va τ²/2."""
    from mfjax.coupling.interaction import _line_terms
    from mfjax.sph.physics import Particle
    from mfjax.sph.physics.repulsion import lines_accel

    D, r0 = 196.2, 0.3
    a = jnp.array([[0.0, 0.0]])
    b = jnp.array([[0.0, 10.0]])
    x = jnp.array([[-0.15, 5.0], [-0.3, 5.0], [-0.45, 5.0], [-0.1, 10.5], [0.1, 2.0]])
    acc = np.asarray(lines_accel(x, a, b, D, r0))
    q = 2.0
    np.testing.assert_allclose(acc[0], [-D * (q ** 12 - q ** 4) / 0.15, 0.0], rtol=1e-12)
    assert np.all(acc[1:4] == 0.0)
    assert acc[4, 0] > 0  # the other side is pushed the other way
    V0 = jnp.array([[0.0, 0.0], [0.0, 10.0]])
    Vv = jnp.array([[0.0, 0.0], [0.4, 0.0]])  # the top moves: a rotating face
    Va = jnp.array([[0.0, 0.0], [2.0, 0.0]])
    tau = 0.05
    term = _line_terms(_zone(), V0, Vv, Va, jnp.asarray(1.0))[0]
    I = Particle(x, jnp.zeros_like(x), jnp.ones(5), jnp.asarray(1.0 + tau), jnp.zeros(2))
    V = V0 + tau * Vv + 0.5 * tau ** 2 * Va
    np.testing.assert_allclose(np.asarray(term.fn(I, _LJ(D, r0))),
                               np.asarray(lines_accel(x, V[:-1], V[1:], D, r0)), rtol=1e-12)


class _LJ:
    def __init__(self, D, r0):
        self.lj_D, self.lj_r0 = jnp.asarray(D), jnp.asarray(r0)


def test_variant_is_a_scene_choice():
    sc = load_scene("dam_reservoir", {"coupling.variant": "interaction_zone"})
    assert sc.coupling.variant == "interaction_zone"
    with pytest.raises(ConfigError) as e:
        load_scene("dam_reservoir", {"coupling.variant": "interaction"})
    assert e.value.field == "coupling.variant"


# ----------------------------------------------------------------------------- coupled
@pytest.fixture(scope="module")
def runs():
    from mfjax.coupling.staggered import simulate_coupled
    from mfjax.scenes.coupled import build_coupled

    out = {}
    for v in ("interaction_zone", "hybrid"):
        model, params, state, ex = build_coupled(load_scene("dam_reservoir", {
            **SMALL, "coupling.variant": v}))
        run = simulate_coupled(model, params, state, ex.n_cycles, chunk=ex.n_cycles, mats=ex.mats)
        out[v] = (model, params, state, ex, run)
    return out


@pytest.mark.slow  # two coupled builds and runs: ~3 min on the loaded 2-core machine
def test_interaction_zone_against_hybrid_and_the_hydrostatic_load(runs):
    from mfjax.sph.state import FLUID
    from mfjax.coupling.sampling import segment_distance

    model, params, state, ex, run = runs["interaction_zone"]
    r = run.records
    assert int(run.state.status) == 0 and len(r.t) == ex.n_cycles + 1
    # no hybrid rows: the face is the line; no wall particle left inside the dam
    assert model.driven_rows.size == 0 and model.izone is not None
    # the solid's load is the line's reaction (line_load): the force balance holds at every
    # cycle to round-off, the initial (rest) load included
    assert np.all(r.mismatch < 1e-10), r.mismatch.max()
    np.testing.assert_allclose(r.solid_force[0], r.fluid_force[0], rtol=1e-10, atol=1e-6)
    # the initial hydrostatic lattice (p = ρ g (H − y)) is reacted as κ ρ g H²/2, κ the
    # lattice's second kernel moment −Σ_j V_j F_ij x_ij² (the momentum a uniform p exchanges
    # with the line), computed here from the kernel on the scene's lattice
    cfg = model.cfg
    dx = float(cfg.dx)
    k = np.arange(-12, 13) * dx
    X, Y = np.meshgrid(k, k)
    rr = np.hypot(X, Y).ravel()
    Fk = np.where(rr > 0, np.asarray(model.izone.kernel.f_ij(jnp.asarray(np.where(rr > 0, rr, 1.0)),
                                                              float(cfg.h))), 0.0)
    kappa = -dx * dx * float(np.sum(Fk * X.ravel() ** 2))
    assert 0.95 < kappa < 0.99, kappa
    assert abs(r.fluid_force[0, 0] / (kappa * 490500.0) - 1) < 0.01, (r.fluid_force[0], kappa)
    # the line keeps the fluid out: every fluid particle stays > r0/2 from the face
    x = np.asarray(run.state.sph.x, float)
    fl = np.asarray(run.state.sph.kind) == FLUID
    d = np.asarray(segment_distance(jnp.asarray(x[fl]), model.face_polyline))
    assert d.min() > 0.5 * float(params.sph.lj_r0) and np.all(x[fl, 0] < 0)
    # the line moves with the face: a rigid translation of every node moves the vertices by it
    c = np.array([1e-3, -2e-3])
    kin = model.izone.vertex_kinematics(jnp.asarray(np.tile(c, model.problem.n_nodes)),
                                        jnp.zeros(2 * model.problem.n_nodes))
    np.testing.assert_allclose(np.asarray(kin.u), np.tile(c, (2, 1)), rtol=1e-9, atol=1e-15)
    # against the hybrid variant (same scene, same cycles): the face load the solid receives
    # agrees to 10 % (measured max 8.4 % over the cycles at dx = 0.5 m, of a load that is
    # 490 kN/m hydrostatic ± 0.2 of it dynamic), the crest displacement over the first three
    # cycles to 5 % (measured 1.2 %), and both dams move downstream
    rh = runs["hybrid"][4].records
    rel = np.abs(r.solid_force[:, 0] - rh.solid_force[:, 0]) / np.abs(rh.solid_force[:, 0])
    assert rel.max() < 0.10, rel
    np.testing.assert_allclose(r.u_crest[1:4, 0], rh.u_crest[1:4, 0], rtol=0.05)
    assert r.u_crest[-1, 0] > 0 and rh.u_crest[-1, 0] > 0


@pytest.mark.slow  # reverse-mode compile: 8.4 min cold XLA cache (script), 1.7 min warm, loaded
def test_grad_through_the_interaction_zone_vs_central_fd():
    """jax.grad of the face impulse and the crest displacement through the interaction-zone
    rollout (the moving line term closes over the traced face kinematics) with respect to
    c0, α and log E, against central finite differences (float64)."""
    from mfjax.coupling.gradients import gradient_check

    rows, info = gradient_check({**SMALL, "time.t_end": 0.016,
                                 "coupling.variant": "interaction_zone"})
    assert info["n_cycles"] >= 2 and len(rows) == 6
    for r in rows:
        assert np.isfinite(r.grad) and r.fd != 0.0, r
        assert r.rel_diff <= 1e-4, r
