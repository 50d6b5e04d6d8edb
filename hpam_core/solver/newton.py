"""Equilibrium shapes of one h-PAM: maximise f = pV - E_rubber - N_fiber E_fiber (eq. 3).

One entry point, :func:`solve`, with ``method=``:

- ``"newton"`` (default): the fiber's interior joints in Cartesian coordinates, with one
  constraint per link (|x_{k+1} - x_k| = L). A null-space SQP with the exact Hessian: every
  iteration eigen-decomposes the reduced Hessian, flips negative curvature (so it climbs to a
  maximum and steps off saddles), and a line search on an l1 merit with a second-order correction
  globalises it. In these coordinates the azimuth aliases of the angle form cannot occur, the
  elevation bound (17) holds by construction, and no link direction is singular.
- ``"slsqp"``: the paper's fmincon-SQP recipe with scipy: link angles (theta_i, phi_i) under
  bounds (16)-(17), end constraints (18)-(20), finite-difference gradients as fmincon uses by
  default (``options={"jac": "exact"}`` gives it exact gradients). The baseline.

The height constraint (20) is on when ``h_mm`` or ``eps`` is given, off for the maximum
contraction. The force F = -df*/dh is the multiplier of (20) by the envelope theorem.
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import scipy.linalg as sla
import scipy.optimize as sopt
from scipy.linalg.lapack import dpotrf as _potrf
from scipy.linalg.lapack import dpotrs as _potrs

from .._blas import single_thread_blas
from ..design import MuscleDesign
from ..energy import energy_terms, objective
from ..result import STATUS_MESSAGES, ConvergenceError, SolveResult

DEFAULT_OPTIONS = {
    "tol": 1e-9,  # stationarity, relative to max |grad f|
    "ctol": 1e-9,  # link length residual, relative to L (2e-9 mm on a 2 mm link)
    "maxiter": 200,
    "curv_tol": 1e-9,  # tangent-space eigenvalue (relative) above which a point is a saddle
    "eig": False,  # report the tangent-space eigenvalue (costs one eigen-decomposition)
}


def _check_p(p_kpa) -> float:
    try:
        p = float(p_kpa)
    except (TypeError, ValueError):
        raise ValueError(f"p_kpa must be a real number, got {p_kpa!r}") from None
    if not math.isfinite(p) or p <= 0.0:
        raise ValueError(f"p_kpa must be finite and > 0 kPa, got {p}")
    return p


def _target_height(design: MuscleDesign, h_mm, eps) -> float | None:
    if h_mm is not None and eps is not None:
        raise ValueError("give h_mm or eps, not both")
    if eps is not None:
        e = float(eps)
        if not math.isfinite(e) or not 0.0 < e < 1.0:
            raise ValueError(f"eps must be in (0, 1) (0 is the singular relaxed state), got {eps}")
        return design.h_max_mm * (1.0 - e)
    if h_mm is not None:
        h = float(h_mm)
        if not math.isfinite(h) or not 0.0 < h < design.h_max_mm:
            raise ValueError(
                f"h_mm must be in (0, h_max_mm = {design.h_max_mm}) mm "
                f"(h_max is the singular relaxed state), got {h_mm}"
            )
        return h
    return None


# ---------------------------------------------------------------------------------------------
# Initial shapes
# ---------------------------------------------------------------------------------------------


def initial_shape(design: MuscleDesign, h_mm: float) -> np.ndarray:
    """A feasible-ish (N, 3) start at height h: the straight fiber compressed to h and bulged
    radially (a sine profile) until its length is the fiber's, resampled at equal arc length."""
    N = design.n_joints
    a = design.alpha_rad
    r = design.r_mm
    s = np.linspace(0.0, 1.0, 121)[:, None]
    A = np.array([r, 0.0, 0.0])
    B = np.array([r * math.cos(a), r * math.sin(a), h_mm])
    line = (1.0 - s) * A + s * B
    rad = np.hypot(line[:, 0], line[:, 1])
    nrm = np.zeros_like(line)
    nrm[:, 0] = line[:, 0] / rad
    nrm[:, 1] = line[:, 1] / rad
    bump = np.sin(np.pi * s) * nrm
    total = design.fiber_length_mm
    # curve length for a range of bulge amplitudes at once, then interpolate the amplitude
    b = total * np.linspace(0.0, 1.0, 65) ** 2
    curves = line[None] + b[:, None, None] * bump[None]
    dc = np.diff(curves, axis=1)
    lengths = np.sqrt(np.einsum("bsk,bsk->bs", dc, dc)).sum(axis=1)
    bb = float(np.interp(total, lengths, b))
    c = line + bb * bump
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(c, axis=0), axis=1))])
    t = np.linspace(0.0, arc[-1], N)
    return np.stack([np.interp(t, arc, c[:, j]) for j in range(3)], -1)


