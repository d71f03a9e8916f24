"""DIN 19700 section checks (mfjax.coupling.din19700) against hand calculations: statics of
rectangular and triangular dam profiles (N, T, M, e exact), the linear no-tension joint
(open-joint length, edge stress), the Tab. 6.4/6.5 factors, and the section resultants of
an EFG static solution of a gravity dam vs the statics of the free body above."""
import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.coupling import din19700 as D
from mfjax.errors import ConfigError

RC, RW, G = 2400.0, 1000.0, 9.81


def hydro(hw):
    return lambda pts: RW * G * np.clip(hw - np.asarray(pts)[:, 1], 0.0, None)


def test_tables_of_the_seed():
    s = D.DESIGN_SITUATIONS
    assert [s[k].compression_factor for k in ("BS I", "BS II", "BS III")] == [2.1, 1.7, 1.2]
    assert [s[k].sliding_factor for k in ("BS I", "BS II", "BS III")] == [1.5, 1.3, 1.2]
    assert s["BS I"].eccentricity_limit == s["BS II"].eccentricity_limit == 1 / 6
    assert s["BS III"].eccentricity_limit == 1 / 3


@pytest.mark.parametrize("y", [0.0, 3.0, 7.5])
def test_rectangular_dam_statics(y):
    b, hd, hw = 4.0, 12.0, 10.0
    poly = np.array([[0, 0], [b, 0], [b, hd], [0, hd]], float)
    face = np.array([[0.0, hd], [0.0, hw], [0.0, 0.0]])  # outward normal −x (right of travel)
    r = D.free_body_resultants(poly, y, RC, G, 0.0, hydro(hw), face)
    W = RC * G * b * (hd - y)
    P = 0.5 * RW * G * (hw - y) ** 2
    assert r.N == pytest.approx(-W, rel=1e-12)
    assert r.T == pytest.approx(P, rel=1e-12)
    # water moment about the section centre: P at (hw − y)/3 above the section, clockwise
    assert r.M == pytest.approx(-P * (hw - y) / 3, rel=1e-12)
    e = r.M / r.N
    assert e == pytest.approx(P * (hw - y) / (3 * W), rel=1e-12)


@pytest.mark.parametrize("a_h", [0.0, 2.0])
def test_triangular_dam_statics_with_westergaard_and_inertia(a_h):
    B, hd, hw, y = 9.0, 12.0, 10.0, 2.0
    poly = np.array([[0, 0], [B, 0], [0, hd]], float)
    face = np.array([[0.0, hd], [0.0, hw], [0.0, 0.0]])

    def p(pts):
        d = np.clip(hw - np.asarray(pts)[:, 1], 0.0, None)
        return RW * G * d + 0.875 * RW * a_h * np.sqrt(hw * d)

    r = D.free_body_resultants(poly, y, RC, G, a_h, p, face)
    b = B * (1 - y / hd)
    A = 0.5 * b * (hd - y)
    W = RC * G * A
    d = hw - y
    P = 0.5 * RW * G * d ** 2 + 0.875 * RW * a_h * math.sqrt(hw) * 2 / 3 * d ** 1.5
    Mw = 0.5 * RW * G * d ** 2 * d / 3 + 0.875 * RW * a_h * math.sqrt(hw) * 4 / 15 * d ** 2.5
    # weight at b/3 from the upstream face (b/6 upstream of the centre), inertia −ρ a_h A
    # at the centroid (hd − y)/3 above the section
    M = W * b / 6 + RC * a_h * A * (hd - y) / 3 - Mw
    assert r.x_d - r.x_u == pytest.approx(b, rel=1e-12)
    assert r.N == pytest.approx(-W, rel=1e-12)
    # 64 Gauss points on the √ endpoint singularity of the parabola: ~1e-7
    assert r.T == pytest.approx(P - RC * a_h * A, rel=1e-6)
    assert r.M == pytest.approx(M, rel=1e-6)
    if a_h == 0.0:
        # empty reservoir: the resultant of a triangle's weight lies at −b/6 (middle third)
        r0 = D.free_body_resultants(poly, y, RC, G)
        assert r0.M / r0.N == pytest.approx(-b / 6, rel=1e-12)


def test_linear_distribution_resultants_and_open_joint():
    b, N, x_u = 6.0, -1.2e6, 1.0
    xs, w = np.polynomial.legendre.leggauss(16)
    x = x_u + 0.5 * b * (1 + xs)
    w = 0.5 * b * w
    for e in (0.0, 0.5, b / 6, 1.4, b / 3):
        M = N * e
        syy = N / b + 12 * M * (x - x_u - b / 2) / b ** 3   # Navier
        st = np.c_[np.zeros_like(x), syy, np.full_like(x, 2e4)]
        r = D.resultants_from_stress(0.0, x_u, x_u + b, x, w, st)
        assert r.N == pytest.approx(N, rel=1e-12)
        assert r.M == pytest.approx(M, rel=1e-12, abs=1e-9 * abs(N) * b)
        assert r.T == pytest.approx(2e4 * b, rel=1e-12)
        s2 = 0.5 * syy - np.sqrt((0.5 * syy) ** 2 + 2e4 ** 2)  # σ_xx = 0, τ = 2e4
        assert r.sigma2_min == pytest.approx(s2.min(), rel=1e-12)
        lo = D.open_joint_length(N, M, b)
        if e <= b / 6:
            assert lo == 0.0
            assert D.edge_compression(N, M, b) == pytest.approx(N / b * (1 + 6 * e / b))
        else:
            # compressed triangle of length 3(b/2 − e) carries N with its centroid at e
            assert lo == pytest.approx(3 * e - b / 2)
            assert D.edge_compression(N, M, b) == pytest.approx(2 * N / (3 * (b / 2 - e)))
    assert D.open_joint_length(N, N * b / 3, b) == pytest.approx(b / 2)  # BS III limit
    assert D.open_joint_length(1.0, 0.0, b) == b  # tension: open everywhere


