"""Fused evaluation of all enabled SPH rates over the [n, K] neighbour slab.

``make_rates(config)`` returns ``rates(x, v, rho, mass, kind, t, idx, params) -> Rates``.
The static config decides which terms exist (a scene pays only for what it enables); all
pair terms of :mod:`mfjax.sph.terms` are evaluated on the same gathered slab so XLA fuses
them into (at most) two passes:

pass 1 (only when needed): summation density (4.31), wall pressure/velocity extrapolated
  from the fluid (Adami, Hu & Adams 2012 eqs. 22, 27, 28), ∇·v for von Neumann–Richtmyer,
  the renormalised density gradient of Antuono et al. 2010;
pass 2: momentum (4.51b with 4.21–4.23, 4.18–4.19, Morris 4.17), continuity (4.51a;
  with ``density = "continuity_renormalised"`` the kernel gradient of the continuity sum is
  corrected by L_i = M_i⁻¹, M_i = Σ_j V_j x_ji ⊗ ∇_iW_ij (Randles & Libersky 1996, Bonet &
  Lok 1999; renormalised continuity as in Vila 1999 / Oger et al. 2007), which makes the
  discrete ∇·v exact for linear velocity fields on any particle arrangement: on a strongly
  stretched lattice (elliptical drop) or a truncated free-surface support the plain sum
  Σ m_j v_ij·∇W = ρ tr(M ∇v) gives ∇·v ≠ 0 for an incompressible field),
  δ-SPH, XSPH (4.25) and Lennard-Jones wall repulsion (4.27), plus gravity and a(t).

Walls (kind != FLUID) get no acceleration (moving walls follow their prescribed velocity,
optionally accelerated by a(t)); their density is either extrapolated ("adami"), evolved by
continuity ("continuity", the seed's virtual particles of §4.7.3) or ignored ("none").

Layout (why: XLA:CPU vectorisation; measurements in docs/performance.md): with a static
fluid count the passes run over the rows that need them; slabs are component-split
([m, K] arrays, vectors as tuples); F (∇W = F x_ij) is folded into the coefficients;
wall rows of split lists read only their fluid slots; fluid rows run in blocks
(:func:`fluid_blocks`).
"""
from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from ..errors import require
from ..kernels import get_kernel
from ..neighbors.space import minimum_image_axis
from . import body, eos, terms
from .cache import walls_read_fluid_only
from .state import FLUID, MOVING_WALL


class Rates(NamedTuple):
    """Rates at one state. dvdt [n, d] m/s²; drhodt [n] kg/(m³ s) (with summation density:
    the continuity rate, used only to carry ρ over half a step); dxdt [n, d] m/s = the
    XSPH correction added to v in the drift (zero when off); rho [n] the density the rates
    used (summation result for fluid, extrapolated density for Adami walls, else input);
    mu_max [n] max_j of the approaching −μ_ij (4.22a) for the viscous criterion (4.42)."""

    dvdt: jax.Array
    drhodt: jax.Array
    dxdt: jax.Array
    rho: jax.Array
    mu_max: jax.Array


def _safe_sqrt(x2):
    pos = x2 > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x2, 1.0)), 0.0)


def _safe_inv(M, dim):
    """Batched inverse [n, d, d]; rows with a near-singular M (free surface, isolated
    particles) fall back to the identity (plain, unrenormalised gradient) — double-where."""
    eye = jnp.eye(dim, dtype=M.dtype)
    det = jnp.linalg.det(M)
    ok = jnp.abs(det) > 1e-3
    Ms = jnp.where(ok[:, None, None], M, eye)
    return jnp.where(ok[:, None, None], jnp.linalg.inv(Ms), eye)


def _take(c, j):
    """Neighbour values c[j] of slot indices j in [0, n] (n = the empty-slot sentinel,
    clamped to n - 1: callers mask those slots). mode="clip" lets XLA:CPU emit a plain
    clamped gather, without jnp's select on negative indices (2k dam-break step: see
    docs/architecture.md, array layout)."""
    return jnp.take(c, j, mode="clip")


def _cols(a):
    """Per-particle array [n] or [n, d] -> scalar [n] or tuple of d columns [n]."""
    return a if a.ndim == 1 else tuple(a[:, k] for k in range(a.shape[1]))


def _rows(v, sl):
    """Rows ``sl`` of a tuple vector, broadcast against the slab: tuple of [m, 1]."""
    return tuple(c[sl, None] for c in v)


