"""Robustness over the design space (issue 13): every design MuscleDesign accepts, every pressure,
a contraction sweep from rest to eps_max without a failure or a wrong answer.

Grid (r = 10 mm, the paper's Figs. 10-12 family, Table 1 fibers and rubber):
  h/r in {0.2, 1, 5, 30}, alpha in {0, 60, 120, 179} deg, t in {0, 1, 10} mm,
  p in {1e-6, 0.1, 10, 1e4} kPa, fiber bending on and off, N = 30: 384 cases.
N is sampled sparsely on top: for N in {3, 4, 10, 100, 500}, a random subset of the same grid
(seeded; 24, 24, 24, 12 and 4 cases).

Each case is ``sweep(design, p, 8)`` with the tangent eigenvalue on (options eig=True), so
second-order conditions are measured at every returned point. A case fails if the sweep raises
(ConvergenceError: a solve that did not converge is never returned), a value is not finite, a
point lacks second-order sufficiency, or F < 0 below eps_max. Cases whose pressure cannot
contract the muscle measurably (status NO_CONTRACTION: eps_max reported as 0, F = 0) are
counted apart; they are answers, not failures. Designs MuscleDesign refuses (a wall thicker than
r or than 10 r cos(alpha/2), see hpam_core.model.design.T_OVER_WAIST_MAX) are counted as refused: on
this grid, alpha = 179 deg with t >= 1 mm (its waist is 0.087 mm); in the continuous square
alpha in [0, 180), t / r in [0, 1] the refused region is 3.2 %. Prints the counts (target: 0
failures), the slowest cases and the run time.

Measured (full grid, load average 2.0 on 2 cores, all runs at nice 19): 0 failures of 472
(78 refused, 69 no contraction), second-order sufficiency at every returned point (worst
tangent eigenvalue -1.46e-10), 127 s CPU (138 s wall). Before the banded shifted step and the
warm-start cap (options.BANDED_INDEFINITE_MIN_N, SHIFTED_STEP_MIN_STAT, branch.WARM_MAXITER) the
same grid took 488 s CPU, 379 s of it in its three N = 500 cases (200-iteration runs of dense
indefinite steps, 0.16-0.5 s each). ``--cases slow --compare``, CPU s before -> after (spread
over 4 runs at load 2), max |dF|: h/r 30, alpha 0, t 1, 10 kPa, no bending 41.0 -> 4.9-5.8, 0;
h/r 5, alpha 0, t 1, 0.1 kPa 181.5 -> 6.0-8.7, 2.3e-3 N (eps_max 0.0019819 -> 0.0019842: the
old branch walk failed a solve at eps 3.8e-3 and took an unbracketed free-height maximum; the
new one brackets F's sign change and its maximum has f higher by 1e-5 N mm); h/r 1, alpha 120,
t 10, 1e-6 kPa 156.2 -> 1.1-1.5, 0 (no contraction). The other changed cases of the grid (all
at N = 100) move by <= 4.2e-10 N; N < 62 is unchanged by construction. ``--cases table1``:
222 -> 36-47 s CPU, max |dF| 1.25e-10 N (alpha 120 at 5 kPa, N = 500: 179 -> 3-4 s).
Beyond the grid, ``--cases sample --seed 1 ... 7`` (84 other N = 100 cases): 0 failures (one,
h/r 0.2, alpha 0, t 1, 1e-6 kPa, failed with the shifted step alone: SHIFTED_STEP_MIN_STAT);
8 move by more than 1e-9 N, all alpha = 0 with fiber bending on but one (h/r 30, alpha 179,
t 0, 1e4 kPa: 7.5e-6 of 4.8e5 N): h/r 5, t 10, 0.1 kPa (eps_max 2.91e-5 -> 3.20e-5 near rest,
where branches of nearly equal f cross, see BRACKET_LOW_FACTOR in hpam_core.continuation.branch: F on the
shifted grid by up to 1.6 N); h/r 0.2, t 1 and t 10, 1e4 kPa (eps_max 5.523e-3 -> 5.526e-3,
F by 2.7 and 1.9 of 6226 N); h/r 5, t 1, 10 kPa (eps_max 0.294903 -> 0.294914, F by 7.4e-4 of
37 N); h/r 5, t 1 and t 0, 0.1 kPa (F by 8.1e-3 of 2.5 N and 1.1e-3 of 0.34 N); h/r 0.2, t 10,
10 kPa (2.6e-7 N). In the four checked (h/r 5 t 10, 5 t 1 10 kPa, 5 t 0, 0.2 t 1) the new
maximum and every sweep point that moved has the higher f: the shifted step from the nested
start reached a better maximum.

``--cases lhs`` (issue 24): a seeded Latin hypercube of ``--n-lhs`` cases over the whole space,
h/r 0.2-30, alpha 0-179 deg, t 0-10 mm, p 1e-6-1e4 kPa, N 3-500 (log-uniform in h/r, p, N),
bending on/off and each fiber law (inextensible, linear, superelastic: equal strata); each case
is the sweep plus the cold fixed-height solve at half the stroke (success and F >= 0).
``--cpu-limit S`` stops a case after S CPU seconds and counts it as a failure.
Measured (``--n-lhs 24 --seed 0 --cpu-limit 120``, after the issue-24 fixes, load 5-14 on 2
cores: 354 s CPU, 1071 s wall): 4 failures of 24 (1 refused design, 6 without measurable
contraction): inextensible 0 of 8; linear 3 of 8 (h/r 17.6, alpha 36.8, t 9.2, 0.53 kPa, N 243
and h/r 3.0, alpha 28, t 9.9, 0.0027 kPa, N 272: over 120 s CPU, the extended solver's dense
O(N^3) iterations; h/r 0.65, alpha 68.6, t 7.3, 5.6e-4 kPa, N 48: a sweep point at eps 1e-6
failed from both ends); superelastic 1 of 8 (h/r 22.3, alpha 86, t 2.4, 3e-5 kPa, N 22:
"branch from rest not found"; inextensible fibers give no contraction there, elastic fibers
take compression, which a string cannot: a tension-only law is what is missing). Slowest
passing: superelastic h/r 13.8, alpha 169, t 8.7, 5.2 kPa, N 109: 91 s CPU. Per N bin (median
/ max s CPU): 3-9: 0.05 / 0.12; 10-29: 0.11 / 3.2; 30-99: 0.51 / 5.8; 100-299: 46 / 120;
300-500: 6.9 / 12.3. Table 1 a60 at 50 kPa, N = 500: max_contraction 0.09 s CPU inextensible,
3.4 s linear, 3.1 s superelastic (the extended solver is dense).
After the banded extended solver, its round-off floor, the walk from the relaxed shape and the
jump check of the walk (issue 24, second session; load 7-15 on 2 cores throughout):
seed 0's four: h/r 0.65 N 48, h/r 22.3 N 22 (no contraction, as inextensible) and h/r 17.6
N 243 (eps_max 3.92e-4, 33 s CPU) pass; h/r 3.0, alpha 28, t 9.9, 0.0027 kPa, N 272, linear
still takes over 120 s CPU. ``--n-lhs 100 --seed 1 --cpu-limit 60`` (445 s CPU, 3061 s wall;
before the N = 3 corner fix, which touches only cold solves that failed): 4 failures of 100 (1
refused, 39 without measurable contraction), all superelastic timeouts at low pressure and large
N: h/r 4.29, alpha 19.4, t 2.08, 2.7e-4 kPa, N 458; h/r 1.45, alpha 40.5, t 0.56, 4.4e-3 kPa,
N 405; h/r 24.7, alpha 58.1, t 9.38, 1.76 kPa, N 490; h/r 12.4, alpha 128, t 4.62, 0.27 kPa,
N 269 (100-iteration extended solves: from the relaxed shape at eps 0 and in the walk);
inextensible 0 of 33, linear 0 of 34. Per N bin (median / max s CPU): 3-9: 0.07 / 2.6; 10-29:
0.15 / 4.7; 30-99: 0.90 / 41; 100-299: 2.1 / 60 (1 failure); 300-500: 4.7 / 60 (3). Slowest
passing: superelastic h/r 4.92, alpha 92, t 1.87, 0.0175 kPa, N 99: 41 s; inextensible h/r
3.94, alpha 42, t 7.1, 0.24 kPa, N 215: 19 s. ``--cases corners --max-n 3`` (96 corners of
the box at N = 3): 2 failures before the N = 3 fix (h/r 0.2, alpha 179, t 0, 1e-6 kPa,
superelastic, bending on/off: the half-stroke solve), both pass after it (12-16 s CPU); 24
refused, 39 without contraction (at 1e4 kPa the extensible N = 3 chains give F(0) <= 0: the
fibers stretch more than the bulge contracts, reported as NO_CONTRACTION, whose message speaks
of too low a pressure). ``--n500``: Table 1 a60, 50 kPa, N = 500, CPU s (load 12):
max_contraction inextensible 0.140, linear 0.067 (dense reference 3.98), superelastic 0.061
(3.84), the same eps_max; 8-point sweeps 0.16 / 0.19 / 0.17.

    python benchmarks/bench_robustness.py [--quick] [--points 8] [--seed 0]
    python benchmarks/bench_robustness.py --cases lhs --n-lhs 24 --seed 0 --cpu-limit 120
    python benchmarks/bench_robustness.py --cases corners --n-corners 12 --cpu-limit 60
    python benchmarks/bench_robustness.py --n500
    python benchmarks/bench_robustness.py --cases slow --save after.json --compare before.json

``--cases``: ``grid`` (the above, default), ``slow`` (the slowest cases of the full grid: its
N = 500 sample and the slowest N = 30 case), ``sample`` (the N = 100 cases and every eighth
N = 30 case), ``table1`` (the three Table 1 designs at 5-100 kPa and N = 30-500, the
reference of the default results); ``--max-n`` drops the cases of more joints. ``--save FILE``
writes each case's eps_max, forces and CPU time (JSON); ``--compare FILE`` (repeatable: the
files are merged) prints, per case, the CPU time of that earlier run beside this one and the
largest change of F and eps_max: the before/after table of a solver change (run the earlier
code with the same script, e.g. ``PYTHONPATH=<old checkout> python benchmarks/...``).
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import time

import numpy as np

from hpam_core import (
    ConvergenceError,
    Inextensible,
    LinearElastic,
    ModelSpec,
    MuscleDesign,
    Status,
    Superelastic,
    solve,
    sweep,
)

R_MM = 10.0
H_OVER_R = (0.2, 1.0, 5.0, 30.0)
ALPHAS = (0.0, 60.0, 120.0, 179.0)
THICK = (0.0, 1.0, 10.0)
PRESSURES = (1e-6, 0.1, 10.0, 1e4)
BENDING = (True, False)
N_MAIN = 30
N_SPARSE = {3: 24, 4: 24, 10: 24, 100: 12, 500: 4}  # joint count: cases drawn from the grid


def run_case(x, a, t, p, bend, n, points, r_mm=R_MM):
    """One sweep; a dict with ok, why, seconds (wall), cpu (process CPU seconds), iterations,
    eps_max, forces F (N), status and the worst tangent eigenvalue (negative: strict
    maximum)."""
    c0 = time.process_time()
    out = _run_case(x, a, t, p, bend, n, points, r_mm)
    return dict(out, cpu=time.process_time() - c0)


def _run_case(x, a, t, p, bend, n, points, r_mm):
    t0 = time.perf_counter()
    try:
        d = MuscleDesign(r_mm=r_mm, h_max_mm=x * r_mm, alpha_deg=a, t_mm=t, n_joints=n,
                         fiber_bending=bend)
    except ValueError as exc:
        return {"ok": True, "refused": True, "why": str(exc)[:80], "sec": 0.0}
    try:
        s = sweep(d, p, points, options={"eig": True})
    except ConvergenceError as exc:
        return {"ok": False, "why": str(exc)[:140], "sec": time.perf_counter() - t0}
    sec = time.perf_counter() - t0
    m = s.max_result
    out = {"sec": sec, "its": s.total_iterations, "eps_max": s.eps_max, "status": m.status,
           "F": s.force_n.tolist()}
    if m.status == Status.NO_CONTRACTION:
        return dict(out, ok=bool(np.all(s.force_n == 0.0)), why="no contraction", eig=np.nan)
    vals = np.concatenate([s.force_n, s.r_max_mm, s.volume_mm3, s.eps])
    eig = float(np.nanmax(s.tangent_max_eig))
    if not np.all(np.isfinite(vals)):
        return dict(out, ok=False, why="non-finite value", eig=eig)
    if not np.all(s.second_order):
        return dict(out, ok=False, why="a point without second-order sufficiency", eig=eig)
    if np.any(s.force_n < 0.0):
        return dict(out, ok=False, why=f"F < 0 (min {s.force_n.min():.3g} N)", eig=eig)
    return dict(out, ok=True, eig=eig)


# --cases lhs: a seeded Latin hypercube over the whole space (issue 24): h/r 0.2-30 and
# p 1e-6-1e4 kPa log-uniform, alpha 0-179 deg, t 0-10 mm, N 3-500 log-uniform, bending on/off
# and the fiber law (inextensible, linear, superelastic) as strata of equal counts. Each case
# is the sweep above plus the fixed-height solve at half the stroke from a cold start
# (solve(spec, p, eps=eps_max / 2): success and F >= 0, or it fails).
LHS_LAWS = (Inextensible(), LinearElastic(), Superelastic())


def lhs_cases(n: int, seed: int):
    """``n`` cases (h/r, alpha, t, p, bending, N, law index) of the Latin hypercube."""
    rng = np.random.default_rng(seed)
    u = (rng.permuted(np.tile(np.arange(n), (6, 1)), axis=1).T + rng.random((n, 6))) / n
    x = 10 ** (np.log10(0.2) + u[:, 0] * np.log10(30 / 0.2))
    a = 179.0 * u[:, 1]
    t = 10.0 * u[:, 2]
    p = 10 ** (-6 + 10 * u[:, 3])
    N = np.round(10 ** (np.log10(3) + u[:, 4] * np.log10(500 / 3))).astype(int)
    law = (u[:, 5] * 3).astype(int)
    bend = rng.permutation(np.arange(n) % 2 == 0)
    return [(float(round(x[i], 4)), float(round(a[i], 3)), float(round(t[i], 4)),
             float(f"{p[i]:.4g}"), bool(bend[i]), int(N[i]), int(law[i])) for i in range(n)]


def corner_cases(n_sample: int | None = None, seed: int = 0):
    """The corners of the LHS box: h/r {0.2, 30}, alpha {0, 179}, t {0, 10}, p {1e-6, 1e4},
    N {3, 500}, bending on/off, each fiber law (192 cases, same format as :func:`lhs_cases`);
    ``n_sample``: a seeded subset of the N = 500 ones (all N = 3 ones are kept)."""
    out = [(x, a, t, p, bend, n, law) for x in (0.2, 30.0) for a in (0.0, 179.0)
           for t in (0.0, 10.0) for p in (1e-6, 1e4) for bend in (True, False)
           for n in (3, 500) for law in range(len(LHS_LAWS))]
    if n_sample is None:
        return out
    big = [c for c in out if c[5] == 500]
    pick = np.random.default_rng(seed).choice(len(big), min(n_sample, len(big)), replace=False)
    return [c for c in out if c[5] == 3] + [big[i] for i in sorted(pick)]


class CaseTimeout(Exception):
    pass


def _on_timeout(signum, frame):
    raise CaseTimeout


def run_lhs_case(x, a, t, p, bend, n, law, points, r_mm=R_MM, cpu_limit=None):
    """One Latin-hypercube case: the sweep of :func:`run_case` under fiber law ``law`` and the
    cold fixed-height solve at half the stroke. ``cpu_limit`` (s of process CPU): a case that
    takes longer is stopped and counted as a failure ("timeout")."""
    import signal

    if cpu_limit:
        signal.signal(signal.SIGPROF, _on_timeout)
        signal.setitimer(signal.ITIMER_PROF, cpu_limit)
    try:
        return _run_lhs_case(x, a, t, p, bend, n, law, points, r_mm)
    except CaseTimeout:
        return {"ok": False, "why": f"timeout: more than {cpu_limit:g} s CPU", "sec": np.nan,
                "cpu": float(cpu_limit)}
    finally:
        if cpu_limit:
            signal.setitimer(signal.ITIMER_PROF, 0)


def _run_lhs_case(x, a, t, p, bend, n, law, points, r_mm):
    c0 = time.process_time()
    t0 = time.perf_counter()
    try:
        d = MuscleDesign(r_mm=r_mm, h_max_mm=x * r_mm, alpha_deg=a, t_mm=t, n_joints=n,
                         fiber_bending=bend)
    except ValueError as exc:
        return {"ok": True, "refused": True, "why": str(exc)[:80], "sec": 0.0, "cpu": 0.0}
    spec = ModelSpec(d, LHS_LAWS[law])
    out = {}
    try:
        s = sweep(spec, p, points, options={"eig": True})
        m = s.max_result
        out = {"its": s.total_iterations, "eps_max": s.eps_max, "status": m.status,
               "F": s.force_n.tolist()}
        if m.status == Status.NO_CONTRACTION:
            ok = bool(np.all(s.force_n == 0.0))
            out.update(ok=ok, why="no contraction", eig=np.nan)
        else:
            vals = np.concatenate([s.force_n, s.r_max_mm, s.volume_mm3, s.eps])
            eig = float(np.nanmax(s.tangent_max_eig))
            out["eig"] = eig
            if not np.all(np.isfinite(vals)):
                out.update(ok=False, why="non-finite value")
            elif not np.all(s.second_order):
                out.update(ok=False, why="a point without second-order sufficiency")
            elif np.any(s.force_n < 0.0):
                out.update(ok=False, why=f"F < 0 (min {s.force_n.min():.3g} N)")
            else:
                r = solve(spec, p, eps=0.5 * s.eps_max)
                if not r.success:
                    out.update(ok=False, why=f"half-stroke solve: {r.message[:80]}")
                elif r.force_n < 0.0:
                    out.update(ok=False, why=f"half-stroke solve: F = {r.force_n:.3g} N < 0")
                else:
                    out.update(ok=True)
    except ConvergenceError as exc:
        out.update(ok=False, why=str(exc)[:140])
    return dict(out, sec=time.perf_counter() - t0, cpu=time.process_time() - c0)


# the slowest case of the full grid's N = 30 part (43 s wall at load 7-9); --cases slow adds it
# to the grid's N = 500 sample
SLOW_N30 = (0.2, 179.0, 0.0, 1e-6, False, 30)
# --cases table1: the Table 1 designs (r = 25, h_max = 50 mm, t = 1 mm, alpha 60/90/120 deg,
# bending on: hpam_core.preset) at these pressures and joint counts (a case carries r_mm last)
TABLE1_P_KPA = (5.0, 20.0, 50.0, 100.0)
TABLE1_N = (30, 100, 241, 500)


def cases(quick: bool, seed: int, which: str = "grid"):
    """The cases (h/r, alpha, t, p, bending, N) of ``which``: grid, slow or sample (see the
    module docstring); slow and sample are subsets of the full grid of ``seed``."""
    grid = list(itertools.product(H_OVER_R, ALPHAS, THICK, PRESSURES, BENDING))
    rng = np.random.default_rng(seed)
    if quick and which == "grid":
        grid = [grid[i] for i in rng.choice(len(grid), 40, replace=False)]
    out = [(*g, N_MAIN) for g in grid]
    for n, k in N_SPARSE.items():
        k = max(1, k // 4) if quick and which == "grid" else k
        out += [(*grid[i], n) for i in rng.choice(len(grid), k, replace=False)]
    if which == "slow":
        return [c for c in out if c[5] == 500] + [SLOW_N30]
    if which == "table1":
        return [(2.0, a, 1.0, p, True, n, 25.0) for a in (60.0, 90.0, 120.0)
                for p in TABLE1_P_KPA for n in TABLE1_N]
    if which == "sample":
        return [c for c in out if c[5] == 100] + out[: len(grid)][::8]
    return out


def _key(c) -> str:
    k = "h/r={:g} alpha={:g} t={:g} p={:g} bend={} N={}".format(*c[:6])
    if len(c) == 6:
        return k
    return f"{k} r={c[6]:g}" if isinstance(c[6], float) else f"{k} {LHS_LAWS[c[6]].name}"


def save(path: str, rows) -> None:
    """Each case's outcome as JSON, written to a temp file and renamed."""
    data = {_key(c): {k: (int(v) if k == "status" else v) for k, v in r.items()
                      if k in ("ok", "refused", "why", "sec", "cpu", "its", "eps_max", "status",
                               "F")} for c, r in rows}
    tmp = f"{path}.tmp{os.getpid()}"
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=1)
    os.replace(tmp, path)


