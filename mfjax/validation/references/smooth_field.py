"""Analytic smooth field for approximation-order studies (MLS convergence test and
benchmark): u = sin 2x · cos 3y and its gradient, arrays [..., 2] -> [...] / [..., 2]."""
from __future__ import annotations

import numpy as np


def u(x):
    return np.sin(2 * x[..., 0]) * np.cos(3 * x[..., 1])


def grad_u(x):
    return np.stack([2 * np.cos(2 * x[..., 0]) * np.cos(3 * x[..., 1]),
                     -3 * np.sin(2 * x[..., 0]) * np.sin(3 * x[..., 1])], -1)
