"""PNG figures of a run: particles coloured by a field, probe signals (matplotlib, Agg)."""
from __future__ import annotations

from pathlib import Path

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    return plt


def _save(fig, path, dpi=None) -> Path:
    """Lay out, write (creating the folder) and close a figure (closing keeps long
    sessions' memory flat); the one figure writer of runs and validation cases."""
    plt = _plt()
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, **({} if dpi is None else {"dpi": dpi}))
    plt.close(fig)
    return path


def plot_particles(x, values, kind, path, *, title: str = "", label: str = "p [Pa]",
                   dx: float | None = None, walls: bool = True) -> Path:
    """Scatter of particles x [n, 2] coloured by ``values`` [n] (fluid), walls in grey.

    The marker area is chosen so that markers of spacing dx just touch at the figure's
    scale (falls back to a fixed size when dx is not given).
    """
    plt = _plt()
    x = np.asarray(x)
    values = np.asarray(values)
    fluid = np.asarray(kind) == 0
    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=110)
    lo, hi = x.min(axis=0), x.max(axis=0)
    span = max(hi[0] - lo[0], hi[1] - lo[1], 1e-30)
    s = 4.0 if dx is None else max(0.5, (dx / span * 8 * 110 * 0.9) ** 2)
    if walls and np.any(~fluid):
        ax.scatter(x[~fluid, 0], x[~fluid, 1], s=s, c="0.6", marker="s", linewidths=0)
    sc = ax.scatter(x[fluid, 0], x[fluid, 1], s=s, c=values[fluid], cmap="viridis",
                    linewidths=0)
    fig.colorbar(sc, ax=ax, label=label)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title)
    return _save(fig, path)


def plot_signals(times, signals: dict, path, *, units: dict | None = None,
                 title: str = "") -> Path:
    """One panel per probe signal against time [s]."""
    plt = _plt()
    names = list(signals)
    n = max(1, len(names))
    fig, axes = plt.subplots(n, 1, figsize=(7, 2.2 * n), dpi=110, sharex=True, squeeze=False)
    for ax, name in zip(axes[:, 0], names):
        ax.plot(times, signals[name], lw=1.2)
        u = (units or {}).get(name, "")
        ax.set_ylabel(f"{name}" + (f" [{u}]" if u else ""))
        ax.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("t [s]")
    if title:
        axes[0, 0].set_title(title)
    return _save(fig, path)


# ---------------------------------------------------------------------------------------
# Solid scenes (EFG bodies)
# ---------------------------------------------------------------------------------------
def _outline(ax, polygon, **kw):
    p = np.asarray(polygon)
    q = np.vstack([p, p[:1]])
    ax.plot(q[:, 0], q[:, 1], **{"color": "0.3", "lw": 0.8, **kw})


def _crack_mask(tri, x, polylines, polygon, spacing):
    """Triangles of a Delaunay triangulation of the nodes to hide: centroid outside the
    body, an edge across a crack (the crossing test of :mod:`mfjax.fracture.geometry`),
    or an edge much longer than the local spacing (across a notch)."""
    import jax
    import jax.numpy as jnp

    from ..efg.geometry import points_in_polygon
    from ..fracture.geometry import crosses_any, make_cracks

    t = tri.triangles
    cen = x[t].mean(axis=1)
    mask = ~points_in_polygon(cen, np.asarray(polygon, float))
    e = np.concatenate([t[:, [0, 1]], t[:, [1, 2]], t[:, [2, 0]]])
    L = np.linalg.norm(x[e[:, 0]] - x[e[:, 1]], axis=1).reshape(3, -1).T
    mask |= L.max(axis=1) > 4.0 * spacing
    if polylines:
        cr = make_cracks([np.asarray(p, float) for p in polylines],
                         tips=[(False, False)] * len(polylines), capacity=max(len(p) for p in polylines))
        hit = np.asarray(jax.vmap(lambda p, q: crosses_any(cr, p, q))(
            jnp.asarray(x[e[:, 0]]), jnp.asarray(x[e[:, 1]]))).reshape(3, -1).T
        mask |= hit.any(axis=1)
    return mask


