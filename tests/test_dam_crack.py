"""Validation case dam_crack (issue 12 §4): the shipped scene's load model and statics
(fast), and the case itself (slow: two growth runs of the dam)."""
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.errors import ConfigError
from mfjax.scenes import load_scene
from mfjax.scenes.solid import solid_model


def test_scene_loads_and_westergaard_pressure():
    sc = load_scene("dam_crack")
    md = solid_model(sc)
    hyd, wg = md.tractions
    H, a, rho = 10.0, 10.0, 1000.0
    for y in (0.0, 2.0, 5.0, 9.9, 10.0, 11.0):
        x = np.array([0.0, y])
        np.testing.assert_allclose(float(hyd.value(x, md.params)),
                                   rho * 9.81 * max(H - y, 0.0), rtol=1e-14)
        # seed 6.100 with the errata: p = 7/8 ρ a √(H (H − y)), y above the base
        np.testing.assert_allclose(float(wg.value(x, md.params)),
                                   0.875 * rho * a * np.sqrt(H * max(H - y, 0.0)),
                                   rtol=1e-14, atol=1e-9)
    # the dam's inertia points downstream (+x): the ground accelerates toward the water
    assert md.params.a_h == -10.0 and md.params.rho == 2200.0


def test_westergaard_needs_acceleration():
    with pytest.raises(ConfigError, match=r"solid.loads\[1\].acceleration"):
        load_scene("dam_crack", {"solid.loads.1.acceleration": None})
    with pytest.raises(ConfigError, match=r"solid.loads\[1\].acceleration"):
        load_scene("dam_crack", {"solid.loads.1.acceleration": -1.0})


def test_din_open_joint_statics():
    """N, M of the section 2 m above the base from the free-body statics (hand check of
    the weight and the water loads) and the DIN no-tension open joint 3e − b/2."""
    from mfjax.validation.cases.dam_crack import din_open_joint

    sc = load_scene("dam_crack")
    lo, b, N, M = din_open_joint(sc, 2.0)
    # section y = 2: x from 0 to 11.15 − 0.75·2 = 9.65 m; the part above: a trapezoid
    # (crest 2 m, 9.65 m at y = 2, height 10.2 m) → weight 2200·9.81·(2 + 9.65)/2·10.2
    np.testing.assert_allclose(b, 9.65, rtol=1e-12)
    W = 2200 * 9.81 * 0.5 * (2.0 + 9.65) * 10.2
    np.testing.assert_allclose(N, -W, rtol=1e-9)
    e = abs(M / N)
    assert b / 6 < e < b / 2
    np.testing.assert_allclose(lo, 3 * e - b / 2, rtol=1e-12)


@pytest.mark.parametrize("key, bad", [("load", "quasi"), ("v_max", -1.0), ("dt", 0.5),
                                      ("t_end", 0.0), ("rho_inf", 1.5),
                                      ("face_pressure", "sph")])
def test_dynamic_growth_fields_validated(key, bad):
    with pytest.raises(ConfigError, match=rf"solid.growth.{key}"):
        load_scene("dam_crack", {f"solid.growth.{key}": bad})


def test_dynamic_load_of_the_scene():
    """growth.load = dynamic: the static part (hydrostatic only), the step a_h and the
    coupled face history on hats along the upstream face (the npz's p_d interpolated), or
    Westergaard's profile."""
    from mfjax.scenes.solid import dynamic_load

    sc = load_scene("dam_crack", {"solid.growth.load": "dynamic"})
    static, ld, face = dynamic_load(sc)
    assert len(static) == 1 and float(ld.a_v[0]) == -10.0
    d = np.load("docs/validation/dam_crack_face_pressure.npz")
    k = int(np.argmin(np.abs(d["t"] - 0.17)))
    o = np.argsort(d["y"])
    np.testing.assert_allclose(ld.face_p[k], np.interp(ld.face_y, d["y"][o], d["pd"][k][o]))
    assert ld.face_y[0] == 0.0 and ld.face_y[-1] == pytest.approx(12.2)
    _, lw, _ = dynamic_load(load_scene("dam_crack", {"solid.growth.load": "dynamic",
                                                     "solid.growth.face_pressure": "westergaard"}))
    np.testing.assert_allclose(lw.face_p[0], 0.875 * 1000 * 10 * np.sqrt(
        10 * np.clip(10 - lw.face_y, 0, None)), rtol=1e-12, atol=1e-9)
    with pytest.raises(ConfigError, match="solid.growth.face_history"):
        dynamic_load(load_scene("dam_crack", {"solid.growth.load": "dynamic",
                                              "solid.growth.face_history": "nope.npz"}))


@pytest.mark.slow
@pytest.mark.xfail(strict=True, reason="dynamic load (solid.growth.load = dynamic, measured "
                   "2026-12-18, docs/validation/dam_crack_dynamic.md): flaws of 1-4 m reach "
                   "K_eq 1.3-2.8 MPa√m in the first response peaks, a 1 m flaw grew at every "
                   "allowed step (v_max 200 m/s) from t = 13 ms, no arrest found (run unfinished). "
                   "Pseudo-static load, measured 2026-12-17/18 with the kink- and boundary-"
                   "bounded SIF disc and the scene's h/10 tip refinement (a0 = 4.0 m, Δa = 0.1 "
                   "m, docs/validation/dam_crack_closure.md item 8): K_eq = 1.035, 1.022, "
                   "1.026 … 1.061 (4.81 m) … 1.105 MPa√m at 5.21 m, 1.21 m above the clamped "
                   "base, rising at every increment (and on to 1.2 at 5.8 m with the window "
                   "shrinking near the base); no arrest under the pseudo-static load (constant "
                   "1 g: inertia + Westergaard + weight + water). The case itself (Δa and Δa/2 "
                   "to the end) was not rerun (hours)")
def test_dam_crack_case():
    from mfjax.validation import run_case

    r = run_case("dam_crack")
    m = r.metrics
    assert np.isfinite(m["open_joint_length_m"]) and m["open_joint_length_m"] > 0
    assert m["path_dev_over_b"] <= 0.02, m
    assert r.passed, m


def test_dynamic_growth_memory_preflight():
    """The dynamic growth's dense [2N, 2N] matrices are in the pre-flight estimate, and a
    resolution that does not fit is refused before anything is built, naming the field."""
    from mfjax.scenes import preflight
    from mfjax.scenes.solid import run_dynamic_growth

    ps = preflight.estimate_solid(load_scene("dam_crack"))
    dy = preflight.estimate_solid(load_scene("dam_crack", {"solid.growth.load": "dynamic"}))
    n = dy.n_nodes_peak
    dense = preflight.DYNAMIC_DENSE_COPIES * (2 * n) ** 2 * 8
    assert dy.memory_terms["dense matrices (dynamic growth)"][1] == pytest.approx(dense, rel=1e-3)  # n rounded
    assert dy.memory == pytest.approx(ps.memory + dense, rel=1e-3)
    assert dy.memory_terms["dense matrices (dynamic growth)"][0] in (
        "solid.h", "solid.refinement.factor")
    # h/4: ~16× the nodes, ~256× the dense bytes: refused against a 20 GB limit, by field
    fine = load_scene("dam_crack", {"solid.growth.load": "dynamic", "solid.h": 0.1})
    with pytest.raises(ConfigError, match=r"solid\.(h|refinement\.factor).*dense matrices"):
        run_dynamic_growth(fine, max_memory="20GB")
    # the shipped resolution fits in 20 GB (the check passes; the run is not started here)
    preflight.check(load_scene("dam_crack", {"solid.growth.load": "dynamic"}),
                    max_memory="20GB")
