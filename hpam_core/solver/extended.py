"""Elastic fibers and a confining pipe: the chain problem's KKT system with compliant link rows
and wall bounds (solver options ``fiber_compliance`` and ``pipe_radius_mm``, both off by
default: without them nothing here runs and every result is the inextensible, free one).

Fiber compliance
    Each link's constraint c_k = (l_k^2 - L^2) / (2L) = 0 becomes elastic. The fibers are
    St Venant-Kirchhoff rods: one fiber's link stores (E A L / 2) e_k^2 with the Green strain
    e_k = (l_k^2 - L^2) / (2 L^2) = c_k / L (A = pi d^2 / 4). The muscle's N_f fibers (the chain
    is one fiber; its joints stand for the N_f rotated copies, so g = -f and its gradient are
    the whole muscle's) add E_s = sum_k N_f E A c_k^2 / (2 L) to g. Stationarity of g + E_s is
    grad g + J^T lam = 0 with lam_k = N_f E A c_k / L, i.e. the link rows of the KKT system
    become c_k - D_k lam_k = 0 with

        D_k = L / (N_f E A)   (mm/N),     [W  J^T] [dx  ]     [grad g + J^T lam]
                                          [J  -D ] [dlam] = - [c - D lam       ]

    still banded (D is diagonal). One fiber's tension in link k is dE_s/dl_k / N_f,
    T_k = lam_k l_k / (N_f L) (N), its stress T_k / A (MPa). D -> 0 (E -> inf) is the
    inextensible model; at small strain the law is Hooke's, T = E A (l - L) / L (1 + O(e)).
    The force is still F = -df*/dh with f* the optimum of f - E_s (envelope theorem), the same
    multiplier formula as the inextensible model. With compliance the relaxed height h_max
    (eps = 0) is an ordinary point: the fibers stretch, the force there is finite.

Confinement
    A pipe of radius R bounds every interior joint: w_j = (x_j^2 + y_j^2 - R^2) / (2R) <= 0.
    Joints that cross it are held on the wall as equalities (an active set, as the azimuth
    bounds), released when their multiplier turns negative. The model is axisymmetric (volume
    and rubber see each joint's radius), so lam_j >= 0 is the wall's normal force (N) on the
    whole ring of joints j; their sum is the wall force, the normal load that anchors the
    muscle (friction coefficient times it is the anchoring force).

Iteration: Newton on the KKT equations above (the Lagrangian Hessian W adds lam_j / R on the
x, y of each held joint), damped by backtracking on the scaled residual norm, from the
inextensible free solution (or ``x0``). The KKT matrix is banded in the inextensible solver's
interleaved order (:mod:`.pattern`: each link's row after its second joint's variables, a wall
row after its joint's), with -D on the rows' diagonal: banded LU (gbtrf), O(N) work per
iteration (``linalg="banded"``, the default; ``"dense"``, O(N^3), is kept as the reference).
Second-order sufficiency: W + J_c^T D_c^-1 J_c (the Hessian of g + E_s) positive definite on
the null space of the hard rows (Finsler's lemma; a band Cholesky).
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace

import numpy as np
import scipy.linalg as sla

from ..model.design import MuscleDesign
from ..model.energy import objective
from ..model.fiber import FIBER_STRENGTH_MPA, LinearElastic, Superelastic  # noqa: F401 (re-export)
from .banded import SparseRows, SymBand, band_cholesky, tangent_max_eig_banded
from .kkt import KKTPoint, certify, hessian_scale, stationarity_floor, tangent_max_eig
from .options import CERTIFICATE_RHOS, ROUNDOFF_ACCEPT, STALL_RATIO
from .pattern import kkt_pattern
from .problem import ChainProblem
from .status import Status

# The fibers' strength (sourced in hpam_core.model.fiber, with the superelastic plateaus).

# Wall contact: a joint farther out than R (1 + WALL_TOL) is held on the wall; a held joint is
# released when its multiplier is below -WALL_RELEASE_TOL max |grad g| (at a maximum of f the
# wall pushes inward: lam >= 0).
WALL_TOL = 1e-12
WALL_RELEASE_TOL = 1e-9
WALL_CHANGES_PER_JOINT = 4  # active-set changes per joint before giving up (cycling guard)
EXT_MAXITER = 100  # Newton iterations per active set
EXT_LINE_SEARCH_STEPS = 40
EXT_ARMIJO = 1e-4
# Iterations in a row within ROUNDOFF_ACCEPT of the tolerances after which the iteration has met
# the round-off floor (quadratic convergence crosses that range in 1-2 iterations)
EXT_ROUNDOFF_ITERS = 5


def fiber_area_mm2(design: MuscleDesign) -> float:
    """Cross-section A = pi d^2 / 4 of one fiber, mm^2."""
    return math.pi * design.fiber_diameter_mm**2 / 4.0


def link_compliance(design: MuscleDesign) -> float:
    """D = L / (N_f E A), mm/N: the regularisation of every link row (see the module head).
    ValueError when the design has no elastic fibers to be compliant with."""
    for name in ("n_fibers", "fiber_diameter_mm", "fiber_modulus_mpa"):
        if getattr(design, name) <= 0:
            raise ValueError(f"options fiber_compliance needs design {name} > 0, "
                             f"got {getattr(design, name)}")
    return design.link_mm / (design.n_fibers * design.fiber_modulus_mpa * fiber_area_mm2(design))


def fiber_tensions(design: MuscleDesign, P: np.ndarray, lam_links: np.ndarray) -> np.ndarray:
    """One fiber's tension T_k = lam_k l_k / (N_f L) in each link (N-1,), N, from the link
    multipliers (lam_k l_k / L is the force along link k carried by all N_f fibers)."""
    lengths = np.linalg.norm(np.diff(P, axis=0), axis=1)
    return lam_links * lengths / (design.n_fibers * design.link_mm)


@dataclass(frozen=True)
class Extensions:
    """What the extended problem adds: link compliance D (mm/N, 0: inextensible) and the pipe
    radius (mm, None: no pipe); ``law`` a nonlinear fiber law (hpam_core.model.fiber.Superelastic)
    whose compliance depends on the stress, with N_f A (``area_mm2``, mm^2) and the modulus E
    (MPa): its link rows are c_k - L e(sigma_k) = 0, sigma_k = lam_k / (N_f A), the compliance
    D_k = L e'(sigma_k) / (N_f A) (= D for the linear law, e = sigma / E)."""

    compliance_mm_per_n: float = 0.0
    pipe_radius_mm: float | None = None
    law: Superelastic | None = None
    area_mm2: float = 0.0
    modulus_mpa: float = 0.0
    link_mm: float = 0.0

    @property
    def soft(self) -> bool:
        return self.compliance_mm_per_n > 0 or self.law is not None


