"""Nested checkpoint schedules (mfjax.remat): same values and gradients as a plain scan,
memory model vs XLA's compiled temporaries, the planner's choice."""
import jax
import jax.numpy as jnp
import numpy as np
import pytest

import mfjax  # noqa: F401
from mfjax import remat


def _step(c):
    x, v = c
    a = -jnp.sin(x) - 0.1 * v + 0.01 * jnp.roll(x, 1)
    return (x + 0.05 * v, v + 0.05 * a)


def _loss(blocks, n):
    def f(x0):
        x, v = remat.scan_steps(_step, (x0, jnp.zeros_like(x0)), n, blocks)
        return jnp.sum(x ** 2) + jnp.sum(jnp.cos(v))
    return f


@pytest.mark.parametrize("blocks", [(), (7,), (10, 1), (12, 5, 2), (50, 7, 1), (3,)])
def test_schedules_give_the_plain_values_and_gradients(blocks):
    n = 50  # 50 = 7·7 + 1 and 12·4 + 2: remainder chunks at several levels
    x0 = jnp.linspace(0.1, 1.0, 16)
    ref_v, ref_g = jax.value_and_grad(_loss((), n))(x0)
    v, g = jax.jit(jax.value_and_grad(_loss(blocks, n)))(x0)
    np.testing.assert_allclose(v, ref_v, rtol=1e-13)
    np.testing.assert_allclose(g, ref_g, rtol=1e-11, atol=1e-14)


def test_memory_model_and_compiled_temporaries_agree_in_order():
    n, S, R = 400, 10_000, 500_000  # the formula; the compiled check below is smaller
    assert remat.memory(n, (), S, R) == n * R
    assert remat.memory(n, (20,), S, R) == 20 * S + 20 * R
    assert remat.memory(n, (20, 1), S, R) == 20 * S + 20 * S + R
    # XLA's temporaries of the gradient: a plain scan keeps every step, 2 levels a few
    x0 = jnp.linspace(0.1, 1.0, 1024)
    mem = {}
    for b in ((), (10, 1)):
        c = jax.jit(jax.grad(_loss(b, 100))).lower(x0).compile()
        mem[b] = c.memory_analysis().temp_size_in_bytes
    S = remat.carry_bytes((x0, x0))
    R = remat.residual_bytes(_step, (x0, x0))
    for b, m in mem.items():  # the model predicts XLA's temporaries to a factor 2
        pred = remat.memory(100, b, S, R)
        assert 0.5 < m / pred < 2.0, (b, m, pred)
    assert mem[(10, 1)] < mem[()] / 2, mem


def test_plan_picks_the_fewest_passes_that_fit_and_measures_shapes():
    S, R = 1_000_000, 70_000_000  # a 4.9k-particle float64 dam break: carry vs one step
    p = remat.plan(5000, S, R)
    assert p.memory <= 4 * (R + 2 * S) and len(p.blocks) >= 2
    assert p.passes == 1 + len(p.blocks)
    # a tiny rollout needs no checkpointing
    assert remat.plan(3, S, R).blocks == ()
    # a generous budget: the fewest passes (one level)
    assert len(remat.plan(5000, S, R, budget=10 ** 12).blocks) == 0
    # fixed top chunk (one output frame) is kept
    assert remat.plan(5000, S, R, top=100).blocks[0] == 100
    c = (jnp.zeros(100), jnp.zeros((10, 3), jnp.float32))
    assert remat.carry_bytes(c) == 100 * 8 + 30 * 4
    assert remat.residual_bytes(_step, (jnp.zeros(100), jnp.zeros(100))) >= 100 * 8