def compare(paths: list[str], rows) -> None:
    """The before/after table: CPU seconds of the runs saved in ``paths`` and of this one, and
    the largest |dF| (N) and |d eps_max| between them, per case (refused designs and cases
    the files lack left out)."""
    before = {}
    for path in paths:
        with open(path) as fh:
            before.update(json.load(fh))
    print(f"\nagainst {', '.join(paths)}:")
    print(f"{'case':<48} {'CPU s before':>12} {'after':>8} {'max |dF| N':>11} "
          f"{'|d eps_max|':>11}")
    worst_f = worst_e = 0.0
    cb = ca = 0.0
    for c, r in rows:
        b = before.get(_key(c))
        if b is None or r.get("refused"):
            continue
        if not (b["ok"] and r["ok"]):
            print(f"{_key(c):<48} {b['cpu']:>12.2f} {r['cpu']:>8.2f} "
                  f"{'before ' + ('ok' if b['ok'] else 'FAILED') + ', after ' + ('ok' if r['ok'] else 'FAILED'):>23}")
            continue
        dF = float(np.max(np.abs(np.subtract(b["F"], r["F"])))) if "F" in b and "F" in r \
            else 0.0
        de = abs(b.get("eps_max", 0.0) - r.get("eps_max", 0.0))
        worst_f, worst_e = max(worst_f, dF), max(worst_e, de)
        cb, ca = cb + b["cpu"], ca + r["cpu"]
        print(f"{_key(c):<48} {b['cpu']:>12.2f} {r['cpu']:>8.2f} {dF:>11.2e} {de:>11.2e}")
    print(f"{'all':<48} {cb:>12.2f} {ca:>8.2f} {worst_f:>11.2e} {worst_e:>11.2e}")