def extensions_of(spec) -> Extensions:
    """The extensions of a :class:`hpam_core.model.spec.ModelSpec`."""
    d = spec.design
    R = spec.pipe_radius_mm
    if isinstance(spec.fiber, LinearElastic):
        return Extensions(link_compliance(d), R)
    if isinstance(spec.fiber, Superelastic):
        return Extensions(link_compliance(d), R, law=spec.fiber,
                          area_mm2=d.n_fibers * fiber_area_mm2(d),
                          modulus_mpa=d.fiber_modulus_mpa, link_mm=d.link_mm)
    return Extensions(0.0, R)


class _Extended:
    """The chain problem ``prob`` (its held azimuth bounds fixed) plus compliant link rows and
    the wall rows of the joints in ``wall``."""

    def __init__(self, prob: ChainProblem, ext: Extensions, banded: bool = True):
        self.prob = prob
        self.ext = ext
        self.R = ext.pipe_radius_mm
        self.wall: list[int] = []
        self.pos = {int(c): i for i, c in enumerate(prob.cols)}
        self.banded = banded

    def pattern(self):
        """The banded KKT pattern of the links, the held azimuth bounds and the wall rows."""
        prob = self.prob
        return kkt_pattern(prob.N, prob.d.alpha_deg == 0.0, prob.free_h, tuple(prob.active),
                           tuple(self.wall))

    def rows_sparse(self, P):
        """c (m,) and J as :class:`.banded.SparseRows` (in the order of :meth:`pattern`)."""
        prob = self.prob
        pat = self.pattern()
        L = prob.L
        D = np.diff(P, axis=0)
        c = [(np.einsum("ij,ij->i", D, D) - L**2) / (2.0 * L)]
        vals = [np.concatenate([-D / L, D / L], axis=1).ravel()]
        if prob.active:
            links = np.array([a[0] for a in prob.active])
            dirs = prob._bound_dir[[a[1] for a in prob.active]]
            c.append(np.einsum("ij,ij->i", D[links, :2], dirs))
            vals.append(np.concatenate([-dirs, dirs], axis=1).ravel())
        if self.wall:
            R = self.R
            idx = np.array(self.wall)
            c.append((P[idx, 0] ** 2 + P[idx, 1] ** 2 - R**2) / (2.0 * R))
            vals.append((P[idx, :2] / R).ravel())
        jv = np.concatenate(vals)[pat.jkeep]
        return np.concatenate(c), SparseRows(pat.jrows, pat.jcols, jv, (pat.m, pat.n))

    @property
    def m(self) -> int:
        return self.prob.m + len(self.wall)

    def dvec(self, lam=None) -> np.ndarray:
        """The compliance of each row (mm/N): the links', 0 for the hard rows."""
        D = np.zeros(self.m)
        nl = self.prob.N - 1
        ext = self.ext
        if ext.law is not None and lam is not None:
            sig = lam[:nl] / ext.area_mm2
            D[:nl] = ext.link_mm * ext.law.dstrain(sig, ext.modulus_mpa) / ext.area_mm2
        else:
            D[:nl] = ext.compliance_mm_per_n
        return D

    def residual2(self, c, lam) -> np.ndarray:
        """The constraint rows: c - D lam (linear law and hard rows), c_k - L e(sigma_k) for a
        nonlinear law's links."""
        ext = self.ext
        if ext.law is None:
            return c - self.dvec() * lam
        nl = self.prob.N - 1
        r2 = np.array(c, dtype=float)
        r2[:nl] -= ext.link_mm * ext.law.strain(lam[:nl] / ext.area_mm2, ext.modulus_mpa)
        return r2

    def stretch_energy(self, c, lam) -> float:
        """E_s (N mm): sum over links of N_f A L psi(e_k), psi(e) = sigma e - int_0^sigma e."""
        ext = self.ext
        nl = self.prob.N - 1
        if ext.law is None:
            D = self.dvec()
            soft = D > 0
            return float(np.sum(c[soft] ** 2 / (2.0 * D[soft]))) if np.any(soft) else 0.0
        sig = lam[:nl] / ext.area_mm2
        e = c[:nl] / ext.link_mm
        psi = sig * e - ext.law.complementary(sig, ext.modulus_mpa)
        return float(ext.area_mm2 * ext.link_mm * np.sum(psi))

    def rows(self, P):
        """c (m,) and J (m, n): links, held azimuth bounds, wall rows."""
        prob = self.prob
        c, Jf = prob.cons(P)
        J = Jf[:, prob.cols]
        if self.wall:
            R = self.R
            idx = np.array(self.wall)
            w = (P[idx, 0] ** 2 + P[idx, 1] ** 2 - R**2) / (2.0 * R)
            Jw = np.zeros((len(idx), prob.n))
            for r, j in enumerate(self.wall):
                for a in (0, 1):
                    i = self.pos.get(3 * j + a)
                    if i is not None:
                        Jw[r, i] = P[j, a] / R
            c = np.concatenate([c, w])
            J = np.vstack([J, Jw])
        return c, J

    def evaluate(self, x, lam, order=2):
        """P, f, full gradient G of g, c, J, residuals (r1, r2) and (order 2) W (banded: J
        SparseRows and W SymBand; dense arrays otherwise)."""
        if self.banded:
            return self._evaluate_banded(x, lam, order)
        prob = self.prob
        P = prob.joints(x)
        prob.nfev += 1
        f, Gp, Hp = objective(P, prob.d, prob.p_mpa, order)
        G = -Gp.ravel()
        c, J = self.rows(P)
        r1 = G[prob.cols] + J.T @ lam
        r2 = self.residual2(c, lam)
        W = None
        if order == 2 and np.isfinite(f):
            W = prob.lagrangian_hessian(-Hp, lam).copy()
            nl = prob.m
            for r, j in enumerate(self.wall):
                for a in (0, 1):
                    i = self.pos.get(3 * j + a)
                    if i is not None:
                        W[i, i] += lam[nl + r] / self.R
        return P, f, G, c, J, r1, r2, W

    def _evaluate_banded(self, x, lam, order):
        prob = self.prob
        P = prob.joints(x)
        prob.nfev += 1
        f, Gp, Hb = objective(P, prob.d, prob.p_mpa, order, banded=True)
        G = -Gp.ravel()
        c, J = self.rows_sparse(P)
        r1 = G[prob.cols] + J.tdot(lam)
        r2 = self.residual2(c, lam)
        W = None
        if order == 2 and np.isfinite(f):
            pat = self.pattern()
            ab = pat.free_band(prob.lagrangian_band(-Hb, lam))
            nl = prob.m
            for r, j in enumerate(self.wall):
                for a in (0, 1):
                    i = pat.free[3 * j + a]
                    if i >= 0:
                        ab[0, i] += lam[nl + r] / self.R
            W = SymBand(ab)
        return P, f, G, c, J, r1, r2, W

    def step(self, W, J, lam, r1, r2):
        """The Newton step (dx, dlam) of [[W, J^T], [J, -D]], or None if singular."""
        try:
            if self.banded:
                pat = self.pattern()
                fac = pat.factor_newton(J.vals, W.ab, -self.dvec(lam))
                if fac is None:
                    return None
                return pat.solve(fac, -r1, -r2)
            n, m = W.shape[0], len(lam)
            K = np.zeros((n + m, n + m))
            K[:n, :n] = W
            K[:n, n:] = J.T
            K[n:, :n] = J
            K[n:, n:] = -np.diag(self.dvec(lam))
            step = sla.solve(K, -np.concatenate([r1, r2]), assume_a="sym")
            return step[:n], step[n:]
        except (np.linalg.LinAlgError, ValueError):
            return None

    def multipliers(self, J, Gx):
        """Least-squares multipliers: grad g + J^T lam = 0 as nearly as it can hold."""
        if self.banded:
            pat = self.pattern()
            fac = pat.factor_projection(J.vals)
            if fac is not None:
                return pat.solve(fac, -Gx, np.zeros(pat.m))[1]
            J = J.dense()
        return _lsq_multipliers(J, Gx)

    def effective_hessian(self, W, J, lam):
        """W + J_s^T D_s^-1 J_s: the Hessian of g + E_s (soft rows s), banded or dense."""
        D = self.dvec(lam)
        soft = D > 0
        if not np.any(soft):
            return W
        if self.banded:
            w = np.where(soft, 1.0 / np.where(soft, D, 1.0), 0.0)
            return SymBand(W.ab + self.pattern().jtj_band(J.vals, w))
        return W + J[soft].T @ (J[soft] / D[soft][:, None])

    def stat_floor(self, W, J, lam, x, gscale) -> float:
        """The round-off floor of the relative stationarity (:func:`.kkt.stationarity_floor`
        of the effective Hessian)."""
        return stationarity_floor(self.effective_hessian(W, J, lam), x, gscale)

    def violators(self, P) -> list[int]:
        rad = np.hypot(P[1:-1, 0], P[1:-1, 1])
        held = set(self.wall)
        out = np.nonzero(rad > self.R * (1.0 + WALL_TOL))[0] + 1
        return [int(j) for j in out if int(j) not in held]