def _ksum(v):
    """Σ over the neighbour axis of a slab scalar [m, K] or tuple vector -> [m] / [m, d]."""
    if isinstance(v, tuple):
        return jnp.stack([jnp.sum(c, axis=1) for c in v], axis=-1)
    return jnp.sum(v, axis=1)


def _sel(mask, v, other):
    """Componentwise where(mask, v, other) on tuple vectors (other a tuple or scalar)."""
    oth = other if isinstance(other, tuple) else (other,) * len(v)
    return tuple(jnp.where(mask, a, b) for a, b in zip(v, oth))


def _moment(w, a, b):
    """M [m, d, d] with M_pq = Σ_k w a_p b_q over the slab (tuple vectors a, b)."""
    d = len(a)
    return jnp.stack([jnp.stack([jnp.sum(w * a[p_] * b[q], axis=1) for q in range(d)], -1)
                      for p_ in range(d)], -2)


def _matvec(L, v):
    """L [m, d, d] applied to the tuple vector v of slab components [m, K]."""
    d = len(v)
    return tuple(sum(L[:, p_, q][:, None] * v[q] for q in range(d)) for p_ in range(d))


ROW_BLOCK = 2560
MAX_BLOCKS = 4


def fluid_blocks(n_fluid: int, row_block: int | None = None, max_blocks: int | None = None):
    """Static row ranges [(r0, r1)] of the fluid passes: ceil(n_fluid / row_block) blocks,
    at most ``max_blocks``, of near-equal size (none for n_fluid = 0). None: the module's
    ROW_BLOCK / MAX_BLOCKS (read at trace time)."""
    if not n_fluid:
        return []
    row_block = ROW_BLOCK if row_block is None else row_block
    max_blocks = MAX_BLOCKS if max_blocks is None else max_blocks
    require(int(row_block) >= 1, "row_block", row_block, "an integer >= 1")
    require(int(max_blocks) >= 1, "max_blocks", max_blocks, "an integer >= 1")
    nb = min(max(1, -(-int(n_fluid) // int(row_block))), int(max_blocks))
    cuts = [int(n_fluid) * i // nb for i in range(nb + 1)]
    return [(cuts[i], cuts[i + 1]) for i in range(nb)]


def make_rates(cfg, n_fluid=None, wall_slots=None, row_block=None, max_blocks=None):
    """Factory: the fused rate function of the static config ``cfg`` (SPHConfig).

    n_fluid: static number of fluid particles when the particles are ordered fluid first
    (``kind[:n_fluid] == FLUID``, all others walls; builders and scenes do this, see
    :func:`fluid_count`). The wall extrapolation (Adami) then runs over the wall rows
    only and the momentum/continuity pass over the fluid rows only (walls get no
    acceleration; their ``mu_max`` is returned as 0: it only enters fluid time-step
    limits). ``None``: one pass over all rows, any ordering. Results are identical to
    round-off either way.

    wall_slots: with ``n_fluid``, the wall rows of ``idx`` hold only their fluid
    neighbours, in their first ``wall_slots`` slots (split lists of
    :mod:`mfjax.sph.cache`, for walls that read only fluid neighbours): the wall pass
    runs on those slots and needs no fluid/wall test of its neighbours.

    Slab layout: every pair quantity is an [m, K] array, vectors are tuples of d such
    arrays (component split, see the module docstring).

    row_block, max_blocks: with ``n_fluid``, the fluid rows are evaluated in
    :func:`fluid_blocks` (independent slabs of about ``row_block`` rows, at most
    ``max_blocks`` of them; None: ROW_BLOCK / MAX_BLOCKS; see the module docstring)."""
    kern = get_kernel(cfg.kernel, cfg.dim)
    h = cfg.h
    # kernel-gradient correction of the reference lattice (SPHConfig.kernel_correction):
    # a static constant, folded by XLA into the kernel's normalisation
    ws, gs = cfg.kernel_scales
    cw = kern.sigma() / h**cfg.dim * ws  # W' = cw f(q), ∇W' = cf f'(q)/q x_ij
    cf = kern.sigma() / h ** (cfg.dim + 2) * gs
    hs = cfg.h_smooth
    dim = cfg.dim
    visc = set(cfg.viscosity)
    per = np.asarray(cfg.periodic)
    box = np.asarray(cfg.hi) - np.asarray(cfg.lo)
    adami = cfg.wall_pressure == "adami"
    summation = cfg.density == "summation"
    renorm = cfg.density == "continuity_renormalised"
    wall_cont = cfg.wall_pressure == "continuity"
    segs = np.asarray(cfg.wall_segments, float).reshape(-1, 2, 2) if cfg.repulsion == "lj_lines" else None
    monaghan = "monaghan" in visc
    # pass 1 on fluid rows / on wall rows
    fluid_p1 = summation or "vnr" in visc or cfg.delta_sph == "antuono"
    wall_p1 = adami or cfg.no_slip or (summation and wall_cont)

    split = wall_slots is not None and n_fluid is not None
    if split and not walls_read_fluid_only(cfg):
        raise ValueError("wall_slots: continuity walls read all their neighbours")

    def slab(xc, idx, r0, r1, n, cols, k=None):
        """Geometry of rows r0:r1 (static): valid [m, K], safe j, x_ij (tuple), r2, r, W,
        F (∇W = F x_ij), gradW (tuple), and the neighbour values {name: [m, K] or tuple of [m, K]} of the
        per-particle ``cols`` ({name: [n] or tuple of [n]}), one gather per column.
        k: only the first k slots (static)."""
        ix = idx[r0:r1] if k is None else idx[r0:r1, :k]
        valid = ix < n
        j = ix  # the sentinel n is clamped to n - 1 by _take; every use is masked by valid
        g = {k: (tuple(_take(c_, j) for c_ in c) if isinstance(c, tuple) else _take(c, j))
             for k, c in cols.items()}
        x_ij = []
        for a in range(dim):
            d = xc[a][r0:r1, None] - _take(xc[a], j)
            if per[a]:
                d = minimum_image_axis(d, box[a])
            x_ij.append(d)
        x_ij = tuple(x_ij)
        r2 = terms._dot(x_ij, x_ij)
        r = _safe_sqrt(r2)
        # Kernel.w / Kernel.f_ij with the lattice factors folded into their normalisation
        # constants (one Python float each), so the correction adds no operation
        q, inside = kern._q(r, h)
        inside = inside & valid
        W = jnp.where(inside, cw * kern.f(q), 0.0)
        F = jnp.where(inside, cf * kern.df_over_q(q), 0.0)
        gradW = terms._scale(F, x_ij)
        return valid, j, x_ij, r2, r, W, F, gradW, g

    def rates(x, v, rho, mass, kind, t, idx, p) -> Rates:
        n = x.shape[0]
        if n_fluid is None:
            blocks = [(0, n, "mixed")]
        else:
            nf = int(n_fluid)
            if not 0 <= nf <= n:
                raise ValueError(f"n_fluid = {nf} not in [0, n = {n}]")
            blocks = [(a, b, "fluid") for a, b in fluid_blocks(nf, row_block, max_blocks)]
            blocks += [(nf, n, "wall")] if n > nf else []
        xc, vc = _cols(x), _cols(v)
        fluid = kind == FLUID
        wall = ~fluid
        fl_f = fluid.astype(x.dtype)
        a_body = body.body_acceleration(cfg.body_accel, t, p)
        g_tot = p.g + a_body
        moving = kind == MOVING_WALL
        a_wall = a_body if cfg.walls_follow_body else jnp.zeros_like(a_body)
        p_in = eos.pressure(cfg.eos, rho, p)

        # ---------------- pass 1 ------------------------------------------------------
        # per-particle results of each block, concatenated afterwards
        out1 = {"rho": [], "p": [], "v": [], "p_eff": [], "grad_rho": []}
        for r0, r1, bk in blocks:
            sl = slice(r0, r1)
            rho_i, p_i = rho[sl], p_in[sl]
            do_f = fluid_p1 and bk != "wall"
            do_w = wall_p1 and bk != "fluid"
            fluid_only = split and bk == "wall"  # the list holds fluid neighbours only
            if do_f or do_w:
                cols = {} if fluid_only else {"fl": fl_f}
                if summation or do_f:
                    cols["m"] = mass
                if (do_f and ("vnr" in visc)) or (do_w and cfg.no_slip):
                    cols["v"] = vc
                if (do_f and cfg.delta_sph == "antuono") or (do_w and adami and not summation):
                    cols["rho"] = rho
                if do_w and adami and not summation:
                    cols["p"] = p_in
                valid, j, x_ij, r2, r, W, _, gradW, g = slab(
                    xc, idx, r0, r1, n, cols, int(wall_slots) if fluid_only else None)
                fl_i, wl_i = fluid[sl], wall[sl]
                fl_j = valid if fluid_only else (g["fl"] > 0.5) & valid
                m_j = g.get("m")
            if summation and (do_f or (do_w and wall_cont)):
                rho_s = jnp.sum(m_j * W, axis=1)  # (4.31), self included
                rho_i = jnp.where(fl_i | wall_cont, rho_s, rho_i)
                p_i = eos.pressure(cfg.eos, rho_i, p)
            out1["rho"].append(rho_i)
            out1["p"].append(p_i)
            out1.setdefault("geo", []).append(
                (valid, j, x_ij, r2, W, gradW, fl_j, m_j, g) if (do_f or do_w) else None)
            out1.setdefault("flags", []).append((do_f, do_w))
        rho_1 = jnp.concatenate(out1["rho"]) if len(blocks) > 1 else out1["rho"][0]
        p_1 = jnp.concatenate(out1["p"]) if len(blocks) > 1 else out1["p"][0]
        for bi, (r0, r1, bk) in enumerate(blocks):
            sl = slice(r0, r1)
            rho_i, p_i, v_vis = out1["rho"][bi], out1["p"][bi], v[sl]
            do_f, do_w = out1["flags"][bi]
            geo = out1["geo"][bi]
            if geo is not None:
                valid, j, x_ij, r2, W, gradW, fl_j, m_j, g = geo
                fl_i, wl_i = fluid[sl], wall[sl]
            if do_w and (adami or cfg.no_slip):
                Wf = jnp.where(fl_j, W, 0.0)
                sW = jnp.sum(Wf, axis=1)
                has = wl_i & (sW > 0)
                sW_s = jnp.where(has, sW, 1.0)
            if do_w and adami:
                # Adami et al. 2012 eq. 27: p_w = [Σ_f p_f W + (g − a_w)·Σ_f ρ_f x_wf W] / Σ_f W
                # (with summation density: the *summation* fluid values of the neighbours)
                rho_j, p_j = (_take(rho_1, j), _take(p_1, j)) if summation else (g["rho"], g["p"])
                sp = jnp.sum(p_j * Wf, axis=1)
                srx = _ksum(terms._scale(rho_j * Wf, x_ij))  # [m, d]
                aw = jnp.where(moving[sl, None], a_wall, 0.0)
                pw = jnp.where(has, (sp + terms._dot(g_tot - aw, srx)) / sW_s, p.p0)
                p_i = jnp.where(wl_i, pw, p_i)
                rho_i = jnp.where(wl_i, eos.density(cfg.eos, pw, p), rho_i)
            if do_w and cfg.no_slip:
                # Adami eq. 22/23: ghost velocity 2 v_w − ṽ_f, ṽ_f the Shepard fluid velocity
                vt = _ksum(terms._scale(Wf, g["v"])) / sW_s[:, None]
                v_vis = jnp.where((wl_i & has)[:, None], 2.0 * v[sl] - vt, v_vis)
            p_eff = p_i
            grad_rho = None
            if do_f and "vnr" in visc:
                v_ij = terms._vadd(_rows(vc, sl), terms._neg(g["v"]))
                div = -jnp.sum(terms.continuity(m_j, v_ij, gradW), axis=1) / rho_i
                c_i0 = eos.sound_speed(cfg.eos, rho_i, p)
                q_i = jnp.where(fl_i, terms.vnr_q(div, rho_i, c_i0, cfg.dx, p.a1, p.a2), 0.0)
                p_eff = p_i + q_i
            if cfg.delta_sph == "antuono":
                if do_f:
                    # the pass-1 density of the neighbours is the input density (continuity)
                    ffm = jnp.where(fl_j & fl_i[:, None], m_j / g["rho"], 0.0)
                    # M_i = Σ V_j ∇_iW_ij ⊗ x_ji, ⟨∇ρ⟩_i = M_i⁻¹ Σ V_j (ρ_j − ρ_i) ∇_iW_ij
                    M = _moment(ffm, gradW, terms._neg(x_ij))
                    gr = _ksum(terms._scale(ffm * (g["rho"] - rho_i[:, None]), gradW))
                    grad_rho = jnp.einsum("nab,nb->na", _safe_inv(M, dim), gr)  # [m, d]
                else:  # wall rows: Antuono's gradient is only used between fluid pairs
                    grad_rho = jnp.zeros((r1 - r0, dim), x.dtype)
            out1["rho"][bi], out1["p"][bi] = rho_i, p_i
            out1["v"].append(v_vis)
            out1["p_eff"].append(p_eff)
            out1["grad_rho"].append(grad_rho)

        def cat(name):
            a = out1[name]
            return a[0] if len(a) == 1 else jnp.concatenate(a)

        rho_i_all, p_eff_all, v_vis_all = cat("rho"), cat("p_eff"), cat("v")
        grad_rho_all = cat("grad_rho") if cfg.delta_sph == "antuono" else None
        # every row's pass-1 pressure is the EOS pressure of its pass-1 density (fluid rows:
        # p(ρ); Adami wall rows: ρ = ρ(p_w)), so c follows from it without a second pow
        c_all = (eos.sound_speed_from_pressure(cfg.eos, rho_i_all, cat("p"), p)
                 if monaghan else None)

        # ---------------- pass 2 ------------------------------------------------------
        dvdt_b, drho_b, dxdt_b, mu_b = [], [], [], []
        for r0, r1, bk in blocks:
            sl = slice(r0, r1)
            m_rows = r1 - r0
            if bk == "wall" and not wall_cont:
                # walls: no acceleration (moving walls follow a(t)), no density rate
                dvdt_b.append(jnp.broadcast_to(
                    jnp.where(moving[sl, None], a_wall, 0.0), (m_rows, dim)).astype(x.dtype))
                drho_b.append(jnp.zeros((m_rows,), x.dtype))
                dxdt_b.append(jnp.zeros((m_rows, dim), x.dtype))
                mu_b.append(jnp.zeros((m_rows,), x.dtype))
                continue
            cols = {"v": vc, "m": mass, "fl": fl_f, "rho": rho_i_all, "p": p_eff_all}
            if monaghan:
                cols["c"] = c_all
            if cfg.no_slip:
                cols["vv"] = _cols(v_vis_all)
            if cfg.delta_sph == "antuono" and not summation:
                cols["grho"] = _cols(grad_rho_all)
            valid, j, x_ij, r2, r, W, F, gradW, g = slab(xc, idx, r0, r1, n, cols)
            fl_i = fluid[sl]
            fl_j = (g["fl"] > 0.5) & valid
            m_j = g["m"]
            v_ij = terms._vadd(_rows(vc, sl), terms._neg(g["v"]))
            rho_i, p_eff = rho_i_all[sl], p_eff_all[sl]
            rho_j, p_j = g["rho"], g["p"]
            if renorm and bk != "wall":
                # L_i = M_i⁻¹, M_i = Σ_j V_j x_ji ⊗ ∇_iW_ij over the neighbours of the
                # continuity sum (fluid rows; near-singular rows fall back to L = I)
                Vj = jnp.where(valid, m_j / rho_j, 0.0)
                Mc = _moment(Vj, terms._neg(x_ij), gradW)
                Mc = jnp.where(fl_i[:, None, None], Mc, jnp.eye(dim, dtype=x.dtype))
                gradW_c = _matvec(_safe_inv(Mc, dim), gradW)
                drho = jnp.sum(terms.continuity(m_j, v_ij, gradW_c), axis=1)
            else:
                # m_j v_ij·(F x_ij) with F folded into the scalar factor: the ∇W components
                # are then never materialised as [m, K] arrays (XLA:CPU writes an operand
                # shared by several reductions to memory: measured 19.6 → 15 ms)
                drho = jnp.sum(terms.continuity(m_j * F, v_ij, x_ij), axis=1)
            if bk == "wall":  # wall rows with wall_pressure = "continuity": ρ̇ only
                dvdt_b.append(jnp.broadcast_to(
                    jnp.where(moving[sl, None], a_wall, 0.0), (m_rows, dim)).astype(x.dtype))
                drho_b.append(jnp.zeros_like(drho) if summation else drho)
                dxdt_b.append(jnp.zeros((m_rows, dim), x.dtype))
                mu_b.append(jnp.zeros((m_rows,), x.dtype))
                continue
            # the pair accelerations that are scalar multiples of ∇W = F x_ij (pressure
            # 4.51b, Π 4.23) are summed into one coefficient per slab entry and multiply
            # x_ij once (same reason as above); the others are added as vectors
            coef = terms.pressure_coef(m_j, p_eff[:, None], rho_i[:, None], p_j, rho_j)
            v_vis = v_vis_all[sl]
            vv_ij = (terms._vadd(_rows(_cols(v_vis), slice(None)), terms._neg(g["vv"]))
                     if cfg.no_slip else v_ij)
            mu_max = jnp.zeros((m_rows,), x.dtype)
            if monaghan:
                c_i = c_all[sl]
                pi, mu = terms.monaghan_pi(vv_ij, x_ij, r2, 0.5 * (c_i[:, None] + g["c"]),
                                           0.5 * (rho_i[:, None] + rho_j), hs, p.alpha, p.beta)
                coef = coef + terms.viscous_coef(m_j, pi)
                mu_max = jnp.max(jnp.where(valid, mu, 0.0), axis=1)
            acc_pair = terms._scale(coef * F, x_ij)
            if "laminar" in visc:
                acc_pair = terms._vadd(acc_pair, terms.laminar_morris(
                    m_j, rho_i[:, None], rho_j, p.nu, vv_ij, F))
            if cfg.repulsion == "lj_particles":
                wl_j = (~fl_j) & valid
                lj = terms.lennard_jones(x_ij, r, p.lj_D, p.lj_r0)
                acc_pair = terms._vadd(acc_pair, _sel(wl_j, lj, 0.0))
            acc = _ksum(acc_pair)
            if cfg.repulsion == "lj_lines":
                a = jnp.asarray(segs[:, 0], x.dtype)[None]  # [1, S, 2]
                b = jnp.asarray(segs[:, 1], x.dtype)[None]
                vec, inside = terms.segment_distance(x[sl, None, :], a, b)  # [m, S, 2]
                rr = _safe_sqrt(jnp.sum(vec * vec, axis=-1))
                lj = terms.lennard_jones(vec, rr, p.lj_D, p.lj_r0)
                acc = acc + jnp.sum(jnp.where(inside[..., None], lj, 0.0), axis=1)
            acc = acc + g_tot
            wall_acc = jnp.where(moving[sl, None], a_wall, 0.0)
            dvdt_b.append(jnp.where(fl_i[:, None], acc, wall_acc))
            if summation:
                # not integrated: carries the summation density from the midpoint to t_{n+1}
                drhodt = jnp.where(fl_i, drho, 0.0)
            else:
                ff = fl_j & fl_i[:, None]
                if cfg.delta_sph in ("molteni", "fourtakas"):
                    dh = (terms.hydrostatic_jump(x_ij, g_tot, p.rho0, p.c0)
                          if cfg.delta_sph == "fourtakas" else 0.0)
                    dd = terms.delta_molteni(m_j, rho_i[:, None], rho_j, x_ij, r2, gradW, hs,
                                             p.c0, p.delta, dh)
                    drho = drho + jnp.sum(jnp.where(ff, dd, 0.0), axis=1)
                elif cfg.delta_sph == "antuono":
                    dd = terms.delta_antuono(m_j, rho_i[:, None], rho_j,
                                             _rows(_cols(grad_rho_all), sl), g["grho"],
                                             x_ij, r2, gradW, hs, p.c0, p.delta)
                    drho = drho + jnp.sum(jnp.where(ff, dd, 0.0), axis=1)
                drhodt = drho if wall_cont else jnp.where(fl_i, drho, 0.0)
            drho_b.append(drhodt)
            if cfg.xsph:
                corr = _ksum(terms.xsph(m_j, rho_i[:, None], rho_j, v_ij, W, p.eps_xsph))
                dxdt_b.append(jnp.where(fl_i[:, None], corr, 0.0))
            else:
                dxdt_b.append(jnp.zeros((m_rows, dim), x.dtype))
            mu_b.append(mu_max)

        def cat2(a):
            return a[0] if len(a) == 1 else jnp.concatenate(a)

        return Rates(dvdt=cat2(dvdt_b), drhodt=cat2(drho_b), dxdt=cat2(dxdt_b),
                     rho=rho_i_all, mu_max=cat2(mu_b))

    return rates


def fluid_count(kind):
    """Host: the static fluid count of a fluid-first ``kind`` array [n] (numpy or a
    concrete jax array), or None when the particles are not ordered fluid first (then
    :func:`make_rates` runs over all rows)."""
    k = np.asarray(kind)
    fl = k == FLUID
    nf = int(fl.sum())
    return nf if bool(np.all(fl[:nf])) else None