# ---------------------------------------------------------------------------------------------
# The Newton (null-space SQP) method
# ---------------------------------------------------------------------------------------------


class _Problem:
    """Free variables: interior joints 2..N-1 (Cartesian), plus z_N when the height is free."""

    def __init__(self, design: MuscleDesign, p_kpa: float, h_mm: float | None):
        self.d = design
        self.p_mpa = p_kpa / 1000.0
        self.N = design.n_joints
        self.L = design.link_mm
        a = design.alpha_rad
        r = design.r_mm
        self.A = np.array([r, 0.0, 0.0])
        self.B = np.array([r * math.cos(a), r * math.sin(a), 0.0 if h_mm is None else h_mm])
        self.free_h = h_mm is None
        N = self.N
        cols = list(range(3, 3 * (N - 1)))
        if design.alpha_deg == 0.0:
            # bounds (16) read 0 <= theta <= pi, i.e. dy >= 0 for every link, and sum dy = 0:
            # the fiber lies in the plane y = 0, so the y coordinates are not variables
            cols = [c for c in cols if c % 3 != 1]
        if self.free_h:
            cols.append(3 * (N - 1) + 2)
        self.cols = np.array(cols)
        self._contiguous = design.alpha_deg != 0.0 and not self.free_h
        self._template = np.concatenate([self.A, np.zeros(3 * (N - 2)), self.B])
        self.n = len(cols)
        self.active: list[tuple[int, int]] = []  # azimuth bounds (16) held as equalities
        beta = design.alpha_rad + math.pi
        # b_lo = dy >= 0 (theta >= 0), b_hi = sin(beta) dx - cos(beta) dy >= 0 (theta <= beta)
        self._bound_dir = np.array([[0.0, 1.0], [math.sin(beta), -math.cos(beta)]])
        self._beta = beta
        self.nfev = 0
        # constant Hessian pattern of the link constraints: c_k = (|d_k|^2 - L^2) / (2L)
        k = np.arange(N - 1)
        self._k = k
        n3 = 3 * N
        j = np.arange(n3)
        self._diag_idx = j * n3 + j
        o = np.arange(3 * (N - 1))
        self._off_idx = o * n3 + o + 3
        self._off_idx_t = (o + 3) * n3 + o

    def joints(self, x: np.ndarray) -> np.ndarray:
        P = self._template.copy()
        P[self.cols] = x
        return P.reshape(self.N, 3)

    def pack(self, P: np.ndarray) -> np.ndarray:
        return np.asarray(P, dtype=float).reshape(-1)[self.cols].copy()

    def value(self, x) -> float:
        self.nfev += 1
        f, _, _ = objective(self.joints(x), self.d, self.p_mpa, 0)
        return -float(f)

    @property
    def m(self) -> int:
        return self.N - 1 + len(self.active)

    def cons(self, P) -> tuple[np.ndarray, np.ndarray]:
        """c (m,) and the full Jacobian (m, 3N): link lengths, then the active azimuth bounds."""
        D = np.diff(P, axis=0)
        c = (np.einsum("ij,ij->i", D, D) - self.L**2) / (2.0 * self.L)
        N = self.N
        J = np.zeros((self.m, N, 3))
        k = self._k
        J[k, k] = -D / self.L
        J[k, k + 1] = D / self.L
        if self.active:
            links = np.array([a[0] for a in self.active])
            dirs = self._bound_dir[[a[1] for a in self.active]]
            c = np.concatenate([c, np.einsum("ij,ij->i", D[links, :2], dirs)])
            rows = np.arange(N - 1, self.m)
            J[rows, links, :2] = -dirs
            J[rows, links + 1, :2] = dirs
        return c, J.reshape(self.m, 3 * N)

    def violated_bounds(self, P, tol: float = 1e-9) -> list[tuple[int, int]]:
        """Links not held whose azimuth left [0, alpha + pi] (bounds 16), with the nearer side."""
        held = {a[0] for a in self.active}
        return [v for v in azimuth_violations(self.d, P, tol) if v[0] not in held]

    def update_active(self, P) -> bool:
        """Release held links that crossed to the opposite ray of their bound line (they are then
        inside the bounds), add links that left the bounds. True if the set changed."""
        D = np.diff(P, axis=0)[:, :2]
        rays = np.array([[1.0, 0.0], [math.cos(self._beta), math.sin(self._beta)]])
        keep = [a for a in self.active if D[a[0]] @ rays[a[1]] > 0.0]
        changed = len(keep) != len(self.active)
        self.active[:] = keep
        new = self.violated_bounds(P)
        self.active.extend(new)
        return changed or bool(new)

    def lagrangian_hessian(self, H: np.ndarray, lam: np.ndarray) -> np.ndarray:
        """(H + sum_k lam_k Hess(c_k)) restricted to the free variables. H: (3N, 3N), consumed."""
        s = lam[: self.N - 1] / self.L  # the bounds are linear: no curvature
        Hf = H.reshape(-1)
        Hf[self._diag_idx] += np.repeat(np.concatenate([s, [0.0]]) + np.concatenate([[0.0], s]), 3)
        s3 = np.repeat(s, 3)
        Hf[self._off_idx] -= s3
        Hf[self._off_idx_t] -= s3
        if self._contiguous:
            return H[3 : 3 * (self.N - 1), 3 : 3 * (self.N - 1)]
        return H[np.ix_(self.cols, self.cols)]

    def force(self, G_full: np.ndarray, lam: np.ndarray, P: np.ndarray) -> float:
        """F = -df*/dh = d(g + lam.c)/dz_N with g = -f (envelope theorem)."""
        dz_last = P[-1, 2] - P[-2, 2]
        return float(G_full[-1] + lam[self.N - 2] * dz_last / self.L)