def _lsq_multipliers(J, Gx):
    return -np.linalg.lstsq(J.T, Gx, rcond=None)[0]


def _newton(ep: _Extended, x, lam, tol, ctol, gs):
    """Damped Newton on the KKT equations with the current active sets. Returns
    (x, lam, status, iterations)."""
    L = ep.prob.L

    def merit(r1, r2):
        return float(np.sum((r1 / gs) ** 2) + np.sum((r2 / L) ** 2))

    def at_roundoff(x, G, J, W, lam, r1, r2):
        # within ROUNDOFF_ACCEPT of the tolerances, or at the stationarity one ulp of the
        # coordinates moves (stiff links: kkt.stationarity_floor of W + J_s^T D^-1 J_s; at
        # 5e-6 kPa the gradient is ~1e-6 N against link stiffnesses of ~1e4 N/mm); relative
        # to the gradient here, as the result is judged
        if np.max(np.abs(r2), initial=0.0) > ROUNDOFF_ACCEPT * ctol * L:
            return False
        gx = max(float(np.max(np.abs(G[ep.prob.cols]))), 1e-300)
        r1m = float(np.max(np.abs(r1)))
        if r1m <= ROUNDOFF_ACCEPT * tol * gx:
            return True
        return W is not None and r1m <= ep.stat_floor(W, J, lam, x, gx) * gx

    nit = 0
    last_full = None  # max |r1| before the previous step, when that step was whole
    stuck = 0  # iterations in a row at round-off level
    for nit in range(1, EXT_MAXITER + 1):
        _, f, G, _, J, r1, r2, W = ep.evaluate(x, lam)
        if not np.isfinite(f) or not np.all(np.isfinite(r1)):
            return x, lam, Status.NON_FINITE, nit
        r1max = float(np.max(np.abs(r1)))
        if r1max <= tol * gs and np.max(np.abs(r2), initial=0.0) <= ctol * L:
            return x, lam, Status.CONVERGED, nit
        floor = at_roundoff(x, G, J, W, lam, r1, r2)
        stuck = stuck + 1 if floor else 0
        if floor and ((last_full is not None and r1max > STALL_RATIO * last_full)
                      or stuck > EXT_ROUNDOFF_ITERS):
            # a whole Newton step from a point at round-off level that did not halve the
            # residual: the floor of the arithmetic (as in .newton; elastic fibers at 3e-5 kPa near rest
            # spun to the iteration limit at stationarity 6e-7), or more than
            # EXT_ROUNDOFF_ITERS iterations in a row at that level (cut steps there too)
            return x, lam, Status.CONVERGED, nit
        step = ep.step(W, J, lam, r1, r2)
        if step is None:
            return x, lam, Status.NON_FINITE, nit
        dx, dl = step
        phi0 = merit(r1, r2)
        alpha = 1.0
        for _ in range(EXT_LINE_SEARCH_STEPS):
            xt, lt = x + alpha * dx, lam + alpha * dl
            _, ft, _, _, _, r1t, r2t, _ = ep.evaluate(xt, lt, order=1)
            if np.isfinite(ft) and merit(r1t, r2t) <= (1.0 - 2.0 * EXT_ARMIJO * alpha) * phi0:
                break
            alpha *= 0.5
        else:
            # at round-off level no merit decrease is measurable: converged if the residuals
            # are within ROUNDOFF_ACCEPT of the tolerances (as the Newton method of .newton;
            # at 5.6e-4 kPa, h/r 0.65, alpha 68.6, t 7.3, N 48, elastic fibers, the iteration
            # stopped at stationarity 2e-8 and a sweep point failed)
            if floor:
                return x, lam, Status.CONVERGED, nit
            return x, lam, Status.LINE_SEARCH_FAILED, nit
        last_full = r1max if alpha == 1.0 and floor else None
        x, lam = xt, lt
    return x, lam, Status.MAX_ITER, nit


