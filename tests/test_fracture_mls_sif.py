"""Cracked MLS approximation + interaction integral, without a Galerkin solve: the exact
Williams displacement sampled at the nodes, approximated by MLS shape functions that see
the crack through the diffraction hook, ∇u evaluated on the ring rule, σ by Hooke — the
SIFs must come back and converge with the node spacing. This is the pipeline the EFG
crack solve will feed (same hook, same rule, fields from the solve instead)."""
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401  (float64)
from mfjax.fracture import geometry as g
from mfjax.fracture import modifiers as m
from mfjax.fracture import sif
from mfjax.fracture import williams as w
from mfjax.mls import interpolate, shape_functions, support_neighbors

E, NU, KI, KII = 1.0, 0.3, 1.0, 0.5
CRACK = g.make_cracks([[[-2.0, 0.0], [0.0, 0.0]]], tips=[(False, True)], capacity=4)
TIP, DIR = jnp.zeros(2), jnp.array([1.0, 0.0])
R_IN, R_OUT = 0.15, 0.45


def _K_error(h, mod):
    gx = np.arange(-0.8, 0.8 + 1e-9, h) + h / 3  # no node on the crack line
    X, Y = np.meshgrid(gx, gx + h / 7, indexing="ij")
    nodes = np.c_[X.ravel(), Y.ravel()]
    sup = np.full(len(nodes), 3.0 * h)
    pts, wts = sif.ring_quadrature(TIP, DIR, R_IN, R_OUT, n_r=3, n_theta=24, order=4)
    nbr = support_neighbors(np.asarray(pts), nodes, sup)
    sd = shape_functions(pts, nodes, sup, nbr, basis="quadratic", derivatives=1,
                         distance_fn=mod, distance_aux=CRACK)
    assert np.all(np.asarray(sd.status) == 0)
    uI = w.singular_displacement(jnp.asarray(nodes), KI, KII, E, NU, "strain")
    _, du, _ = interpolate(sd, uI)  # du [n, dim (∂_j), 2 (u_i)]
    gr = jnp.swapaxes(du, -1, -2)
    sg = w.hooke(0.5 * (gr + jnp.swapaxes(gr, -1, -2)), E, NU, "strain")
    r = sif.interaction_integral(pts, wts, sg, gr, TIP, DIR, R_IN, R_OUT, E, NU, "strain")
    return abs(float(r.K_I) - KI), abs(float(r.K_II) - KII)


def test_mls_williams_field_gives_K():
    # measured: |ΔK_I| = 1.9e-3, |ΔK_II| = 9.5e-4 (h = 0.08, 441 nodes)
    eI, eII = _K_error(0.08, m.Diffraction(2.0))
    assert eI < 3e-3 and eII < 3e-3
    # without a crack hook the approximation smears the opening across the faces
    eI0, eII0 = _K_error(0.08, m.euclidean)
    assert eI0 > 10 * eI


@pytest.mark.slow
def test_mls_williams_field_K_converges():
    errs = np.array([_K_error(h, m.Diffraction(2.0)) for h in (0.08, 0.04, 0.02)])
    rate = np.log2(errs[:-1] / errs[1:])
    assert np.all(errs[-1] < 2e-4) and np.all(rate > 1.5), (errs, rate)
