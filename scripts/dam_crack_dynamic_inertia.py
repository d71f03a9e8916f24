"""How much the dynamic term of the interaction integral (inertia ρü and the body force
b = ρ(−a_h, −g)) changes K(t) of the stationary flaw in the dam_crack scene's dam under
the SPH load: one crack state with ``inertia=True``; the static form L u from the same u
(the rows L of the same state). Writes docs/validation/dam_crack_dynamic_inertia.json.

Run: PYTHONPATH=. python3 scripts/dam_crack_dynamic_inertia.py [--a0 1 2] [--dt 5e-4] [--t-end 0.05]
"""
from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import dam_crack_dynamic as D  # noqa: E402


def main():
    import jax.numpy as jnp

    from mfjax.fracture.criteria import mts
    from mfjax.fracture.dynamic import stationary_response

    ap = argparse.ArgumentParser()
    ap.add_argument("--a0", type=float, nargs="*", default=[1.0, 2.0])
    ap.add_argument("--dt", type=float, default=5e-4)
    ap.add_argument("--t-end", type=float, default=0.05)
    a = ap.parse_args()
    sc, md, st, static, face = D.setup()
    L, _ = D.loads()
    out = dict(dt=a.dt, t_end=a.t_end, load="SPH", cases=[])
    for a0 in a.a0:
        t0 = time.perf_counter()
        r = stationary_response(md.polygon, D.flaw(a0), md.h, static, list(md.essential),
                                md.params, st, [L["SPH"]], face, t_end=a.t_end, dt=a.dt,
                                basis=md.basis, plane=md.plane, modifier=md.modifier,
                                refinement=md.refinement, alpha=md.alpha, keep_u=True)
        Lu = np.asarray(jnp.einsum("kcen,tn->tkce", r.matrices.L, jnp.asarray(r.u[0])))
        KI_s, KII_s = Lu[:, 0, 0, 1], Lu[:, 1, 0, 1]
        KI_d, KII_d = r.K_I[0, :, 0, 1], r.K_II[0, :, 0, 1]
        ke_s = np.asarray(mts(KI_s, KII_s, True, 0.0)[1])
        ke_d = r.K_eq[0, :, 0, 1]
        case = dict(a0=a0, n_nodes=r.stage.problem.n_nodes, t=r.t.tolist(),
                    K_I_dyn=KI_d.tolist(), K_II_dyn=KII_d.tolist(), K_I_static_form=KI_s.tolist(),
                    K_II_static_form=KII_s.tolist(), K_eq_dyn=ke_d.tolist(),
                    K_eq_static_form=ke_s.tolist(), wall_s=time.perf_counter() - t0)
        out["cases"].append(case)
        print(f"a0 {a0}: {case['n_nodes']} nodes, max |ΔK_I| {np.max(np.abs(KI_d - KI_s)) / 1e6:.4f}, "
              f"max |ΔK_II| {np.max(np.abs(KII_d - KII_s)) / 1e6:.4f}, max K_eq dyn "
              f"{ke_d.max() / 1e6:.3f} vs static form {ke_s.max() / 1e6:.3f} MPa√m; first K_eq ≥ 1 "
              f"at {r.t[np.argmax(ke_d >= 1e6)] * 1e3:.2f} vs {r.t[np.argmax(ke_s >= 1e6)] * 1e3:.2f} ms "
              f"({case['wall_s']:.0f} s)", flush=True)
        (D.DOCS / "dam_crack_dynamic_inertia.json").write_text(json.dumps(out))


if __name__ == "__main__":
    main()