def _chol(A):
    """Lower Cholesky factor (LAPACK potrf), or None when A is not positive definite."""
    c, info = _potrf(A, lower=1, clean=0)
    return c if info == 0 else None


def _cho_solve(c, b):
    x, info = _potrs(c, b, lower=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"potrs failed with info={info}")
    return x


def _certify(W, J, scale):
    """Cholesky of W + rho J^T J for growing rho: a factor proves W positive definite on the
    null space of J (Finsler's lemma), i.e. second-order sufficiency for the maximum of f."""
    JtJ = J.T @ J
    for rho in (1.0, 1e2, 1e4):
        Lc = _chol(W + (rho * scale) * JtJ)
        if Lc is not None:
            return Lc, rho * scale
    return None, 0.0


def _first_order(prob: _Problem, P: np.ndarray, G: np.ndarray):
    """Constraints c, their Jacobian J on the free variables, the Cholesky factor of J J^T,
    least-squares multipliers (grad g + J^T lam = 0), the relative stationarity, the relative
    link residual and the gradient scale; None if J J^T is singular."""
    c, Jf = prob.cons(P)
    Gx = G[prob.cols]
    J = Jf[:, prob.cols]
    JJt = _chol(J @ J.T)
    if JJt is None:
        return None
    lam = -_cho_solve(JJt, J @ Gx)
    gscale = max(np.max(np.abs(Gx)), 1e-300)
    stat = np.max(np.abs(Gx + J.T @ lam)) / gscale
    return c, J, JJt, lam, stat, np.max(np.abs(c)) / prob.L, gscale


