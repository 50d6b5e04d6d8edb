"""The actuator layer: resampled curves against the table, valves, bank plumbing, statics."""

import math

import mujoco
import numpy as np
import pytest
from scipy.optimize import brentq

from hpam_robot.actuation.bank import CurveResolution, MuscleBank, MuscleCurves
from hpam_robot.robots.rigs import MuscleRig, muscle_rig_spec


def test_curves_match_the_table(table, curves):
    p = np.linspace(2.0, 50.0, 13)
    fr = np.linspace(0.08, 0.95, 17)
    P, FR = np.meshgrid(p, fr, indexing="ij")
    E = FR * table.eps_max(P)
    F_t, _, r_t = table.lookup(E, P)
    out = curves.evaluate(E, P)
    F_c = -out[..., curves.field("tendon_force_n")]
    r_c = out[..., curves.field("r_max_m")]
    np.testing.assert_allclose(F_c, F_t, rtol=2e-3, atol=0.02)
    np.testing.assert_allclose(r_c, r_t * 1e-3, rtol=1e-4)


def test_curves_conventions(table, curves):
    # muscles only pull: F = 0 at and beyond eps_max, F = 0 at p = 0
    for p in (10.0, 50.0):
        em = float(table.eps_max(p))
        assert curves.force_n(em * 1.01, p) == pytest.approx(0.0, abs=1e-6)
        assert curves.force_n(0.5, p) == pytest.approx(0.0, abs=1e-6)
    assert curves.force_n(0.05, 0.0) == pytest.approx(0.0, abs=1e-9)
    # below eps_floor the force is held at F(eps_floor): bounded, no blow-up at eps <= 0
    f0 = curves.resolution.eps_floor
    Ff = float(table.lookup(f0, 50.0)[0])
    for e in (f0, 0.5 * f0, 0.0, -0.01):
        assert curves.force_n(e, 50.0) == pytest.approx(Ff, rel=1e-6)
    assert np.all(curves.force_nodes >= 0.0)


def test_curve_resolution_validation():
    with pytest.raises(ValueError, match="n_eps"):
        CurveResolution(n_eps=3)
    with pytest.raises(ValueError, match="eps_floor"):
        CurveResolution(eps_floor=0.0)
    with pytest.raises(ValueError, match="table must have a lookup"):
        MuscleCurves(object())


def _rig(design, curves, **kw):
    return MuscleRig(design, curves, **kw)


def test_bank_validation(design, curves):
    rig = _rig(design, curves, gravity=False)
    with pytest.raises(ValueError, match=r"p_kpa must be in \[0, 50"):
        rig.bank.set_command(60.0)
    with pytest.raises(ValueError, match=r"p_kpa must be in"):
        rig.bank.set_command(-1.0)
    with pytest.raises(ValueError, match="shape"):
        rig.bank.set_command([1.0, 2.0])
    with pytest.raises(ValueError, match="valve_tau_s"):
        MuscleBank(rig.model, rig.data, curves, ["muscle"], ["muscle"], valve_tau_s=-1.0)
    with pytest.raises(ValueError, match="tendons"):
        MuscleBank(rig.model, rig.data, curves, ["nope"], ["muscle"])
    m = muscle_rig_spec(design).compile()
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4
    with pytest.raises(ValueError, match="integrator"):
        MuscleBank(m, mujoco.MjData(m), curves, ["muscle"], ["muscle"])


def test_valve_is_first_order(design, curves):
    tau = 0.02
    rig = _rig(design, curves, valve_tau_s=tau, hold_eps=0.1, gravity=False)
    dt = rig.model.opt.timestep
    rig.bank.set_command(40.0)
    n = round(tau / dt)
    rig.bank.step(n)
    assert rig.bank.pressure_kpa[0] == pytest.approx(40.0 * (1 - math.exp(-n * dt / tau)),
                                                     rel=1e-9)
    rig.bank.step(10 * n)
    assert rig.bank.pressure_kpa[0] == pytest.approx(40.0, rel=1e-4)