def n500_timing(n_joints: int = 500, p_kpa: float = 50.0, dense: bool = True) -> None:
    """Table 1 a60 at ``p_kpa``, N = ``n_joints``, per fiber law: max_contraction and an 8-point
    sweep (CPU s, this process), and for the extensible laws the dense O(N^3) reference
    iteration (options linalg="dense") on the same solve, with the change of eps_max."""
    import warnings

    from hpam_core import max_contraction, preset

    d = preset("table1-a60").with_(n_joints=n_joints)
    print(f"\nTable 1 a60, {p_kpa:g} kPa, N = {n_joints} (CPU s, one process, load "
          f"{os.getloadavg()[0]:.1f}):")
    print(f"{'law':>12} {'max_contraction':>15} {'eps_max':>11} {'sweep 8':>8} "
          f"{'dense ref':>9} {'|d eps_max|':>11}")
    for law in LHS_LAWS:
        spec = ModelSpec(d, law)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            c0 = time.process_time()
            r = max_contraction(spec, p_kpa)
            t_max = time.process_time() - c0
            c0 = time.process_time()
            sweep(spec, p_kpa, 8)
            t_sweep = time.process_time() - c0
            ref = "-"
            de = "-"
            if dense and law.extensible:
                c0 = time.process_time()
                rd = max_contraction(spec, p_kpa, options={"linalg": "dense"})
                ref = f"{time.process_time() - c0:.3f}"
                de = f"{abs(rd.eps - r.eps):.1e}"
        print(f"{law.name:>12} {t_max:>15.3f} {r.eps:>11.7f} {t_sweep:>8.3f} {ref:>9} {de:>11}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--points", type=int, default=8, help="heights per sweep")
    ap.add_argument("--quick", action="store_true", help="40 grid cases and a few per N")
    ap.add_argument("--seed", type=int, default=0, help="seed of the sparse N sample")
    ap.add_argument("--verbose", action="store_true", help="one line per case as it finishes")
    ap.add_argument("--n-lhs", type=int, default=96, help="cases of --cases lhs")
    ap.add_argument("--cpu-limit", type=float, default=None,
                    help="--cases lhs: stop a case after this many CPU s (counted as a failure)")
    ap.add_argument("--n-corners", type=int, default=None,
                    help="--cases corners: this many of the N = 500 corners (seeded), all N = 3")
    ap.add_argument("--cases", choices=("grid", "slow", "sample", "table1", "lhs", "corners"),
                    default="grid",
                    help="the wide grid, its slowest cases, a sample, or the Table 1 designs "
                         "(module docstring)")
    ap.add_argument("--save", help="write each case's outcome to this JSON file")
    ap.add_argument("--compare", action="append",
                    help="a --save file of an earlier run: before/after table (repeatable)")
    ap.add_argument("--max-n", type=int, default=None, help="only cases of at most this N")
    ap.add_argument("--n500", action="store_true",
                    help="only the N = 500 timing of Table 1 a60 per fiber law")
    args = ap.parse_args(argv)
    if args.n500:
        n500_timing()
        return 0
    lhs = args.cases in ("lhs", "corners")
    if args.cases == "corners":
        todo = corner_cases(args.n_corners, args.seed)
    else:
        todo = lhs_cases(args.n_lhs, args.seed) if lhs else cases(args.quick, args.seed,
                                                                  args.cases)
    if args.max_n is not None:
        todo = [c for c in todo if c[5] <= args.max_n]
    rows = []
    t0 = time.perf_counter()
    c0 = time.process_time()
    for c in todo:
        r = (run_lhs_case(*c, args.points, cpu_limit=args.cpu_limit) if lhs
             else run_case(*c[:6], args.points, *c[6:]))
        rows.append((c, r))
        if not r["ok"]:
            print(f"FAIL {_key(c)}: {r['why']}", flush=True)
        elif args.verbose:
            print(f"ok {_key(c)}: {1e3 * r['sec']:.0f} ms ({r['cpu']:.2f} s CPU), eps_max "
                  f"{r.get('eps_max', float('nan')):.4g}", flush=True)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0
    fails = [c for c, r in rows if not r["ok"]]
    refused = [c for c, r in rows if r.get("refused")]
    none = [c for c, r in rows if r.get("status") == Status.NO_CONTRACTION]
    solved = [r for c, r in rows if r["ok"] and not r.get("refused")
              and r.get("status") != Status.NO_CONTRACTION]
    eigs = np.array([r["eig"] for r in solved])
    where = (f"seed {args.seed}" if lhs
             else f"N = {N_MAIN} grid + N in {sorted(N_SPARSE)} sampled")
    print(f"\n{len(todo)} cases ({args.cases}) x {args.points} heights ({where}), {wall:.1f} s "
          f"wall, {cpu:.1f} s CPU, load average {os.getloadavg()[0]:.1f} at the end")
    print(f"failures: {len(fails)} / {len(todo)}; refused designs: {len(refused)}; "
          f"no measurable contraction (status NO_CONTRACTION, eps_max = 0, F = 0): {len(none)}")
    print(f"second-order sufficiency at every returned point of the {len(solved)} contracting "
          f"cases; worst tangent eigenvalue (relative, < 0 is a strict maximum): "
          f"{np.max(eigs):.3g}" if eigs.size else "no contracting case")
    bins = ([(3, 10), (10, 30), (30, 100), (100, 300), (300, 501)] if lhs
            else [(n, n + 1) for n in sorted({c[5] for c in todo})])
    for lo, hi in bins:
        sub = [(c, r) for c, r in rows if lo <= c[5] < hi and not r.get("refused")]
        if not sub:
            continue
        cs = np.array([r["cpu"] for c, r in sub])
        label = f"N = {lo:>3}" if hi == lo + 1 else f"N in [{lo}, {hi - 1}]"
        print(f"  {label}: {len(sub):>3} cases, {sum(not r['ok'] for c, r in sub)} failures, "
              f"median {np.median(cs):7.2f} s, max {np.max(cs):7.2f} s CPU per case")
    print("pressures too low to contract (h/r, alpha, t, p, bending, N):")
    by = {}
    for c in none:
        by.setdefault((c[3], c[4]), []).append(c)
    for (p, bend), cs in sorted(by.items()):
        print(f"  p = {p:g} kPa, bending {'on' if bend else 'off'}: {len(cs)} cases, "
              f"t in {sorted({c[2] for c in cs})}")
    print("refused designs (h/r, alpha, t):", sorted({c[:3] for c in refused})[:6],
          "..." if len(refused) > 6 else "")
    slow = sorted(rows, key=lambda cr: -cr[1]["cpu"])[:8]
    if lhs:
        for k, law in enumerate(LHS_LAWS):
            sub = [r for c, r in rows if c[6] == k]
            print(f"  {law.name:>12}: {len(sub):>3} cases, {sum(not r['ok'] for r in sub)} "
                  f"failures, {sum(bool(r.get('refused')) for r in sub)} refused")
    print("slowest cases:")
    print(f"{'h/r':>7} {'alpha':>7} {'t_mm':>6} {'p_kpa':>9} {'bend':>5} {'N':>4} "
          f"{'law':>12} {'sweep_ms':>9} {'cpu_s':>7} {'iters':>6} {'eps_max':>9}")
    for c, r in slow:
        law = LHS_LAWS[c[6]].name if lhs else "inextensible"
        print(f"{c[0]:>7g} {c[1]:>7g} {c[2]:>6g} {c[3]:>9.3g} {c[4]!s:>5} {c[5]:>4} "
              f"{law:>12} {1e3 * r['sec']:>9.1f} {r['cpu']:>7.2f} {r.get('its', -1):>6} "
              f"{r.get('eps_max', np.nan):>9.5f}")
    if args.save:
        save(args.save, rows)
    if args.compare:
        compare(args.compare, rows)
    return 1 if fails else 0


if __name__ == "__main__":
    raise SystemExit(main())
