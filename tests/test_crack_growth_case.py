"""The crack_growth validation case (a) runs the shipped scene sheared_block with only
geometry, resolution and constants overridden: the same growth problem as the block built
by hand (nodes, quadrature, loads, supports, crack, refinement, growth settings)."""
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax import efg
from mfjax.fracture import TipRefinement, make_cracks
from mfjax.fracture.model import cracked_problem
from mfjax.scenes.solid import build_solid
from mfjax.validation.cases import crack_growth as C

from efg_compare import assert_same_problem


@pytest.mark.parametrize("size, biaxial", [(1.0, 1.0), (2.0, 0.0)])
def test_sheared_block_case_runs_the_shipped_scene(size, biaxial):
    h, n_inc = 0.1, 4  # coarse: the set-up is compared, not the path
    sc = C.sheared_block_scene(n_inc, h=h, biaxial=biaxial, size=size)
    prob, _, md = build_solid(sc)
    # the block as the case built it by hand before it ran the scene
    tau, p0 = C.SIG, biaxial * C.SIG
    L = size * C.W
    y = 0.5 * L
    trs = [efg.Traction(np.array([[L, y], [0.0, y]]), value=lambda x, p: jnp.array([tau, p0]),
                        ds=h),
           efg.Traction(np.array([[0.0, -y], [L, -y]]),
                        value=lambda x, p: jnp.array([-tau, -p0]), ds=h),
           efg.Traction(np.array([[L, -y], [L, y]]), value=lambda x, p: jnp.array([p0, tau]),
                        ds=h),
           efg.Traction(np.array([[0.0, y], [0.0, -y]]),
                        value=lambda x, p: jnp.array([-p0, -tau]), ds=h)]
    sup = [efg.PointSupport((L, -y), "xy"), efg.PointSupport((L, y), "x")]
    yc = C._half_row(0.0)
    cr = make_cracks([np.array([[-0.01 * C.W, yc], [0.3 * C.W, yc]])], tips=[(False, True)])
    ref_ = TipRefinement(radius=3.0, factor=C.REF_FACTOR)
    hand, _, _ = cracked_problem(efg.rectangle((0.0, -y), (L, y)), cr, h, trs, sup,
                                 plane=C.PLANE, refinement=ref_)
    assert md.refinement == ref_ and md.r_sif is None and md.alpha == 3.0
    p = C._params()
    assert_same_problem(prob, hand, md.cracks, cr, p, traction_atol=1e-9 * C.SIG)
    np.testing.assert_allclose([md.params.E, md.params.nu], [p.E, p.nu])
    assert md.params.rho == 0.0 and not md.body_force
    g = sc.solid.growth
    assert (g.enabled, g.K_Ic, g.da, g.max_increments, g.window, g.initiation) == \
        (True, C.K_IC, C.DA, n_inc, n_inc * C.DA, "none")


def test_shipped_sheared_block_is_the_case_model():
    # the shipped scene itself is the case's block (the case only scales it here)
    from mfjax.scenes.loader import load_scene

    s = load_scene("sheared_block").solid
    c = C.sheared_block_scene(6).solid
    assert s.body == c.body and s.supports == c.supports and s.loads == c.loads
    assert s.cracks == c.cracks and s.refinement == c.refinement
    assert (s.h, s.basis, s.plane, s.modifier, s.alpha, s.r_sif) == \
        (c.h, c.basis, c.plane, c.modifier, c.alpha, c.r_sif)
    assert (s.growth.da, s.growth.max_increments) == (c.growth.da, c.growth.max_increments)
    assert s.growth.window == pytest.approx(c.growth.window, rel=1e-12)