def test_check_section_rows():
    mat = D.JointMaterial(f_c=20e6, friction_angle=40.0, cohesion=0.1e6)
    b = 6.0
    r = D.SectionResultants(2.0, 0.0, b, N=-1.0e6, T=4.0e5, M=-1.0e6 * 1.2)  # e = 1.2 m
    rows = D.din19700_table([r], mat)
    assert [row["situation"] for row in rows] == ["BS I", "BS II", "BS III"]
    r1, r3 = rows[0], rows[2]
    assert r1["e"] == pytest.approx(1.2) and not r1["eccentricity_ok"]  # > b/6 = 1
    assert r3["eccentricity_ok"]                                          # < b/3 = 2
    lo = 3 * 1.2 - b / 2
    assert r1["open_joint_length"] == pytest.approx(lo) and r1["open_joint_side"] == "upstream"
    assert not r1["open_joint_ok"] and r3["open_joint_ok"]
    s2 = 2 * -1.0e6 / (3 * (b / 2 - 1.2))
    assert r1["sigma2_min"] == pytest.approx(s2)
    assert r1["compression_safety"] == pytest.approx(20e6 / -s2)
    slide = (1.0e6 * math.tan(math.radians(40)) + 0.1e6 * (b - lo)) / 4.0e5
    assert r1["sliding_safety"] == pytest.approx(slide)
    assert r1["sliding_ok"] == (slide >= 1.5) and r3["sliding_ok"] == (slide >= 1.2)
    import json
    json.dumps(rows)  # JSON-ready
    with pytest.raises(ConfigError) as e:
        D.din19700_table([r], mat, situations=("BS IV",))
    assert e.value.field == "situations"
    with pytest.raises(ConfigError):
        D.JointMaterial(f_c=-1.0)
    with pytest.raises(ConfigError) as e:
        D.section_extent(np.array([[0, 0], [1, 0], [0, 1]], float), 2.0)
    assert e.value.field == "y"


@pytest.mark.slow  # ~25 s of CPU (EFG build + solve + compile), ~80 s on the shared machine
def test_efg_gravity_dam_section_resultants_match_statics():
    """EFG plane-strain gravity dam (seed §6.3: 12.2 m high, crest 2 m, vertical upstream
    face, downstream slope 0.75; E = 21 GPa, ν = 0.3, ρ = 2200 kg/m³), fixed base,
    self-weight + a ground acceleration of 1 m/s² toward the reservoir (inertia downstream,
    hydrostatic + Westergaard pressure of a 10 m reservoir): band-averaged section resultants within 1 % of the free-body
    statics (measured ≤ 3e-4 at 0.6 m node spacing)."""
    from mfjax.validation.cases.din19700_dam import A_H, G as G_CASE, HEIGHTS, RHO, dam_sections

    secs, exact, _ = dam_sections(0.8)  # raises on a failed solve
    for r, (N, T, M) in zip(secs, exact):
        assert abs(r.N / N - 1) < 0.01, (r.y, r.N, N)
        assert abs(r.M / M - 1) < 0.01, (r.y, r.M, M)
        # relative to the gross load (T is small near the crest)
        gross = abs(RHO * A_H * (abs(N) / (RHO * G_CASE))) + abs(T)
        assert abs(r.T - T) < 0.01 * gross, (r.y, r.T, T)
    rows = D.din19700_table(secs, D.JointMaterial(f_c=20e6, friction_angle=45.0))
    assert len(rows) == 3 * len(HEIGHTS)
    assert all(row["compression_ok"] for row in rows)   # ~1 MPa against 20 MPa


def test_inclined_upstream_face_carries_the_water_weight_above_it():
    mu, hd, hw, B, y = 0.1, 12.0, 10.0, 10.0, 1.5
    poly = np.array([[0, 0], [B, 0], [mu * hd + 2.0, hd], [mu * hd, hd]], float)
    face = np.array([[mu * hd, hd], [mu * hw, hw], [0.0, 0.0]])
    r = D.free_body_resultants(poly, y, RC, G, 0.0, hydro(hw), face)
    r0 = D.free_body_resultants(poly, y, RC, G)
    d = hw - y
    assert r.T == pytest.approx(0.5 * RW * G * d ** 2, rel=1e-12)          # projected height
    assert r.N - r0.N == pytest.approx(-0.5 * RW * G * mu * d ** 2, rel=1e-12)  # water above