def solve_extended(prob: ChainProblem, P0: np.ndarray, ext: Extensions, tol: float,
                   ctol: float, linalg: str = "banded", eig: bool = False):
    """Equilibrium of ``prob`` (its held azimuth bounds as given) with the extensions, from
    joints P0 (N, 3). Returns (KKTPoint, status, iterations, wall joints, stretch energy N mm);
    the KKTPoint's multipliers are the links', the held azimuth bounds', then the wall rows';
    its W is the Hessian of g + E_s, its J the hard rows (azimuth bounds, wall), and with
    ``eig`` it carries the tangent eigenvalue. ``linalg``: "banded" (O(N) per iteration) or
    "dense" (the reference)."""
    ep = _Extended(prob, ext, banded=linalg == "banded")
    P0 = np.array(P0, dtype=float)
    if ep.R is not None:
        rad = np.hypot(P0[1:-1, 0], P0[1:-1, 1])
        out = rad >= ep.R * (1.0 - 1e-9)
        P0[1:-1][out, :2] *= (ep.R / rad[out])[:, None]
        ep.wall = [int(j) + 1 for j in np.nonzero(out)[0]]
    x = prob.pack(P0)
    _, f, G, c, J, _, _, _ = ep.evaluate(x, np.zeros(ep.m), order=1)
    gs = max(float(np.max(np.abs(G[prob.cols]))), 1e-300)
    lam = ep.multipliers(J, G[prob.cols])
    if ext.compliance_mm_per_n > 0 and ext.law is None:
        # start the compliant rows from their constitutive law
        nl = prob.N - 1
        lam[:nl] = np.maximum(lam[:nl], c[:nl] / ext.compliance_mm_per_n)
    total = 0
    changes = 0
    while True:
        x, lam, status, nit = _newton(ep, x, lam, tol, ctol, gs)
        total += nit
        if status != Status.CONVERGED or ep.R is None:
            break
        if changes >= WALL_CHANGES_PER_JOINT * prob.N:
            status = Status.MAX_ITER
            break
        P = prob.joints(x)
        nb = prob.m
        lw = lam[nb:]
        new = ep.violators(P)
        if new:
            ep.wall.extend(new)
            lam = np.concatenate([lam, np.zeros(len(new))])
            changes += 1
            continue
        if lw.size and np.min(lw) < -WALL_RELEASE_TOL * gs:
            k = int(np.argmin(lw))
            del ep.wall[k]
            lam = np.delete(lam, nb + k)
            changes += 1
            continue
        break
    P, f, G, c, J, r1, r2, W = ep.evaluate(x, lam)
    D = ep.dvec(lam)
    soft = D > 0
    e_s = ep.stretch_energy(c, lam)
    gsx = max(float(np.max(np.abs(G[prob.cols]))), 1e-300)
    stat = float(np.max(np.abs(r1)) / gsx)
    cres = float(np.max(np.abs(r2), initial=0.0) / prob.L)
    if ep.banded:
        if W is None:  # f not finite at the last point
            W = SymBand(np.full((1, prob.n), np.nan))
            pt = KKTPoint(P=P, G=G, lam=lam, stat=stat, cres=cres, f=f - e_s, W=W,
                          J=J, certified=False)
            return pt, Status.NON_FINITE, total, tuple(ep.wall), e_s
        pt = _certify_banded(ep, P, G, lam, stat, cres, f - e_s, W, J, soft, D, eig,
                             stationarity_floor_of=(x, gsx))
        return pt, status, total, tuple(ep.wall), e_s
    if np.any(soft):
        Wp = W + J[soft].T @ (J[soft] / D[soft][:, None])
    else:
        Wp = W
    Jh = J[~soft]
    if Jh.shape[0]:
        Lc, _ = certify(Wp, Jh, hessian_scale(Wp))
        certified = Lc is not None
    else:
        certified = sla.eigvalsh(Wp)[0] > 0 if np.all(np.isfinite(Wp)) else False
    tmax = tangent_max_eig(Wp, Jh) if eig else None
    pt = KKTPoint(P=P, G=G, lam=lam, stat=stat, cres=cres, f=f - e_s, W=Wp, J=Jh,
                  certified=bool(certified), tangent_max_eig=tmax,
                  stat_floor=stationarity_floor(Wp, x, gsx) if np.all(np.isfinite(Wp)) else 0.0)
    return pt, status, total, tuple(ep.wall), e_s