def _newton(prob: _Problem, x0: np.ndarray, opts: dict):
    tol, ctol, maxit = opts["tol"], opts["ctol"], opts["maxiter"]
    cols = prob.cols
    x = x0.copy()
    mu = 0.0
    status = 1
    nit = 0
    perturbed = 0
    changes = 0
    info = {}
    rho = None
    # After a full Newton step from a point already close (stationarity <= 1e-5) and certified,
    # the next check needs the gradient only: the Hessian moved by O(1e-5) relative, far inside
    # the certified curvature margin (~1e-3), so the previous certificate stands.
    light_ok = opts.get("light_check", True) and not opts.get("eig", False)
    prev = None  # (stat, certified, W) of the previous iterate when its full step was taken
    for nit in range(1, maxit + 1):
        P = prob.joints(x)
        light = light_ok and prev is not None and prev[0] <= 1e-5 and prev[1]
        f, Gp, Hp = objective(P, prob.d, prob.p_mpa, 1 if light else 2)
        prob.nfev += 1
        if not np.isfinite(f):
            status = 4
            break
        G = -Gp.ravel()
        fo = _first_order(prob, P, G)
        if fo is None:  # links of length L are never parallel in a valid chain
            status = 4
            break
        c, J, JJt, lam, stat, cres, gscale = fo
        if light:
            if stat <= tol and cres <= ctol and not np.any(lam[prob.N - 1 :] > 1e-7 * gscale):
                info = dict(P=P, G=G, lam=lam, stat=stat, cres=cres, f=f, W=prev[2], J=J,
                            certified=True)
                status = 0
                break
            f, Gp, Hp = objective(P, prob.d, prob.p_mpa, 2)  # not yet: a full iteration
        prev = None
        Gx = G[cols]
        W = prob.lagrangian_hessian(-Hp, lam)
        wscale = max(np.max(np.abs(np.diag(W))), 1e-300)
        Lc, rho = _certify(W, J, wscale)
        info = dict(P=P, G=G, lam=lam, stat=stat, cres=cres, f=f, W=W, J=J, certified=Lc is not None)
        converged = stat <= tol and cres <= ctol
        if converged and prob.active and changes < 4 * prob.N:
            # an active bound whose multiplier has the wrong sign is released (active set)
            lam_b = lam[prob.N - 1 :]
            j = int(np.argmax(lam_b))
            if lam_b[j] > 1e-7 * gscale:
                del prob.active[j]
                changes += 1
                mu = 0.0
                continue
        if Lc is not None:
            if converged:
                status = 0
                break
            # Newton-KKT step on the augmented system (W + rho J^T J) d + J^T l = -G - rho J^T c
            m = prob.m
            X = _cho_solve(Lc, np.column_stack([J.T, Gx + rho * (J.T @ c)]))
            XJ, Xr = X[:, :m], X[:, m]
            Sc = _chol(J @ XJ)
            if Sc is None:
                status = 4
                break
            lp = _cho_solve(Sc, c - J @ Xr)
            d = -(Xr + XJ @ lp)
            newton_step = (stat, True, W)
        else:
            # indefinite on the tangent space: null-space step with flipped curvature
            Q, R = np.linalg.qr(J.T, mode="complete")
            m = prob.m
            Y, Z, R1 = Q[:, :m], Q[:, m:], R[:m]
            w, V = np.linalg.eigh(Z.T @ W @ Z)
            ws = max(np.max(np.abs(w)), 1e-300)
            if converged:
                if w[0] / ws >= -opts["curv_tol"]:
                    status = 0  # positive semi-definite within tolerance
                    break
                if perturbed >= 5:
                    status = 3
                    break
                # a saddle: step along the direction of negative curvature (both signs tried)
                v = Z @ V[:, 0]
                v = v / np.max(np.abs(v))
                best = None
                for step in (0.3, 0.1, 0.03, 0.01):
                    for sgn in (1.0, -1.0):
                        xt = x + sgn * step * prob.L * v
                        gt = prob.value(xt)
                        if np.isfinite(gt) and (best is None or gt < best[0]):
                            best = (gt, xt)
                    if best is not None and best[0] < -f:
                        break
                perturbed += 1
                mu = 0.0
                x = best[1]
                continue
            dn = -Y @ sla.solve_triangular(R1, c, trans="T")
            wmod = np.maximum(np.abs(w), 1e-8 * ws)
            gr = Z.T @ (Gx + W @ dn)
            # flipped-curvature Newton step, each eigen-component capped at a fraction of a link
            # (a box trust region): soft or negative modes cannot swamp the rest of the step
            newton_step = None
            comp = np.clip(-(V.T @ gr) / wmod, -0.25 * prob.L, 0.25 * prob.L)
            if w[0] < -opts["curv_tol"] * ws and abs(comp[0]) < 0.05 * prob.L:
                # near a saddle the gradient has no grip on the negative mode: step along it
                comp[0] = math.copysign(0.05 * prob.L, comp[0] if comp[0] != 0 else 1.0)
            d = dn + Z @ (V @ comp)
        # l1 merit line search with a second-order correction (against the Maratos effect)
        mu = max(mu, 2.0 * np.max(np.abs(lam)) + 1e-12)
        csum = np.sum(np.abs(c))
        phi0 = -f + mu * csum
        dphi = min(Gx @ d - mu * csum, 0.0)
        alpha = 1.0
        accepted = False
        if newton_step is not None and stat <= 1e-4 and cres <= 1e-6:
            # inside the region of quadratic convergence a certified Newton step is taken whole;
            # the next iteration's check verifies it (and falls back to full iterations)
            xt = x + d
            accepted = True
        for ls in range(0 if accepted else 40):
            xt = x + alpha * d
            gt = prob.value(xt)
            if np.isfinite(gt):
                ct, _ = prob.cons(prob.joints(xt))
                if gt + mu * np.sum(np.abs(ct)) <= phi0 + 1e-4 * alpha * dphi:
                    accepted = True
                    break
                if ls == 0:
                    xs = xt - J.T @ _cho_solve(JJt, ct)
                    gs = prob.value(xs)
                    if np.isfinite(gs):
                        cs, _ = prob.cons(prob.joints(xs))
                        if gs + mu * np.sum(np.abs(cs)) <= phi0 + 1e-4 * dphi:
                            xt = xs
                            accepted = True
                            break
            alpha *= 0.5
        if not accepted:
            # at round-off level no merit decrease is measurable: accept if already tiny
            if stat < 1e3 * tol and cres < 1e3 * ctol:
                xt = x + d
            else:
                status = 2
                break
        x = xt
        prev = newton_step if alpha == 1.0 else None
        if changes < 4 * prob.N and prob.update_active(prob.joints(x)):
            changes += 1  # bounds held as equalities from the next iteration on
            mu = 0.0
    return x, status, nit, info


