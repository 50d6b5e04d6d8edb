"""Elastic fibers and a confining pipe (solver options fiber_compliance, pipe_radius_mm):
the stiff limit, the envelope theorem, force balances, and the wall force against p x area."""

import itertools
import math
import warnings

import numpy as np
import pytest
from scipy.integrate import quad

from hpam_core import ModelSpec, preset, solve
from hpam_core.model.design import MuscleDesign
from hpam_core.model.fiber import LinearElastic
from hpam_core.solver.extended import (
    FIBER_STRENGTH_MPA,
    fiber_area_mm2,
    fiber_tensions,
    link_compliance,
)

COMPLIANT = {"fiber_compliance": True}


def _quiet_solve(*args, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return solve(*args, **kw)


def test_defaults_leave_the_inextensible_solve_unchanged():
    d = preset("table1-a60")
    a = solve(d, 50, eps=0.1)
    b = solve(d, 50, eps=0.1, options={"fiber_compliance": False, "pipe_radius_mm": None})
    assert a.force_n == b.force_n
    assert np.array_equal(a.joints, b.joints)
    assert not a.fiber_compliance and a.pipe_radius_mm is None and a.wall_force_n is None


def test_compliant_force_converges_to_the_inextensible_one_as_e_grows():
    # bending off: E then only sets the axial compliance (E I would grow with it otherwise)
    d = preset("table1-a60").with_(fiber_bending=False)
    ref = solve(d, 50, eps=0.1).force_n
    errs = []
    for k in (1.0, 10.0, 100.0, 1000.0):
        r = _quiet_solve(d.with_(fiber_modulus_mpa=60e3 * k), 50, eps=0.1, options=COMPLIANT)
        assert r.success, r.message
        errs.append(abs(r.force_n - ref) / ref)
    # the compliance D ~ 1/E: the error falls about tenfold per decade of E
    for e0, e1 in itertools.pairwise(errs):
        assert 5.0 < e0 / e1 < 20.0
    assert errs[-1] < 1e-3


def test_compliant_force_is_the_envelope_derivative():
    d = preset("table1-a60")
    h, dh = 45.0, 1e-4
    rp, rc, rm = (_quiet_solve(d, 50, h_mm=x, options=COMPLIANT) for x in (h + dh, h, h - dh))
    fd = -(rp.f - rm.f) / (2 * dh)
    assert abs(fd - rc.force_n) < 1e-5 * abs(rc.force_n)


def test_force_at_rest_is_finite_with_elastic_fibers_and_warns_above_the_strength():
    d = preset("table1-a60")
    with pytest.warns(UserWarning, match="exceeds the NiTi strength"):
        r = solve(ModelSpec(d, LinearElastic()), 50, eps=0.0)
    assert r.success, r.message
    assert r.eps == 0.0 and 100.0 < r.force_n < 1000.0
    assert r.fiber_stress_mpa > FIBER_STRENGTH_MPA
    # the link law: c = D lam, i.e. the stretch energy is sum lam_k^2 D / 2
    D = link_compliance(d)
    lam = r.multipliers[: d.n_joints - 1]
    assert r.stretch_energy == pytest.approx(0.5 * D * np.sum(lam**2), rel=1e-8)
    with pytest.raises(ValueError, match="eps"):
        solve(d, 50, eps=0.0)  # inextensible: the relaxed state stays singular


def test_fiber_tension_balances_the_lid_and_the_equator():
    # alpha = 0, no rubber, no bending: the meridian's axial balance at the equator,
    # N_f T = F + p pi R_eq^2 (continuum; the discrete one converges)
    d = MuscleDesign(r_mm=10, h_max_mm=40, alpha_deg=0, t_mm=0, n_joints=81,
                     fiber_bending=False)
    p = 50.0
    r = _quiet_solve(d, p, eps=0.1, options=COMPLIANT)
    assert r.success, r.message
    T = fiber_tensions(d, r.joints, r.multipliers[: d.n_joints - 1])
    rad = np.hypot(r.joints[:, 0], r.joints[:, 1])
    k = int(np.argmax(rad[:-1] + rad[1:]))
    dz = np.diff(r.joints[:, 2])[k] / np.linalg.norm(np.diff(r.joints, axis=0)[k])
    r_eq = 0.5 * (rad[k] + rad[k + 1])
    axial = d.n_fibers * T[k] * dz
    assert axial == pytest.approx(r.force_n + p / 1000 * math.pi * r_eq**2, rel=2e-3)
    # and the stress readout is the largest tension over the area
    assert r.fiber_stress_mpa == pytest.approx(np.max(T) / fiber_area_mm2(d))


def _exact_contact_length(d: MuscleDesign, R: float) -> float:
    """Straight-fiber limit in a pipe, free height: two free arcs of equator radius R (tangent
    to the wall, dz/ds = r^2 / R^2) and a cylinder; the fiber length fixes the cylinder."""
    la = R * quad(lambda u: 1 / math.sqrt(1 - u**4), d.r_mm / R, 1)[0]
    return d.fiber_length_mm - 2 * la


@pytest.mark.parametrize("n", [30, 60])
def test_wall_force_is_pressure_times_contact_area(n):
    d = MuscleDesign(r_mm=10, h_max_mm=40, alpha_deg=0, t_mm=0, n_joints=n,
                     fiber_bending=False)
    R, p = 12.0, 50.0
    r = solve(ModelSpec(d, pipe_radius_mm=R), p)
    assert r.success, r.message
    area = 2 * math.pi * R * _exact_contact_length(d, R)
    assert r.wall_force_n == pytest.approx(p / 1000 * area, rel=2e-3)
    assert np.max(np.hypot(r.joints[:, 0], r.joints[:, 1])) <= R * (1 + 1e-9)
    assert np.all(r.wall_multipliers >= 0.0)
    assert r.wall_force_n == pytest.approx(np.sum(r.wall_multipliers))


def test_narrow_pipe_shrinks_the_stroke_and_a_wide_one_changes_nothing():
    d = preset("table1-a60")
    free = solve(d, 50)
    wide = solve(ModelSpec(d, pipe_radius_mm=free.r_max_mm + 1.0), 50)
    assert wide.eps == pytest.approx(free.eps, abs=1e-9) and wide.wall_force_n == 0.0
    narrow = solve(ModelSpec(d, pipe_radius_mm=d.r_mm + 2.0), 50)
    assert narrow.success, narrow.message
    assert narrow.eps < free.eps and narrow.wall_force_n > 0.0
    assert narrow.r_max_mm <= d.r_mm + 2.0 + 1e-9


def test_fixed_height_in_a_pipe_satisfies_the_envelope_theorem():
    d = preset("table1-a60")
    spec = ModelSpec(d, pipe_radius_mm=27.0)
    h, dh = 44.0, 1e-4
    rp, rc, rm = (solve(spec, 50, h_mm=x) for x in (h + dh, h, h - dh))
    assert rc.success and rc.wall_force_n > 0
    fd = -(rp.f - rm.f) / (2 * dh)
    assert abs(fd - rc.force_n) < 1e-5 * abs(rc.force_n)


def test_bad_extension_options_name_the_field():
    d = preset("table1-a60")
    with pytest.raises(ValueError, match="pipe_radius_mm"):
        solve(d, 50, options={"pipe_radius_mm": 20.0})
    with pytest.raises(ValueError, match="pipe_radius_mm"):
        solve(d, 50, options={"pipe_radius_mm": -1.0})
    with pytest.raises(ValueError, match="fiber_compliance"):
        solve(d, 50, options={"fiber_compliance": "yes"})
    with pytest.raises(ValueError, match="n_fibers"):
        solve(d.with_(n_fibers=0), 50, eps=0.1, options=COMPLIANT)


def test_a_table_built_in_a_pipe_holds_the_wall_force_and_its_radius(tmp_path):
    from concurrent.futures import ThreadPoolExecutor

    from hpam_core.table import ForceTable

    d = preset("table1-a60")
    R = 27.0
    with ThreadPoolExecutor(1) as ex:
        t = ForceTable.build(d, n_p=4, n_eps=6, executor=ex, options={"pipe_radius_mm": R})
    assert t.pipe_radius_mm == R and not t.fiber_compliance
    p = float(t.p_nodes_kpa[-1])
    direct = solve(ModelSpec(d, pipe_radius_mm=R), p)
    assert t.eps_max(p) == pytest.approx(direct.eps, rel=1e-9)
    # at a node the table returns the solved wall force
    eps = float(t.u_nodes[2] ** 2 * t.eps_max(p))
    node = solve(ModelSpec(d, pipe_radius_mm=R), p, eps=eps)
    assert float(t.wall_force_n(eps, p)) == pytest.approx(node.wall_force_n, rel=1e-6)
    assert float(t.wall_force_n(0.5 * eps, 0.0)) == 0.0
    back = ForceTable.load(t.save(tmp_path / "pipe.npz"))
    assert np.array_equal(back.wall_force_nodes, t.wall_force_nodes)
    assert back.pipe_radius_mm == R
    with ThreadPoolExecutor(1) as ex:
        free = ForceTable.build(d, n_p=3, n_eps=4, executor=ex)
    assert free.pipe_radius_mm is None and free.wall_force_nodes is None
    with pytest.raises(ValueError, match="without a pipe"):
        free.wall_force_n(0.1, 50)


def test_sensitivities_refuse_the_confined_model():
    from hpam_core import sensitivities

    d = preset("table1-a60")
    r = solve(ModelSpec(d, pipe_radius_mm=d.r_mm + 2.0), 50)
    with pytest.raises(ValueError, match="unconfined"):
        sensitivities(r)


# ---- the banded extended iteration (issue 24: the dense one took > 120 s CPU per sweep at
# N ~ 250) against the dense reference ---------------------------------------------------------
@pytest.mark.parametrize("law,pipe,eps", [
    ("linear", None, None), ("linear", None, 0.0), ("superelastic", None, 0.1),
    ("linear", 30.0, None), ("superelastic", 30.0, 0.1), ("inextensible", 30.0, 0.1)])
def test_banded_extended_solve_equals_the_dense_reference(law, pipe, eps):
    from hpam_core import ModelSpec
    from hpam_core.model.fiber import fiber_law_from_dict

    spec = ModelSpec(preset("table1-a60").with_(n_joints=30), fiber_law_from_dict({"law": law}),
                     pipe_radius_mm=pipe)
    a = _quiet_solve(spec, 50, eps=eps, options={"eig": True})
    b = _quiet_solve(spec, 50, eps=eps, options={"eig": True, "linalg": "dense"})
    assert a.success and b.success
    if pipe is None:
        assert a.nit == b.nit  # the same path (in a pipe the continuation's may differ)
    assert np.max(np.abs(a.joints - b.joints)) < 1e-9 * spec.design.r_mm
    assert a.force_n == pytest.approx(b.force_n, rel=1e-9, abs=1e-9)
    assert a.fiber_stress_mpa == pytest.approx(b.fiber_stress_mpa, rel=1e-9)
    assert a.tangent_max_eig == pytest.approx(b.tangent_max_eig, rel=1e-6)
    if pipe is not None:
        assert a.wall_joints == b.wall_joints and a.wall_joints
        assert a.wall_force_n == pytest.approx(b.wall_force_n, rel=1e-9)


def test_the_extended_iteration_is_banded():
    # O(N) storage and work: the Hessian it certifies is a band, the hard rows sparse
    from hpam_core.solver.banded import SparseRows, SymBand
    from hpam_core.solver.extended import Extensions, solve_extended
    from hpam_core.solver.problem import ChainProblem

    d = preset("table1-a60").with_(n_joints=120)
    free = solve(d, 50.0)
    prob = ChainProblem(d, 50.0, None)
    pt, status, *_ = solve_extended(prob, free.joints, Extensions(link_compliance(d), 30.0),
                                    1e-9, 1e-9)
    assert status == 0 and pt.certified
    assert isinstance(pt.W, SymBand) and pt.W.ab.shape[0] < 12
    assert isinstance(pt.J, SparseRows)