@pytest.mark.parametrize("eps,p", [(0.05, 50.0), (0.12, 30.0), (0.18, 50.0), (0.03, 10.0)])
def test_statics_held_muscle_force_equals_table(design, table, curves, eps, p):
    """A muscle held at fixed eps: the steady force holding its lid equals the table's F."""
    rig = _rig(design, curves, hold_eps=eps, gravity=False)
    rig.bank.set_command(p)
    rig.bank.step(3000)  # 0.3 s: valve (tau 0.02 s) settled
    eps_sim = float(rig.bank.eps[0])
    assert eps_sim == pytest.approx(eps, abs=1e-3)  # the hold is a (stiff) soft constraint
    F_table = float(table.lookup(eps_sim, p)[0])
    # the muscle pulls the lid toward the fixed end: the holding force points toward extension
    assert rig.holding_force_n() == pytest.approx(F_table, rel=0.01)
    assert rig.bank.force_n[0] == pytest.approx(F_table, rel=0.01)
    # and it is steady
    f1 = rig.holding_force_n()
    rig.bank.step(500)
    assert rig.holding_force_n() == pytest.approx(f1, rel=1e-4)


@pytest.mark.parametrize("p,load_kg", [(20.0, 5.0), (50.0, 8.0), (50.0, 2.0)])
def test_statics_hanging_mass(design, table, curves, p, load_kg):
    """A vertical muscle with a hanging mass settles where the table's F equals the weight."""
    lid = 0.01
    rig = _rig(design, curves, vertical=True, load_kg=load_kg, lid_mass_kg=lid,
               damping_ns_per_m=800.0)
    rig.bank.set_command(p)
    rig.bank.step(6000)
    weight = (load_kg + lid) * 9.81
    em = float(table.eps_max(p))
    eps_star = brentq(lambda e: float(table.lookup(e, p)[0]) - weight, 0.005, em * 0.999)
    assert rig.bank.eps[0] == pytest.approx(eps_star, rel=0.01)
    assert abs(rig.data.qvel[0]) < 1e-5


def test_unpressurised_hanging_mass_stays_within_the_fibre_limit(design, curves):
    """Fibers are inextensible: the tendon limit keeps the muscle within 0.5 % of h_max."""
    rig = _rig(design, curves, vertical=True, load_kg=20.0, damping_ns_per_m=50.0)
    rig.bank.step(3000)
    h = design.h_max_mm * 1e-3
    assert rig.data.ten_length[0] <= h * 1.005
    assert rig.data.ten_length[0] >= h * 0.999  # and it is at the limit (no pressure)


def test_curve_refinement_converges_at_second_order(table):
    """Bilinear resampling: doubling n_eps and n_p together divides the RMS force error against
    the table by ~4 (>= 3 asserted); at the default grid (512 x 50) the largest error is < 1e-4
    of F_max."""
    rng = np.random.default_rng(0)
    p = rng.uniform(5.0, 50.0, 2000)
    E = np.maximum(rng.uniform(0.02, 0.9, 2000) * table.eps_max(p), 0.02)
    F = np.asarray(table.lookup(E, p)[0])
    rms, worst = [], 0.0
    for ne, npp in ((128, 12), (256, 25), (512, 50)):
        d = MuscleCurves(table, resolution=CurveResolution(ne, npp)).force_n(E, p) - F
        rms.append(np.sqrt(np.mean(d ** 2) / np.mean(F ** 2)))
        worst = np.max(np.abs(d)) / F.max()
    assert rms[0] / rms[1] >= 3.0 and rms[1] / rms[2] >= 3.0
    assert worst < 1e-4


def test_evaluate_field_is_the_column_of_evaluate(table):
    """MuscleCurves.evaluate_field: one curve with its column's cells only, the same values as
    evaluate's column (inside, outside and on the grid, broadcast and elementwise)."""
    cv = MuscleCurves(table, resolution=CurveResolution(64, 8))
    assert len(cv.names) >= 2
    rng = np.random.default_rng(0)
    e, p = rng.uniform(-0.1, 1.1, 300), rng.uniform(-5.0, 80.0, 300)
    for name in cv.names:
        j = cv.field(name)
        np.testing.assert_array_equal(cv.evaluate_field(e, p, name), cv.evaluate(e, p)[:, j])
        np.testing.assert_array_equal(cv.evaluate_field(0.2, p, name),
                                      cv.evaluate(0.2, p)[:, j])