def _certify_banded(ep: _Extended, P, G, lam, stat, cres, f, W: SymBand, J: SparseRows,
                    soft, D, eig: bool, stationarity_floor_of=None) -> KKTPoint:
    """The KKTPoint of the banded iteration: W + J_s^T D_s^-1 J_s (the Hessian of g + E_s) in
    the band, certified on null(J_h) by band Cholesky factors of it + rho J_h^T J_h, and with
    ``eig`` the tangent eigenvalue (Lanczos on banded solves, the dense form if that fails)."""
    pat = ep.pattern()
    hard = ~soft
    Wp = W.ab
    if np.any(soft):
        Wp = Wp + pat.jtj_band(J.vals, np.where(soft, 1.0 / np.where(soft, D, 1.0), 0.0))
    certified = False
    if np.all(np.isfinite(Wp)):
        if np.any(hard):
            scale = max(float(np.max(np.abs(Wp[0]))), 1e-300)
            JtJ = pat.jtj_band(J.vals, hard.astype(float))
            certified = any(band_cholesky(Wp + (rho * scale) * JtJ) is not None
                            for rho in CERTIFICATE_RHOS)
        else:
            certified = band_cholesky(Wp) is not None
    sel = hard[J.rows]
    renum = np.cumsum(hard) - 1
    Jh = SparseRows(renum[J.rows[sel]], J.cols[sel], J.vals[sel], (int(hard.sum()), pat.n))
    Wb = SymBand(Wp)
    tmax = None
    if eig:
        if certified:
            tmax = tangent_max_eig_banded(ep.prob, Wb, np.where(sel, J.vals, 0.0), pat,
                                          cdiag=soft.astype(float))
        if tmax is None:
            tmax = tangent_max_eig(Wb, Jh)
    floor = 0.0
    if stationarity_floor_of is not None and np.all(np.isfinite(Wp)):
        floor = stationarity_floor(Wb, *stationarity_floor_of)  # (x, gradient scale)
    return KKTPoint(P=P, G=G, lam=lam, stat=stat, cres=cres, f=f, W=Wb, J=Jh,
                    certified=bool(certified), tangent_max_eig=tmax, stat_floor=floor)


