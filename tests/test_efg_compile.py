"""Compile-size contracts of the EFG assembly (issue 14 §7): the problem's static arrays
enter a jitted program as arguments (``ElasticProblem.arrays``), not as constants; the
eager ``solve_static`` path (one jitted assembly per problem) gives the traced path's
solution and is written to the persistent compile cache; the arrays path is
differentiable (jax.grad vs central differences); the cache switch."""
import os
import re
import subprocess
import sys

import jax
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax.cache import default_cache_dir, enable_compile_cache
from mfjax.efg import ElasticParams, solve_static
from mfjax.efg.problem import assemble_system
from mfjax.validation.cases.timoshenko import E_BEAM, NU_BEAM, timoshenko_problem

PARAMS = ElasticParams(E=E_BEAM, nu=NU_BEAM)


@pytest.fixture(scope="module")
def beam():
    return timoshenko_problem(17, 5, "quadratic")[0]


def _largest_constant(text):
    """Elements of the largest dense constant in StableHLO text (0 if none)."""
    best = 0
    for m in re.finditer(r"stablehlo.constant dense<(.*?)> : tensor<([0-9x]+)x", text):
        n = int(np.prod([int(v) for v in m.group(2).split("x")]))
        best = max(best, n)
    return best


def test_arrays_are_arguments_not_constants(beam):
    prob = beam
    n_static = sum(int(np.size(a)) for a in jax.tree_util.tree_leaves(prob.arrays))
    closed = jax.jit(lambda p: assemble_system(prob, p)).lower(PARAMS).as_text()
    hoisted = jax.jit(lambda p, a: assemble_system(prob, p, arrays=a)).lower(
        PARAMS, prob.arrays).as_text()
    # closed over, the pair map / slices are constants; as arguments none of them is
    big = max(int(np.size(a)) for a in jax.tree_util.tree_leaves(prob.arrays))
    assert _largest_constant(closed) >= big
    assert _largest_constant(hoisted) < big // 10
    assert len(hoisted) < len(closed) / 3, (len(hoisted), len(closed), n_static)


def test_eager_path_matches_traced_solve(beam):
    prob = beam
    eager = solve_static(prob, PARAMS)
    traced = jax.jit(lambda p, a: solve_static(prob, p, arrays=a))(PARAMS, prob.arrays)
    assert int(eager.status) == int(traced.status) == 0
    np.testing.assert_allclose(eager.u, traced.u, rtol=1e-12, atol=1e-15)
    assert eager.lam.shape == (prob.n_lambda,)
    np.testing.assert_allclose(eager.lam, traced.lam, rtol=1e-10, atol=1e-12)


def test_evaluator_and_mass_arrays_are_arguments(beam):
    from mfjax.efg import (efg_mass, efg_mass_arrays, efg_mass_structure, make_evaluator,
                           make_smoothed_stress)

    prob = beam
    sol = solve_static(prob, PARAMS)
    pts = np.asarray(prob.quad.x)[::3]
    ev = make_evaluator(prob, pts)
    big = int(np.size(ev.arrays["idx"]))
    # lowering only (no compile): closed over, the lists are constants; as arguments not
    closed = jax.jit(lambda u: ev(u, PARAMS).stress).lower(sol.u).as_text()
    hoisted = jax.jit(lambda u, a: ev(u, PARAMS, arrays=a).stress).lower(sol.u, ev.arrays)
    assert _largest_constant(closed) >= big
    assert _largest_constant(hoisted.as_text()) < big // 10
    f_eager = ev(sol.u, PARAMS)  # one jitted program with the arrays as arguments
    np.testing.assert_allclose(f_eager.stress, hoisted.compile()(sol.u, ev.arrays),
                               rtol=1e-13, atol=1e-6)
    sm = make_smoothed_stress(prob, pts)
    sig = np.random.default_rng(0).normal(size=(prob.n_nodes, 3))
    lo = jax.jit(lambda s, a: sm(s, arrays=a)).lower(sig, sm.arrays)
    assert _largest_constant(lo.as_text()) < big // 10
    st = efg_mass_structure(prob)
    ma = efg_mass_arrays(prob, st)
    lo = jax.jit(lambda r, a: efg_mass(prob, st, r, lumped=True, arrays=a)).lower(1.0, ma)
    assert _largest_constant(lo.as_text()) < int(np.size(ma["idx"])) // 10
    m_ref = np.asarray(efg_mass(prob, st, 2400.0, lumped=True))
    np.testing.assert_allclose(efg_mass(prob, st, 2400.0, lumped=True, arrays=ma), m_ref,
                               rtol=1e-13)
    # total mass ρ·A of the 48 m × 12 m beam (row sums of a partition of unity)
    assert abs(m_ref.sum() / 2 - 2400.0 * 576.0) <= 1e-9 * 2400.0 * 576.0
    Mc = efg_mass(prob, st, 2400.0, arrays=ma).todense()
    np.testing.assert_allclose(np.asarray(Mc).sum(1), m_ref, rtol=1e-10)


def test_grad_through_arrays_argument_vs_central_differences(beam):
    prob = beam
    tip = int(np.argmax(prob.nodes[:, 0] + 1e-3 * np.abs(prob.nodes[:, 1])))

    def uy(E, arrays):
        return solve_static(prob, PARAMS._replace(E=E), arrays=arrays).u[tip, 1]

    g = float(jax.jit(jax.grad(uy))(E_BEAM, prob.arrays))
    f = jax.jit(uy)
    h = 1e-4 * E_BEAM
    fd = (float(f(E_BEAM + h, prob.arrays)) - float(f(E_BEAM - h, prob.arrays))) / (2 * h)
    assert abs(g - fd) <= 1e-6 * abs(fd)
    # u ∝ 1/E for fixed ν and loads: an independent check of the sign and size
    assert abs(g + float(f(E_BEAM, prob.arrays)) / E_BEAM) <= 1e-8 * abs(g)


def test_eager_assembly_is_written_to_the_persistent_cache(tmp_path):
    # a fresh process: jax fixes the cache folder at its first compile
    code = (
        "import jax, mfjax\n"
        "from mfjax.cache import enable_compile_cache\n"
        f"enable_compile_cache({str(tmp_path)!r}, min_compile_secs=0.0, force=True)\n"
        "from mfjax.efg import ElasticParams, solve_static\n"
        "from mfjax.validation.cases.timoshenko import timoshenko_problem\n"
        "prob = timoshenko_problem(9, 3, 'linear')[0]\n"
        "s = solve_static(prob, ElasticParams())\n"
        "assert int(s.status) == 0\n")
    env = dict(os.environ)
    env.pop("MFJAX_NO_CACHE", None)
    subprocess.run([sys.executable, "-c", code], check=True, env=env, timeout=600,
                   cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    names = os.listdir(tmp_path)
    # the assembly program (no host callback) is cached, run through its serialised
    # module (mfjax.cache.cached_program); the SuperLU callback program is not
    assert any(n.startswith("jit_efg_assemble") for n in names), names
    assert any(n.startswith("efg_assemble-") for n in os.listdir(tmp_path / "mfjax-export"))


def test_cache_switch(monkeypatch, tmp_path):
    monkeypatch.setenv("MFJAX_NO_CACHE", "1")
    assert enable_compile_cache() is None
    monkeypatch.delenv("MFJAX_NO_CACHE")
    monkeypatch.setenv("MFJAX_CACHE_DIR", str(tmp_path / "c"))
    assert default_cache_dir() == str(tmp_path / "c")
