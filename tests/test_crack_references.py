"""The analytic crack references (mfjax.validation.references.cracks) against the
conditions that define them: Hooke's law for the strain of the displacement field,
equilibrium, traction-free crack faces, the remote stress and K from the near-tip stress
and the crack opening."""
import numpy as np
import pytest

from mfjax.efg.material import elasticity_matrix
from mfjax.validation.references import cracks as C

E, NU, A = 2.0e5, 0.3, 1.0


def _field(plane, load):
    syy, sxy, sxx = load
    return lambda x: C.centre_crack_field(x, A, syy, sxy, sxx, E, NU, plane)


@pytest.mark.parametrize("plane", ["strain", "stress"])
@pytest.mark.parametrize("load", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.3, 0.7, -0.4)])
def test_centre_crack_field_is_the_elastic_solution(plane, load):
    f = _field(plane, load)
    rng = np.random.default_rng(0)
    x = rng.uniform(-3, 3, (300, 2))
    x = x[np.abs(x[:, 1]) > 0.05]
    h = 1e-6
    du = np.stack([(f(x + e).u - f(x - e).u) / (2 * h) for e in np.eye(2) * h], axis=2)
    eps = np.stack([du[:, 0, 0], du[:, 1, 1], du[:, 0, 1] + du[:, 1, 0]], 1)
    s = f(x).stress
    D = np.asarray(elasticity_matrix(E, NU, plane))
    assert np.abs(eps @ D.T - s).max() < 1e-7 * np.abs(s).max()
    hs = 1e-5
    ds = np.stack([(f(x + e).stress - f(x - e).stress) / (2 * hs) for e in np.eye(2) * hs], 2)
    assert np.abs(ds[:, 0, 0] + ds[:, 2, 1]).max() < 1e-7
    assert np.abs(ds[:, 2, 0] + ds[:, 1, 1]).max() < 1e-7
    # traction-free faces, both sides
    for side in (1e-12, -1e-12):
        xf = np.stack([np.linspace(-0.95, 0.95, 11), np.full(11, side)], 1)
        sf = f(xf).stress
        assert np.abs(sf[:, 1:]).max() < 1e-9
    # remote stress
    far = f(np.array([[1e5, 3e4], [-2e4, 5e4]])).stress
    np.testing.assert_allclose(far, [[load[2], load[0], load[1]]] * 2, atol=1e-4)
    # K from the near-tip stress (σ = K/√(2πr)) and from the opening behind the tip
    syy, sxy, _ = load
    r = 1e-8
    st = f(np.array([[A + r, 0.0]])).stress[0]
    k0 = np.sqrt(np.pi * A)
    np.testing.assert_allclose(st[1:] * np.sqrt(2 * np.pi * r) / k0, [syy, sxy], atol=1e-6)
    r = 1e-6
    jump = f(np.array([[A - r, 1e-14]])).u[0] - f(np.array([[A - r, -1e-14]])).u[0]
    mu = E / (2 * (1 + NU))
    scale = (C.kolosov(NU, plane) + 1) / mu * np.sqrt(r / (2 * np.pi)) * k0
    np.testing.assert_allclose(jump[::-1] / scale, [syy, sxy], atol=1e-5)


def test_inclined_crack_plate_frame():
    # crack at 30° to x, load along y: β (load vs crack normal) = 30°
    ang, sig = np.deg2rad(30.0), 2.0
    x = np.array([[1e5, 0.0], [0.0, 1e5]])
    f = C.inclined_plate_field(x, (0.5, 0.5), A, sig, np.pi / 2, ang, E, NU)
    np.testing.assert_allclose(f.stress, [[0, sig, 0]] * 2, atol=1e-4)
    kI, kII = C.inclined_crack_K(sig, A, ang)
    tip = np.array([0.5, 0.5]) + (A + 1e-8) * np.array([np.cos(ang), np.sin(ang)])
    s = C.centre_crack_field(C.to_crack_frame(tip[None], (0.5, 0.5), ang), A,
                             *(sig * np.array([np.cos(ang) ** 2, np.sin(ang) * np.cos(ang),
                                               np.sin(ang) ** 2])), E, NU).stress[0]
    np.testing.assert_allclose(s[1:] * np.sqrt(2 * np.pi * 1e-8), [kI, kII], rtol=1e-5)

