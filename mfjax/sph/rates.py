"""Fused evaluation of all enabled SPH rates over the [n, K] neighbour slab.

``make_rates(config, ..., extra_terms=(), load=False)`` returns
``rates(x, v, rho, mass, kind, t, idx, params, wall_accel=None) -> Rates``. The static
config decides which terms exist (a scene pays only for what it enables); pass 2 is
generated from the term list of :mod:`mfjax.sph.physics` (the protocol and one module per
term), all terms evaluated on the same gathered slab so XLA fuses them into (at most) two
passes; :mod:`mfjax.sph.reference` evaluates the same list per pair (the equality test):

pass 1 (built in, only when needed): summation density (4.31), wall pressure/velocity
  extrapolated from the fluid (Adami, Hu & Adams 2012 eqs. 22, 27, 28), ∇·v for von
  Neumann–Richtmyer, the renormalised density gradient of Antuono et al. 2010;
pass 2 (the term list): momentum (4.51b with 4.21–4.23, 4.18–4.19, Morris 4.17),
  continuity (4.51a; with ``density = "continuity_renormalised"`` the kernel gradient of
  the continuity sum is corrected by L_i = M_i⁻¹, M_i = Σ_j V_j x_ji ⊗ ∇_iW_ij (Randles &
  Libersky 1996, Bonet & Lok 1999; Vila 1999 / Oger et al. 2007), which makes the discrete
  ∇·v exact for linear velocity fields on any particle arrangement), δ-SPH, XSPH (4.25),
  Lennard-Jones wall repulsion (4.27, 4.28), gravity and a(t), and the caller's terms.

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
from . import body, eos
from . import terms as T
from .physics import Pair, PairTerm, Particle, ParticleTerm, term_list
from .cache import walls_read_fluid_only
from .state import FLUID, MOVING_WALL


class Rates(NamedTuple):
    """Rates at one state. dvdt [n, d] m/s²; drhodt [n] kg/(m³ s) (with summation density:
    the continuity rate, used only to carry ρ over half a step); dxdt [n, d] m/s = the
    XSPH correction added to v in the drift (zero when off); rho [n] the density the rates
    used (summation result for fluid, extrapolated density for Adami walls, else input);
    mu_max [n] max_j of the approaching −μ_ij (4.22a) for the viscous criterion (4.42);
    load [n, d] N (per unit depth in 2-D) the force the fluid's pair terms exert on each
    wall particle, −Σ_i m_i a_i←w (zero on fluid rows; computed with
    ``make_rates(load=True)``, else zeros)."""

    dvdt: jax.Array
    drhodt: jax.Array
    dxdt: jax.Array
    rho: jax.Array
    mu_max: jax.Array
    load: jax.Array


def _safe_sqrt(x2):
    pos = x2 > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, x2, 1.0)), 0.0)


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
    """Σ over the neighbour axis of a slab scalar [m, K], tuple vector or tuple-of-tuples
    matrix -> [m] / [m, d] / [m, d, d]; a dict of such values entry by entry."""
    if isinstance(v, dict):
        return {k: _ksum(c) for k, c in v.items()}
    if isinstance(v, tuple):
        return jnp.stack([_ksum(c) for c in v], axis=-2 if isinstance(v[0], tuple) else -1)
    return jnp.sum(v, axis=1)


def _moment(w, a, b):
    """M [m, d, d] with M_pq = Σ_k w a_p b_q over the slab (tuple vectors a, b)."""
    d = len(a)
    return jnp.stack([jnp.stack([jnp.sum(w * a[p_] * b[q], axis=1) for q in range(d)], -1)
                      for p_ in range(d)], -2)


def _mask(mask, v):
    """where(mask, v, 0) on a slab scalar or (nested) tuple or dict of slabs."""
    if isinstance(v, dict):
        return {k: _mask(mask, c) for k, c in v.items()}
    if isinstance(v, tuple):
        return tuple(_mask(mask, c) for c in v)
    return jnp.where(mask, v, 0.0)


def _row_view(a, sl):
    """Rows ``sl`` of a per-particle column ([n] or tuple of [n]) as the i side of a slab."""
    return tuple(c[sl, None] for c in a) if isinstance(a, tuple) else a[sl, None]


def _row_bcast(a):
    """A row value [m], [m, d] or [m, d, d] as the i side of a slab ([m, 1] entries,
    vectors and matrices as (nested) tuples, like the slab values)."""
    if a is None or isinstance(a, tuple):
        return a
    if a.ndim == 1:
        return a[:, None]
    if a.ndim == 2:
        return tuple(a[:, k, None] for k in range(a.shape[1]))
    return tuple(tuple(a[:, p_, q, None] for q in range(a.shape[2])) for p_ in range(a.shape[1]))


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


def make_rates(cfg, n_fluid=None, wall_slots=None, row_block=None, max_blocks=None, *,
               extra_terms=(), load=False):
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
    ``max_blocks`` of them; None: ROW_BLOCK / MAX_BLOCKS; see the module docstring).

    extra_terms: :class:`mfjax.sph.physics.PairTerm` / ``ParticleTerm`` objects evaluated
    after the config's built-in terms (:func:`mfjax.sph.physics.term_list`), in the same
    fused pass 2.
    load: also return ``Rates.load``, the force of the fluid on each wall particle.

    The returned ``rates(x, v, rho, mass, kind, t, idx, params, wall_accel=None)``:
    wall_accel [n, d] (optional) the acceleration of the wall particles in Adami's
    pressure extrapolation (eq. 27), replacing the moving walls' a(t) (caller-driven
    walls, :func:`mfjax.sph.run.make_step` ``boundary``)."""
    all_terms = term_list(cfg, extra_terms)
    pair_terms = [t for t in all_terms if isinstance(t, PairTerm)]
    part_terms = [t for t in all_terms if isinstance(t, ParticleTerm)]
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
    monaghan = "monaghan" in visc
    # pass 1 on fluid rows / on wall rows
    fluid_p1 = summation or "vnr" in visc or cfg.delta_sph == "antuono"
    wall_p1 = adami or cfg.no_slip or (summation and wall_cont)

    split = wall_slots is not None and n_fluid is not None
    if split and not walls_read_fluid_only(cfg):
        raise ValueError("wall_slots: continuity walls with summation density read all their neighbours")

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
        r2 = T.dot(x_ij, x_ij)
        r = _safe_sqrt(r2)
        # Kernel.w / Kernel.f_ij with the lattice factors folded into their normalisation
        # constants (one Python float each), so the correction adds no operation
        q, inside = kern._q(r, h)
        inside = inside & valid
        W = jnp.where(inside, cw * kern.f(q), 0.0)
        F = jnp.where(inside, cf * kern.df_over_q(q), 0.0)
        gradW = T.scale(F, x_ij)
        return valid, j, x_ij, r2, r, W, F, gradW, g

    def rates(x, v, rho, mass, kind, t, idx, p, wall_accel=None) -> Rates:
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
        if wall_cont:  # dynamic boundary walls push but never pull (eos.no_tension_floor)
            rho = jnp.where(wall, eos.no_tension_floor(rho, p), rho)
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
                if wall_cont:
                    rho_s = jnp.where(wl_i, eos.no_tension_floor(rho_s, p), rho_s)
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
                srx = _ksum(T.scale(rho_j * Wf, x_ij))  # [m, d]
                aw = (jnp.where(moving[sl, None], a_wall, 0.0) if wall_accel is None
                      else wall_accel[sl])
                pw = jnp.where(has, (sp + T.dot(g_tot - aw, srx)) / sW_s, p.p0)
                if cfg.wall_no_tension:  # walls push, never pull (SPHConfig.wall_no_tension)
                    pw = jnp.maximum(pw, p.p0)
                p_i = jnp.where(wl_i, pw, p_i)
                rho_i = jnp.where(wl_i, eos.density(cfg.eos, pw, p), rho_i)
            if do_w and cfg.no_slip:
                # Adami eq. 22/23: ghost velocity 2 v_w − ṽ_f, ṽ_f the Shepard fluid velocity
                vt = _ksum(T.scale(Wf, g["v"])) / sW_s[:, None]
                v_vis = jnp.where((wl_i & has)[:, None], 2.0 * v[sl] - vt, v_vis)
            p_eff = p_i
            grad_rho = None
            if do_f and "vnr" in visc:
                v_ij = T.vadd(_rows(vc, sl), T.neg(g["v"]))
                div = -jnp.sum(T.continuity(m_j, v_ij, gradW), axis=1) / rho_i
                c_i0 = eos.sound_speed(cfg.eos, rho_i, p)
                q_i = jnp.where(fl_i, T.vnr_q(div, rho_i, c_i0, cfg.dx, p.a1, p.a2), 0.0)
                p_eff = p_i + q_i
            if cfg.delta_sph == "antuono":
                if do_f:
                    # the pass-1 density of the neighbours is the input density (continuity)
                    ffm = jnp.where(fl_j & fl_i[:, None], m_j / g["rho"], 0.0)
                    # M_i = Σ V_j ∇_iW_ij ⊗ x_ji, ⟨∇ρ⟩_i = M_i⁻¹ Σ V_j (ρ_j − ρ_i) ∇_iW_ij
                    M = _moment(ffm, gradW, T.neg(x_ij))
                    gr = _ksum(T.scale(ffm * (g["rho"] - rho_i[:, None]), gradW))
                    grad_rho = jnp.einsum("nab,nb->na", T.safe_inv(M), gr)  # [m, d]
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

        # ---------------- pass 2: the term list (mfjax.sph.physics) --------------------
        # the columns terms may read (pass-1 results); each is gathered once per slab
        table = {"m": mass, "rho": rho_i_all, "p": p_eff_all, "v": vc}
        if monaghan:
            table["c"] = c_all
        table["vv"] = _cols(v_vis_all) if cfg.no_slip else vc
        if cfg.delta_sph == "antuono":
            table["grho"] = _cols(grad_rho_all)
        dvdt_b, drho_b, dxdt_b, mu_b = [], [], [], []
        load_all = None
        for r0, r1, bk in blocks:
            sl = slice(r0, r1)
            m_rows = r1 - r0
            wall_acc = jnp.broadcast_to(jnp.where(moving[sl, None], a_wall, 0.0),
                                        (m_rows, dim)).astype(x.dtype)
            zeros, zeros_d = jnp.zeros((m_rows,), x.dtype), jnp.zeros((m_rows, dim), x.dtype)
            # wall rows: no acceleration (moving walls follow a(t)); a density rate only
            # from the terms that act on all rows (continuity walls)
            active = pair_terms if bk != "wall" else [t for t in pair_terms if t.rows == "all"]
            if bk == "wall" and not (active and wall_cont):
                dvdt_b.append(wall_acc)
                drho_b.append(zeros)
                dxdt_b.append(zeros_d)
                mu_b.append(zeros)
                continue
            reads = sorted(set().union(*(t.reads for t in active)))
            src = {c: ("v" if c == "vv" and not cfg.no_slip else c) for c in reads}
            cols = {c: table[c] for c in sorted(set(src.values()))}
            cols["fl"] = fl_f
            fluid_only = split and bk == "wall"  # wall rows of split lists: fluid slots only
            valid, j, x_ij, r2, r, W, F, gradW, g = slab(
                xc, idx, r0, r1, n, cols, int(wall_slots) if fluid_only else None)
            fl_i = fluid[sl]
            fl_j = (g["fl"] > 0.5) & valid
            P = Pair(x_ij, r2, r, W, F, valid, fl_i[:, None], fl_j,
                     {c: _row_view(table[src[c]], sl) for c in reads},
                     {c: g[src[c]] for c in reads}, g_tot)
            masks = {"all": None, "fluid": fl_j & fl_i[:, None], "wall": (~fl_j) & valid}
            coef = vec = drho_p = dx_p = mu_max = None
            for term in active:
                mask = masks[term.pairs]
                if bk == "mixed" and wall_cont and term.rows == "fluid" and term.adds == "drho":
                    mask = fl_i[:, None] if mask is None else mask & fl_i[:, None]
                if wall_cont and term.rows == "all" and not fluid_only and bk != "fluid":
                    # a wall row sums over its fluid neighbours only (as DualSPHysics' and
                    # PySPH's dynamic boundaries): wall–wall pairs of a rigid wall add 0
                    wf = fl_j if bk == "wall" else fl_j | fl_i[:, None]
                    mask = wf if mask is None else mask & wf
                row = None
                if term.row_sums is not None:
                    S = _ksum(_mask(valid if mask is None else mask, term.row_sums(P, p)))
                    row = _row_bcast(term.row_finish(S, fl_i, p))
                out = term.pair(P, p, row)
                if term.mu_max:
                    out, mu = out
                    mu = jnp.max(jnp.where(valid, mu, 0.0), axis=1)
                    mu_max = mu if mu_max is None else jnp.maximum(mu_max, mu)
                if mask is not None:
                    out = _mask(mask, out)
                if term.adds == "grad_coef":
                    coef = out if coef is None else coef + out
                elif term.adds == "accel":
                    vec = out if vec is None else T.vadd(vec, out)
                elif term.adds == "drho":
                    drho_p = out if drho_p is None else drho_p + out
                else:
                    dx_p = out if dx_p is None else T.vadd(dx_p, out)
            drho = zeros if drho_p is None else jnp.sum(drho_p, axis=1)
            if bk == "wall":  # continuity walls: ρ̇ only
                dvdt_b.append(wall_acc)
                drho_b.append(zeros if summation else drho)
                dxdt_b.append(zeros_d)
                mu_b.append(zeros)
                continue
            # the ∇W-parallel accelerations (pressure 4.51b, Π 4.23) were summed into one
            # coefficient per slab entry: ∇W = F x_ij is multiplied once (see continuity)
            acc_pair = None if coef is None else T.scale(coef * F, x_ij)
            if vec is not None:
                acc_pair = vec if acc_pair is None else T.vadd(acc_pair, vec)
            acc = zeros_d if acc_pair is None else _ksum(acc_pair)
            if load and acc_pair is not None:
                # Newton's third law, pair by pair: wall j receives −m_i a_i←j
                wl_j = masks["wall"] & fl_i[:, None]
                mi = mass[sl, None]
                f = jnp.stack([jnp.zeros((n,), x.dtype).at[j].add(
                    jnp.where(wl_j, -(mi * c_), 0.0), mode="drop") for c_ in acc_pair], -1)
                load_all = f if load_all is None else load_all + f
            corr = None if dx_p is None else _ksum(dx_p)
            I = Particle(x[sl], v[sl], rho_i_all[sl], t, g_tot)
            for term in part_terms:
                out = term.fn(I, p)
                if term.adds == "accel":
                    acc = acc + out
                elif term.adds == "drho":
                    drho = drho + (jnp.where(fl_i, out, 0.0) if wall_cont else out)
                else:
                    corr = out if corr is None else corr + out
            dvdt_b.append(jnp.where(fl_i[:, None], acc, wall_acc))
            if summation:
                # not integrated: carries the summation density from the midpoint to t_{n+1}
                drho_b.append(jnp.where(fl_i, drho, 0.0))
            else:
                drho_b.append(drho if wall_cont else jnp.where(fl_i, drho, 0.0))
            dxdt_b.append(zeros_d if corr is None else
                          jnp.where(fl_i[:, None], jnp.broadcast_to(corr, (m_rows, dim)), 0.0))
            mu_b.append(zeros if mu_max is None else mu_max)

        def cat2(a):
            return a[0] if len(a) == 1 else jnp.concatenate(a)

        if load_all is None:
            load_all = jnp.zeros((n, dim), x.dtype)
        return Rates(dvdt=cat2(dvdt_b), drhodt=cat2(drho_b), dxdt=cat2(dxdt_b),
                     rho=rho_i_all, mu_max=cat2(mu_b), load=load_all)

    return rates


def fluid_count(kind):
    """Host: the static fluid count of a fluid-first ``kind`` array [n] (numpy or a
    concrete jax array), or None when the particles are not ordered fluid first (then
    :func:`make_rates` runs over all rows)."""
    k = np.asarray(kind)
    fl = k == FLUID
    nf = int(fl.sum())
    return nf if bool(np.all(fl[:nf])) else None