def plot_solid(x, u, values, polygon, cracks, path, *, title: str = "",
               label: str = "σ_1 [Pa]", scale: float | None = None) -> Path:
    """Deformed body: nodes x [n, 2] moved by ``scale`` · u [n, 2] (default: the largest
    displacement drawn as 5 % of the body size), filled contours of ``values`` [n] on a
    triangulation of the nodes that does not bridge cracks, the undeformed outline and the
    crack polylines (undeformed)."""
    import matplotlib.tri as mtri

    plt = _plt()
    x, u, values = np.asarray(x, float), np.asarray(u, float), np.asarray(values, float)
    size = float(np.ptp(np.asarray(polygon), axis=0).max())
    umax = float(np.max(np.hypot(u[:, 0], u[:, 1]))) if len(u) else 0.0
    if scale is None:
        scale = 0.05 * size / umax if umax > 0 else 0.0
    from scipy.spatial import cKDTree

    spacing = float(np.median(cKDTree(x).query(x, k=2)[0][:, 1]))
    tri = mtri.Triangulation(x[:, 0], x[:, 1])
    tri.set_mask(_crack_mask(tri, x, cracks, polygon, spacing))
    xd = x + scale * u
    tri_d = mtri.Triangulation(xd[:, 0], xd[:, 1], tri.triangles, mask=tri.mask)
    fig, ax = plt.subplots(figsize=(7, 6), dpi=110)
    cs = ax.tricontourf(tri_d, values, levels=24, cmap="viridis")
    fig.colorbar(cs, ax=ax, label=label)
    _outline(ax, polygon, ls="--")
    for p in cracks:
        p = np.asarray(p)
        ax.plot(p[:, 0], p[:, 1], color="k", lw=1.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title((title + "\n" if title else "") + f"displacements × {scale:.3g}", fontsize=9)
    return _save(fig, path)


def plot_crack_path(polygon, history, path, *, title: str = "") -> Path:
    """Body outline and the crack polylines of every increment (``history``: a list per
    increment of polylines [p, 2]); the initial crack in black, the last in red."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 6), dpi=110)
    _outline(ax, polygon)
    n = len(history)
    cmap = plt.get_cmap("viridis")
    for k, polys in enumerate(history):
        col = "k" if k == 0 else ("tab:red" if k == n - 1 else cmap(k / max(n - 1, 1)))
        for p in polys:
            p = np.asarray(p)
            ax.plot(p[:, 0], p[:, 1], color=col, lw=2.0 if k in (0, n - 1) else 0.8,
                    marker="." if k == n - 1 else None, ms=3)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    if title:
        ax.set_title(title + (f" ({n - 1} increments)" if n > 1 else ""))
    return _save(fig, path)


def plot_k_history(K_I, K_II, K_eq, K_Ic, path, *, title: str = "") -> Path:
    """K_I, K_II, K_eq [Pa√m] against the increment for every tip that is one at some
    increment (arrays [n+1, C, 2]; zeros at non-tip ends are not drawn), with K_Ic."""
    plt = _plt()
    K_I, K_II, K_eq = (np.asarray(a, float) for a in (K_I, K_II, K_eq))
    k = np.arange(K_I.shape[0])
    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    for c in range(K_I.shape[1]):
        for e in range(2):
            live = (K_I[:, c, e] != 0) | (K_II[:, c, e] != 0)
            if not live.any():
                continue
            tag = f"crack {c} {'start' if e == 0 else 'end'}"
            ax.plot(k[live], K_I[live, c, e], "-o", ms=3, label=f"K_I {tag}")
            ax.plot(k[live], K_II[live, c, e], "--s", ms=3, label=f"K_II {tag}")
            ax.plot(k[live], K_eq[live, c, e], ":", lw=1.5, label=f"K_eq {tag}")
    if K_Ic is not None:
        ax.axhline(K_Ic, color="k", lw=0.8, label="K_Ic")
    ax.set_xlabel("increment")
    ax.set_ylabel("K [Pa√m]")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    if title:
        ax.set_title(title)
    return _save(fig, path)
