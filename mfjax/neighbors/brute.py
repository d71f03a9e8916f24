"""O(N·M) reference neighbour search (tests and tiny cases only)."""
from __future__ import annotations

import numpy as np

from .space import minimum_image


def brute_force_neighbors(sources, queries, cutoff, box_length=None, periodic=None):
    """Sorted neighbour index lists (r < cutoff) of each query among ``sources`` (numpy).

    Returns a list of sorted int arrays; minimum image on axes where ``periodic`` is True.
    """
    s = np.asarray(sources, dtype=float)
    q = np.asarray(queries, dtype=float)
    d = q[:, None, :] - s[None, :, :]
    if periodic is not None:
        d = minimum_image(d, np.asarray(box_length, dtype=float), periodic, xp=np)
    r2 = np.sum(d * d, axis=-1)
    return [np.sort(np.nonzero(row < cutoff * cutoff)[0]) for row in r2]