# ---------------------------------------------------------------------------------------------
# The SLSQP baseline (paper's angle parametrisation)
# ---------------------------------------------------------------------------------------------


def _angles_to_joints(design: MuscleDesign, th: np.ndarray, ph: np.ndarray) -> np.ndarray:
    L = design.link_mm
    u = np.stack([np.cos(ph) * np.cos(th), np.cos(ph) * np.sin(th), np.sin(ph)], -1)
    P = np.zeros((design.n_joints, 3))
    P[0] = (design.r_mm, 0.0, 0.0)
    P[1:] = P[0] + L * np.cumsum(u, axis=0)
    return P


def joints_to_angles(P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Link azimuths theta_i in (-pi, pi] and elevations phi_i of a chain (eq. 6 inverted)."""
    d = np.diff(P, axis=0)
    return np.arctan2(d[:, 1], d[:, 0]), np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))


def _slsqp(design: MuscleDesign, p_kpa: float, h_mm: float | None, P0: np.ndarray, opts: dict):
    n = design.n_joints - 1
    L = design.link_mm
    p_mpa = p_kpa / 1000.0
    a = design.alpha_rad
    th0, ph0 = joints_to_angles(P0)
    th0 = np.where(th0 < -0.5 * np.pi, th0 + 2 * np.pi, th0)  # into (0, a + pi) where possible
    th0 = np.clip(th0, 1e-9, a + np.pi - 1e-9)
    z0 = np.concatenate([th0, ph0])
    counter = {"nfev": 0}

    def split(z):
        return z[:n], z[n:]

    def fun(z):
        th, ph = split(z)
        P = _angles_to_joints(design, th, ph)
        f, g, _ = objective(P, design, p_mpa, 1)
        counter["nfev"] += 1
        # chain rule: dP_i/dangle_k = L du_k for i > k
        S = np.cumsum(g[::-1], axis=0)[::-1][1:]  # sum_{i >= k+1} g_i, (n, 3)
        cph, sph, cth, sth = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th)
        du_th = np.stack([-cph * sth, cph * cth, 0 * th], -1)
        du_ph = np.stack([-sph * cth, -sph * sth, cph], -1)
        grad = L * np.concatenate([np.sum(S * du_th, 1), np.sum(S * du_ph, 1)])
        if not np.isfinite(f):
            return 1e30, np.zeros_like(z)
        return -float(f), -grad

    def end(z):
        th, ph = split(z)
        cph = np.cos(ph)
        return L * np.array(
            [np.sum(cph * np.cos(th)), np.sum(cph * np.sin(th)), np.sum(np.sin(ph))]
        )

    def end_jac(z):
        th, ph = split(z)
        cph, sph, cth, sth = np.cos(ph), np.sin(ph), np.cos(th), np.sin(th)
        return L * np.array(
            [
                np.concatenate([-cph * sth, -sph * cth]),
                np.concatenate([cph * cth, -sph * sth]),
                np.concatenate([0 * th, cph]),
            ]
        )

    r = design.r_mm
    target = np.array([r * math.cos(a) - r, r * math.sin(a), 0.0 if h_mm is None else h_mm])
    rows = [0, 1] if h_mm is None else [0, 1, 2]  # eq. (20) only at a fixed height
    exact = opts.get("jac", "2-point") == "exact"
    cons = {"type": "eq", "fun": lambda z: (end(z) - target)[rows]}
    if exact:
        cons["jac"] = lambda z: end_jac(z)[rows]
    bounds = [(0.0, a + np.pi)] * n + [(-np.pi / 2, np.pi / 2)] * n
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = sopt.minimize(
            fun if exact else (lambda z: fun(z)[0]),
            z0,
            jac=True if exact else "2-point",
            method="SLSQP",
            bounds=bounds,
            constraints=[cons],
            options={"maxiter": 10000, "ftol": opts.get("ftol", 1e-12 if exact else 1e-10)},
        )
    th, ph = split(res.x)
    return _angles_to_joints(design, th, ph), res, counter["nfev"]


# ---------------------------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------------------------


def _tangent_max_eig(W: np.ndarray, J: np.ndarray) -> float:
    """Largest eigenvalue of the Hessian of the Lagrangian of f on null(J), relative to the
    largest magnitude (W is the Lagrangian Hessian of g = -f)."""
    m = J.shape[0]
    Q, _ = np.linalg.qr(J.T, mode="complete")
    Z = Q[:, m:]
    w = np.linalg.eigvalsh(Z.T @ W @ Z)
    return float(-w[0] / max(np.max(np.abs(w)), 1e-300))


def _diagnose(prob: _Problem, P: np.ndarray) -> dict:
    """First- and second-order conditions at P in the Cartesian formulation (any method)."""
    f, Gp, Hp = objective(P, prob.d, prob.p_mpa, 2)
    G = -Gp.ravel()
    c, Jf = prob.cons(P)
    cols = prob.cols
    J = Jf[:, cols]
    lam = -np.linalg.lstsq(J.T, G[cols], rcond=None)[0]
    resid = G[cols] + J.T @ lam
    W = prob.lagrangian_hessian(-Hp, lam)
    Lc, _ = _certify(W, J, max(np.max(np.abs(np.diag(W))), 1e-300))
    return dict(
        P=P,
        G=G,
        lam=lam,
        stat=float(np.max(np.abs(resid)) / max(np.max(np.abs(G[cols])), 1e-300)),
        cres=float(np.max(np.abs(np.linalg.norm(np.diff(P, axis=0), axis=1) - prob.L)) / prob.L),
        f=f,
        W=W,
        J=J,
        certified=Lc is not None,
    )


def azimuth_violations(design: MuscleDesign, P: np.ndarray, tol: float = 1e-9):
    """(link, side) of each link whose azimuth is outside the closed bounds (16), [0, alpha + pi];
    side 0 is the theta = 0 bound, 1 the theta = alpha + pi bound (the nearer one). Vertical
    links have no azimuth and never violate."""
    D = np.diff(P, axis=0)
    rho = np.hypot(D[:, 0], D[:, 1])
    beta = design.alpha_rad + math.pi
    th = np.mod(np.arctan2(D[:, 1], D[:, 0]), 2 * np.pi)
    bad = (rho > 1e-9 * design.link_mm) & (th > beta + tol) & (th < 2 * np.pi - tol)
    return [(int(k), 1 if th[k] - beta < 2 * np.pi - th[k] else 0) for k in np.nonzero(bad)[0]]


def _build_result(prob, info, status, nit, method, opts) -> SolveResult:
    d = prob.d
    P = info["P"]
    terms = energy_terms(P, d, prob.p_mpa)
    h = float(P[-1, 2])
    force = 0.0 if prob.free_h else prob.force(info["G"], info["lam"], P)
    r_max = float(np.max(np.hypot(P[:, 0], P[:, 1])))
    ok_first = info["stat"] <= 10 * opts["tol"] and info["cres"] <= 10 * opts["ctol"]
    tmax = _tangent_max_eig(info["W"], info["J"]) if opts.get("eig", True) else None
    second_ok = info["certified"] or (tmax is not None and tmax <= opts["curv_tol"])
    if status in (0, 5) and not ok_first:
        status = 1 if method == "newton" else 7
    if status in (0, 5) and ok_first and not second_ok:
        status = 3
    if status == 5 and ok_first and second_ok:
        status = 0
    if status == 0 and azimuth_violations(d, P, 1e-6):
        status = 6
    allfinite = np.all(np.isfinite(P)) and np.isfinite(terms.f) and np.isfinite(force)
    if not allfinite:
        status = 4
    return SolveResult(
        joints=P,
        h_mm=h,
        eps=1.0 - h / d.h_max_mm,
        p_kpa=prob.p_mpa * 1000.0,
        f=terms.f,
        volume_mm3=terms.volume_mm3,
        e_rubber=terms.e_rubber,
        e_fiber=terms.e_fiber,
        force_n=force,
        r_max_mm=r_max,
        expansion=(r_max - d.r_mm) / d.r_mm,
        success=status == 0,
        status=status,
        message=STATUS_MESSAGES[status],
        nit=nit,
        nfev=prob.nfev,
        constraint_residual=info["cres"],
        stationarity=info["stat"],
        tangent_max_eig=tmax,
        second_order=second_ok,
        max_contraction=prob.free_h,
        method=method,
        multipliers=info["lam"],
    )


METHODS = ("newton", "slsqp")


def solve(
    design: MuscleDesign,
    p_kpa: float,
    h_mm: float | None = None,
    *,
    eps: float | None = None,
    method: str = "newton",
    x0: np.ndarray | None = None,
    options: dict | None = None,
) -> SolveResult:
    """Equilibrium of ``design`` at gauge pressure ``p_kpa`` (kPa).

    With ``h_mm`` (mm) or ``eps`` (contraction, h = h_max (1 - eps)) the height is fixed
    (eq. 20 on); with neither, the height is free and the result is the maximum contraction.
    ``x0``: starting joints (N, 3) (e.g. a previous result's ``joints``; its height is moved to
    the target). ``options``: ``tol``, ``ctol``, ``maxiter``, ``curv_tol``, ``eig`` (see
    DEFAULT_OPTIONS); ``light_check`` (newton, default True: gradient-only convergence checks
    after a certified step from a near-converged point); ``jac`` ("2-point" or "exact") and
    ``ftol`` (slsqp). Unknown options warn.

    Returns a :class:`SolveResult`; check ``success`` (a failed solve says why in ``message``).

    >>> from hpam_core import preset, solve
    >>> res = solve(preset("table1-a60"), p_kpa=50)
    >>> res.success, round(res.eps, 3)  # doctest: +SKIP
    (True, 0.2)
    """
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; valid: {list(METHODS)}")
    if not isinstance(design, MuscleDesign):
        raise ValueError(f"design must be a MuscleDesign, got {type(design).__name__}")
    p = _check_p(p_kpa)
    h = _target_height(design, h_mm, eps)
    opts = dict(DEFAULT_OPTIONS)
    for k, v in (options or {}).items():
        if k not in DEFAULT_OPTIONS and k not in ("ftol", "jac", "light_check"):
            warnings.warn(f"unknown solver option {k!r} ignored", stacklevel=2)
        opts[k] = v
    if method == "slsqp":
        # SLSQP stops on its own ftol; judge its stationarity at a tolerance it can reach
        # (finite-difference gradients), unless the caller sets one
        opts["tol"] = (options or {}).get("tol", 1e-6)
        opts["ctol"] = (options or {}).get("ctol", 1e-8)
    prob = _Problem(design, p, h)
    if x0 is None:
        P0 = initial_shape(design, h if h is not None else _guess_h_min(design))
    else:
        P0 = np.array(x0, dtype=float)
        if P0.shape != (design.n_joints, 3) or not np.all(np.isfinite(P0)):
            raise ValueError(
                f"x0 must be a finite array of shape ({design.n_joints}, 3), got {P0.shape}"
            )
        if h is not None and abs(P0[-1, 2] - h) > 0:
            P0 = P0.copy()
            P0[:, 2] *= h / P0[-1, 2]
    with single_thread_blas():
        if method == "newton":
            x, status, nit, info = _newton(prob, prob.pack(P0), opts)
            if not info:
                info = _diagnose(prob, prob.joints(x))
        else:
            P, res, nfev = _slsqp(design, p, h, P0, opts)
            prob.nfev = nfev
            info = _diagnose(prob, P)
            status = 0 if res.success else 5
            nit = int(res.nit)
        return _build_result(prob, info, status, nit, method, opts)


def _guess_h_min(design: MuscleDesign) -> float:
    """A start height for the maximum-contraction solve (the straight-fiber trend of the notes)."""
    x = design.h_max_mm / design.r_mm
    eps = 0.54 * x / (x + 3.0)
    return design.h_max_mm * (1.0 - eps)


def solve_or_raise(*args, **kw) -> SolveResult:
    """Like :func:`solve`, but raises :class:`ConvergenceError` unless ``success``."""
    res = solve(*args, **kw)
    if not res.success:
        raise ConvergenceError(
            f"solve did not converge: {res.message} (status {res.status}, nit {res.nit}, "
            f"stationarity {res.stationarity:.2e}, constraint residual "
            f"{res.constraint_residual:.2e}, eps {res.eps:.5f})",
            res,
        )
    return res
