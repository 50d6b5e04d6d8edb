"""Design sensitivities (issue 13): exact (implicit function theorem) against the solver itself.

    python benchmarks/bench_sensitivities.py                 # all sections
    python benchmarks/bench_sensitivities.py --section check

Sections
  check       hpam_core.sensitivities against Richardson-extrapolated central differences of
              the solver (one-sided on a bound: t = 0, alpha = 0), at free height (d eps) and
              fixed height (d force_n at eps = 0.1, h_max moving with eps held; one design also
              with the height held), on the three Table 1 designs and three others. Pass:
              relative error <= 1e-6, or absolute <= 1e-9 of the answer per unit where the
              derivative is zero. Steps: 1e-3 of the parameter's scale, widened (at most 30x)
              where the answer would move by less than 1e-5 of itself. ``fd_spread`` is the
              change of the differenced value when its step is divided by 3 (the differences'
              own error).
  compliant   the same check for the fiber-compliance model (solver option fiber_compliance),
              Table 1 a60 at eps = 0 (the paper's 184 N point), eps = 0.1 (also with the
              height held) and free height.
  identities  exact relations between the keys: Euler's theorem for the length scaling
              (degree 3 in r, h_max, t, d: eps invariant, F ~ length^2) and the stiffness
              scaling (degree 1 in p, Ogden moduli, E), t vs Ogden scale, E vs d.
  held        results with azimuth bounds (16) held: the solver itself cannot be differenced
              there (warm-started from such a result it leaves the bound for another maximum,
              see the section's note), so the reference is the same Richardson differences of
              a Newton-KKT re-solve with the result's active set held (exact gradient and
              Hessian, solved to round-off): a check of the bound terms of the tangent system.
  cost        time of sensitivities() (banded, and the dense reference) against one solve and
              against the differences, vs N up to 500, with the fitted exponent.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
import scipy.linalg as sla

from hpam_core import MuscleDesign, paper_design, preset, sensitivities, solve
from hpam_core.derivatives.sensitivity import (
    DIFFERENCE_OPTIONS,
    PARAMETERS,
    REL_TOL,
    ZERO_TOL,
    agreement,
    difference_sensitivities,
    on_lower_bound,
    parameter_scale,
    tangents,
)
from hpam_core.solver.kkt import kkt_point
from hpam_core.solver.problem import ChainProblem

P_KPA = 50.0
EPS_FIXED = 0.1

DESIGNS = {
    "table1-a60": preset("table1-a60"),
    "table1-a90": preset("table1-a90"),
    "table1-a120": preset("table1-a120"),
    "h/r=2 a60 t=0 no-bend": paper_design(2.0, 60.0, fiber_bending=False),
    "table1 alpha=0": MuscleDesign(alpha_deg=0.0),
    "r10 h30 a150 t=0.5": MuscleDesign(r_mm=10.0, h_max_mm=30.0, alpha_deg=150.0, t_mm=0.5),
}


def timed(fn, repeat=5):
    """Median CPU time of this process (s): steadier than wall time on a shared machine (the
    work is single-threaded: BLAS is limited to one thread) and the result."""
    ts, out = [], None
    for _ in range(repeat):
        t0 = time.process_time()
        out = fn()
        ts.append(time.process_time() - t0)
    return statistics.median(ts), out


def check(runs=None, extra: dict | None = None):
    """The check table for ``runs`` [(name, design, eps, hold)], solver options ``extra``."""
    opts = dict(DIFFERENCE_OPTIONS, **(extra or {}))
    if runs is None:
        print("== check: exact sensitivities vs Richardson differences of the solver")
        runs = [(name, d, eps, "eps") for name, d in DESIGNS.items() for eps in (None, EPS_FIXED)]
        runs.append(("table1-a60", DESIGNS["table1-a60"], EPS_FIXED, "h_mm"))
    print(f"   p = {P_KPA:g} kPa; solves with {opts}")
    fails = total = 0
    worst_rel = worst_zero = 0.0
    summary = []
    for name, d, eps, hold in runs:
        res = solve(d, P_KPA, eps=eps, options=opts)
        if not res.success:
            print(f"   {name}: base solve failed: {res.message}")
            fails += 1
            continue
        exact = sensitivities(res, d, hold=hold)
        fd = difference_sensitivities(res, d, hold=hold, expected=exact, options=extra)
        fd3 = difference_sensitivities(res, d, hold=hold, rel_step=1e-3 / 3, expected=exact,
                                       options=extra)
        value = res.eps if eps is None else res.force_n
        what = "d eps" if eps is None else f"d force_n (hold {hold})"
        where = "free height" if eps is None else f"fixed height eps = {eps:g}"
        print(f"\n   {name}, {where}: {what}; "
              f"answer {value:.10g}")
        print(f"   {'parameter':18s} {'unit':5s} {'exact':>18s} {'differenced':>18s} "
              f"{'kind':9s} {'error':>8s} {'fd_spread':>9s}  ok")
        n_bad = 0
        for p in PARAMETERS:
            sc = parameter_scale(d, P_KPA, p)
            zero, err = agreement(exact[p], fd[p], value, sc)
            spread = abs(fd[p] - fd3[p]) / (abs(value) if zero else max(abs(fd[p]), 1e-300))
            ok = err <= (ZERO_TOL if zero else REL_TOL)
            kind = ("zero" if zero else "rel") + (",1side" if on_lower_bound(d, P_KPA, p) else "")
            unit = PARAMETERS[p].split()[0]
            print(f"   {p:18s} {unit:5s} {exact[p]: .11e} {fd[p]: .11e} {kind:9s} {err:8.1e} "
                  f"{spread:9.1e}  {'yes' if ok else 'NO'}")
            total += 1
            n_bad += not ok
            if zero:
                worst_zero = max(worst_zero, err)
            else:
                worst_rel = max(worst_rel, err)
        fails += n_bad
        summary.append((name, "free" if eps is None else f"fixed/{hold}", n_bad))
    print(f"\n   summary: {total} derivatives, {fails} outside tolerance; worst relative error "
          f"{worst_rel:.1e} (tol {REL_TOL:g}), worst zero-derivative error {worst_zero:.1e} of "
          f"the answer (tol {ZERO_TOL:g})")
    return fails


def compliant():
    """The fiber-compliance model (options fiber_compliance): the paper's 184 N point is the
    force at the relaxed height, eps = 0, finite only with elastic fibers."""
    print("== compliant: exact sensitivities of the fiber-compliance model vs Richardson "
          "differences\n   of the compliant solver (eps = 0: the paper's 184 N initial force)")
    d = DESIGNS["table1-a60"]
    # (the height held at eps = 0 is not differenced: h_max - step would put the lids below
    # the fixed height, which the solver refuses; that derivative is one-sided-ly smooth)
    runs = [("table1-a60", d, e, "eps") for e in (0.0, EPS_FIXED, None)]
    runs.append(("table1-a60", d, EPS_FIXED, "h_mm"))
    return check(runs, {"fiber_compliance": True})


def identities():
    print("\n== identities (exact relations; relative residuals), solves with DIFFERENCE_OPTIONS")
    print(f"   {'design':24s} {'height':6s} {'length':>9s} {'stiffness':>9s} {'t~ogden':>9s} "
          f"{'E~d^4':>9s}")
    for name, d in DESIGNS.items():
        for eps in (None, EPS_FIXED):
            res = solve(d, P_KPA, eps=eps, options=DIFFERENCE_OPTIONS)
            s = sensitivities(res, d)
            lt = [d.r_mm * s["r_mm"], d.h_max_mm * s["h_max_mm"], d.t_mm * s["t_mm"],
                  d.fiber_diameter_mm * s["fiber_diameter_mm"]]
            st = [P_KPA * s["p_kpa"], s["ogden_scale"], d.fiber_modulus_mpa * s["fiber_modulus_mpa"]]
            big_l = max(abs(v) for v in lt)
            big_s = max(max(abs(v) for v in st), 1e-300)
            if eps is None:  # eps invariant under both scalings
                r_len = abs(sum(lt)) / big_l
                # where every term vanishes (t = 0, no bending: eps does not depend on p) the
                # residual is measured against eps itself
                r_st = abs(sum(st)) / (big_s if big_s > 1e-9 * res.eps else res.eps)
            else:  # F ~ length^2 (at fixed eps), F ~ stiffness^1
                r_len = abs(sum(lt) - 2.0 * res.force_n) / abs(res.force_n)
                r_st = abs(sum(st) - res.force_n) / abs(res.force_n)
            r_t = abs(s["ogden_scale"] - d.t_mm * s["t_mm"]) / max(abs(s["ogden_scale"]), 1e-300)
            a, b = d.fiber_diameter_mm * s["fiber_diameter_mm"], 4 * d.fiber_modulus_mpa * s[
                "fiber_modulus_mpa"]
            r_e = abs(a - b) / max(abs(a), 1e-300)
            print(f"   {name:24s} {'free' if eps is None else 'fixed':6s} {r_len:9.1e} "
                  f"{r_st:9.1e} {r_t:9.1e} {r_e:9.1e}")


def held_resolve(design, p_kpa, h_mm, P0, active, iters=40):
    """Newton on the KKT equations [grad l; c] = 0 with the bounds ``active`` held, from P0:
    eps (free height, h_mm None) or force_n of the converged point."""
    prob = ChainProblem(design, p_kpa, h_mm)
    prob.active[:] = list(active)
    x = prob.pack(P0)
    for _ in range(iters):
        P = prob.joints(x)
        pt = kkt_point(prob, P)
        c = prob.cons(P)[0]
        r = pt.G[prob.cols] + pt.J.T @ pt.lam
        n, m = pt.J.shape[1], pt.J.shape[0]
        K = np.block([[pt.W, pt.J.T], [pt.J, np.zeros((m, m))]])
        dx = sla.solve(K, -np.concatenate([r, c]))[:n]
        x = x + dx
        if np.max(np.abs(dx)) <= 1e-15 * design.h_max_mm:
            break
    P = prob.joints(x)
    pt = kkt_point(prob, P)
    assert pt.stat < 1e-12 and pt.cres < 1e-12, (pt.stat, pt.cres)
    if h_mm is None:
        return 1.0 - P[-1, 2] / design.h_max_mm
    return prob.force(pt.G, pt.lam, P)


# results that hold bounds with the solver of this commit (which ones do depends on its path;
# the section skips a case that holds none)
HELD = {
    "h/r=5 a170 t=1": (paper_design(5.0, 170.0, t_mm=1.0), 0.05),
    "h/r=5 a179 t=0.5": (paper_design(5.0, 179.0, t_mm=0.5), None),  # t <= 10 r cos(a/2)
    "h/r=5 a179 t=0.5 no-bend": (paper_design(5.0, 179.0, t_mm=0.5, fiber_bending=False),
                                  None),
    "h/r=5 a179 t=0": (paper_design(5.0, 179.0), None),
    "h/r=5 a179 t=0 no-bend": (paper_design(5.0, 179.0, fiber_bending=False), None),
}
# At alpha = 179 deg the relaxed waist is r cos(89.5 deg) = 0.087 mm and the first rubber
# (t -> 0+) bends the answer on a scale of ~1e-7 mm of t (measured: one-sided differences at
# h = 1e-6, 1e-7, 1e-8, 1e-9 mm gave 598, 644.5, 645.615, 645.6280 against the exact 645.6282):
# the t step there is 1e-9 mm.
HELD_STEPS = {"h/r=5 a179 t=0": {"t_mm": 1e-9}, "h/r=5 a179 t=0 no-bend": {"t_mm": 1e-9}}


def held():
    print("\n== held: results with azimuth bounds held, against differences of a held-set "
          "Newton-KKT re-solve")
    fails = 0
    for name, (d, eps) in HELD.items():
        res = solve(d, P_KPA, eps=eps, options=DIFFERENCE_OPTIONS)
        t = tangents(res)
        again = solve(d, P_KPA, eps=eps, x0=res.joints, options=DIFFERENCE_OPTIONS)
        value = res.eps if eps is None else res.force_n
        print(f"\n   {name}, {'free' if eps is None else 'fixed'} height; bounds held (link, "
              f"side): {list(t.active)}, multipliers {np.round(res.multipliers[d.n_joints - 1:], 4)}")
        other = " (another maximum)" if abs(again.f - res.f) > 1e-9 * abs(res.f) else ""
        print(f"   note: hpam solve from this result: success {again.success}, f {again.f:.6f} vs "
              f"{res.f:.6f} N mm, {len(again.active_bounds)} bounds held{other}")
        if not t.active:
            print("   (no bound held: skipped)")
            continue
        h_fixed = None if eps is None else res.h_mm

        def answer(dd, p, res=res, h_fixed=h_fixed, t=t):
            h = None if h_fixed is None else dd.h_max_mm * (1.0 - res.eps)
            return held_resolve(dd, p, h, res.joints, t.active)

        exact = dict(zip(t.names, t.output))
        fd = difference_sensitivities(res, d, expected=exact, answer=answer,
                                      steps=HELD_STEPS.get(name))
        print(f"   {'parameter':18s} {'exact':>18s} {'differenced':>18s} {'kind':9s} "
              f"{'error':>8s}  ok")
        for p in PARAMETERS:
            zero, err = agreement(exact[p], fd[p], value, parameter_scale(d, P_KPA, p))
            ok = err <= (ZERO_TOL if zero else REL_TOL)
            fails += not ok
            kind = ("zero" if zero else "rel") + (",1side" if on_lower_bound(d, P_KPA, p) else "")
            print(f"   {p:18s} {exact[p]: .11e} {fd[p]: .11e} {kind:9s} {err:8.1e}  "
                  f"{'yes' if ok else 'NO'}")
    print(f"\n   held-set summary: {fails} derivatives outside tolerance")
    return fails


def cost():
    print("\n== cost: sensitivities() (banded and dense tangent systems) vs one solve (default "
          "options), and the differences, vs N; CPU-time medians of 3, same process")
    print(f"   {'N':>4s} {'height':6s} {'solve ms':>9s} {'banded ms':>9s} {'dense ms':>9s} "
          f"{'banded/solve':>12s} {'dense/banded':>12s} {'diff ms':>8s}")
    base = preset("table1-a60").with_(fiber_bending=False)
    Ns = (31, 61, 121, 241, 500)
    times = {None: [], EPS_FIXED: []}
    for N in Ns:
        d = base.with_(n_joints=N)
        for eps in (None, EPS_FIXED):
            t_solve, res = timed(lambda d=d, eps=eps: solve(d, P_KPA, eps=eps), 3)
            t_b, _ = timed(lambda res=res: tangents(res, linalg="banded"), 7)
            t_d, _ = timed(lambda res=res: tangents(res, linalg="dense"), 3 if N <= 241 else 1)
            times[eps].append(t_b)
            t_diff = float("nan")
            if N == Ns[0]:
                t_diff, _ = timed(lambda d=d, res=res: difference_sensitivities(res, d), 1)
            print(f"   {N:4d} {'free' if eps is None else 'fixed':6s} {1e3 * t_solve:9.2f} "
                  f"{1e3 * t_b:9.2f} {1e3 * t_d:9.2f} {t_b / t_solve:12.2f} {t_d / t_b:12.1f} "
                  f"{1e3 * t_diff:8.1f}")
    for eps, ts in times.items():
        k = np.polyfit(np.log(Ns[1:]), np.log(ts[1:]), 1)[0]
        print(f"   banded time ~ N^{k:.2f} ({'free' if eps is None else 'fixed'} height, "
              f"N = {Ns[1]}..{Ns[-1]})")
    print("   (table1-a60 without fiber bending: the bending kink drifts with N, see the notes)")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--section", choices=("check", "compliant", "identities", "held", "cost"),
                    default=None)
    args = ap.parse_args()
    print(f"load average: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} cores")
    fails = 0
    if args.section in (None, "check"):
        fails = check()
    if args.section in (None, "compliant"):
        fails += compliant()
    if args.section in (None, "identities"):
        identities()
    if args.section in (None, "held"):
        fails += held()
    if args.section in (None, "cost"):
        cost()
    if fails:
        raise SystemExit(f"{fails} derivatives outside tolerance")


if __name__ == "__main__":
    main()