def extension_fields(spec, prob: ChainProblem, pt: KKTPoint, ext: Extensions,
                     wall: tuple[int, ...], e_s: float) -> dict:
    """The result fields of the extensions: the fiber law, the largest fiber stress (MPa) and
    whether it exceeds the law's strength, a superelastic fiber's martensite fractions, the
    wall force and contact joints."""
    design = spec.design
    out: dict = {"fiber_compliance": isinstance(spec.fiber, LinearElastic),
                 "pipe_radius_mm": ext.pipe_radius_mm, "stretch_energy": e_s,
                 "fiber_law": spec.fiber.name, "model": spec}
    lam = pt.lam
    nl = prob.N - 1
    if design.n_fibers > 0 and design.fiber_diameter_mm > 0:
        T = fiber_tensions(design, pt.P, lam[:nl])
        stress = float(np.max(T) / fiber_area_mm2(design))
        out["fiber_stress_mpa"] = stress
        out["fiber_overstressed"] = bool(stress > spec.fiber.strength_mpa)
        if out["fiber_overstressed"] and spec.fiber.extensible:
            # (inextensible fibers: the stress near rest grows without bound by construction;
            # the result's flag says it for every law)
            warnings.warn(
                f"fiber stress {stress:.0f} MPa exceeds the NiTi strength "
                f"{spec.fiber.strength_mpa:.0f} MPa (fiber strength_mpa) at p = "
                f"{prob.p_kpa:g} kPa, h = {pt.P[-1, 2]:.4g} mm", stacklevel=4)
    if ext.law is not None:
        out["fiber_transformed"] = ext.law.fraction(lam[:nl] / ext.area_mm2)
    if ext.pipe_radius_mm is not None:
        lw = lam[prob.m:]
        out["wall_force_n"] = float(np.sum(lw))
        out["wall_joints"] = tuple(int(j) for j in wall)
        out["wall_multipliers"] = np.array(lw)
    return out


def extended_result(res, fields: dict):
    """The SolveResult ``res`` with the extension fields (its f already includes -E_s)."""
    return replace(res, **fields)
