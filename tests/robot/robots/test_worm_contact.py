"""The worm's cheaper contact options (issue 22): explicit pad-plane pairs, a pad contact whose
static stiffness comes from the pad rubber, the friction cone; and the calibrated guard's
elements. v0/v1 defaults are untouched (tests/robot/envs/test_v0v1_identical.py)."""

import math

import mujoco
import numpy as np
import pytest

from hpam_robot.actuation.stability import (
    CONSTRAINT_SAFETY,
    Element,
    assess,
    constraint_element,
)
from hpam_robot.control.gait import TravellingWave
from hpam_robot.robots.worm import (
    Worm,
    WormConfig,
    pad_contact_stiffness,
    pad_solimp,
    working_stiffness_n_per_m,
)

V2ISH = {"n_pads": 2, "wall_contact": "planes", "pad_modulus_pa": 2.45e6,
         "limit_timeconst_s": 2e-3}


def _crawl(worm: Worm, seconds: float = 1.0) -> float:
    """Centroid advance (m) of the hand-made wave from rest."""
    worm.reset()
    g, n = TravellingWave(), round(0.01 / worm.config.timestep_s)
    x0 = worm.centroid_x()
    for i in range(round(seconds / 0.01)):
        worm.set_pressures(g.command_kpa(i * 0.01, worm.n))
        worm.step(n)
    return worm.centroid_x() - x0


def test_planes_give_the_boxes_gait(worm_curves):
    """Pads on explicit planes meet the same wall as on the ring of boxes: one sphere-plane test
    per pad instead of the broad phase, the same contacts and advance (to round-off: the
    sphere-box and sphere-plane distances agree on a face)."""
    c = WormConfig(n_pads=2)
    a = Worm(c, curves=worm_curves)
    b = Worm(c.with_(wall_contact="planes"), curves=worm_curves)
    assert b.model.npair == 2 * c.n_muscles and a.model.npair == 0
    assert not np.any(b.model.geom_contype & b.model.geom_conaffinity.max())  # no broad phase
    da, db = _crawl(a), _crawl(b)
    assert da > 0.01
    assert abs(db - da) < 1e-6 * abs(da) + 1e-9


@pytest.mark.parametrize("changes", [{}, {"n_pads": 2, "wall_contact": "planes"},
                                     {**V2ISH, "timestep_s": 5e-4, "cone": "elliptic"}])
def test_wall_force_is_the_contacts_normal_force(worm_curves, changes):
    """Worm.wall_force_n (vectorised for pyramidal condim-3 contacts) is, bit for bit, the sum
    over each muscle's pad contacts of mj_contactForce's normal force, in contact order."""
    w = Worm(WormConfig(**changes), curves=worm_curves, stability="off")
    w.reset()
    g, n = TravellingWave(), round(0.01 / w.config.timestep_s)
    pad = w._pad_geom_muscle
    f, seen = np.zeros(6), 0
    for i in range(40):
        w.set_pressures(g.command_kpa(i * 0.01, w.n))
        w.step(n)
        want = np.zeros(w.n)
        for c in range(w.data.ncon):
            con = w.data.contact[c]
            k = max(pad[con.geom1], pad[con.geom2])
            if k >= 0:
                mujoco.mj_contactForce(w.model, w.data, c, f)
                want[k] += f[0]
        np.testing.assert_array_equal(w.wall_force_n(), want)
        seen += int(np.count_nonzero(want))
    assert seen > 0  # the pads pressed the wall


@pytest.mark.parametrize("cone,tol", [("elliptic", 1e-3), ("pyramidal", 0.05)])
def test_pad_contact_has_the_rubber_stiffness(worm_curves, cone, tol):
    """A pad pressed on the wall sinks by N / k_n, k_n = E pi rho^2 / t: the static normal
    stiffness MuJoCo realises with the impedance of pad_solimp (exact for the elliptic cone's
    one row; the pyramid's facet diagonal is ~2 % off)."""
    c = WormConfig(**V2ISH, timestep_s=5e-4, cone=cone)
    w = Worm(c, curves=worm_curves, stability="off")  # a static test: accuracy not at stake
    w.reset()
    w.set_pressures(np.full(w.n, 30.0))
    w.step(4000)  # 2 s: settled
    f = np.zeros(6)
    k = []
    for i in range(w.data.ncon):
        mujoco.mj_contactForce(w.model, w.data, i, f)
        assert f[0] > 10.0  # pressed
        k.append(f[0] / -w.data.contact[i].dist)
    assert len(k) == 2 * w.n
    kn = pad_contact_stiffness(c)
    assert kn == pytest.approx(2.45e6 * math.pi * 0.004 ** 2 / 1e-3)
    assert np.max(np.abs(np.array(k) / kn - 1.0)) < tol


def test_pad_contact_too_soft_for_its_time_constant_is_refused():
    c = WormConfig(**{**V2ISH, "pad_modulus_pa": 1e3})
    with pytest.raises(ValueError, match="pad_modulus_pa"):
        pad_solimp(c, invweight=166.0)


@pytest.mark.parametrize("changes,field", [
    ({"wall_contact": "mesh"}, "wall_contact"),
    ({"cone": "round"}, "cone"),
    ({"guard_model": "v9"}, "guard_model"),
    ({"pad_modulus_pa": 1e6}, "pad_modulus_pa"),  # needs planes
    ({"pad_modulus_pa": -1.0}, "pad_modulus_pa"),
    ({"pad_thickness_m": 0.0}, "pad_thickness_m"),
])
def test_bad_contact_options_name_the_field(changes, field):
    with pytest.raises(ValueError, match=field):
        WormConfig(**changes)


def test_element_margins_and_the_constraint_element():
    """Each element may carry its own margin: the guard takes the smallest accepted dt over the
    elements; a soft constraint accepts dt <= tc / 2 (MuJoCo's floor, which it would otherwise
    enforce by softening the constraint)."""
    e1 = Element("a", 1e-3)  # the assessment's margin (0.2): 2e-4 s
    e2 = constraint_element("contact", 2e-3)  # 1e-3 s
    e3 = Element("b", 1e-4, safety=3.0)  # 3e-4 s
    a = assess(2.5e-4, [e1, e2, e3])
    assert a.dt_max_s == pytest.approx(2e-4) and a.limiting is e1 and not a.ok
    assert a.unstable  # beyond e3's explicit limit, though its margin accepts 3e-4 s
    assert assess(9.9e-4, [e2]).ok and not assess(1.01e-3, [e2]).ok
    assert CONSTRAINT_SAFETY == 0.5
    with pytest.raises(ValueError, match="safety"):
        Element("c", 1e-3, safety=0.0)


def test_calibrated_guard_lists_every_element(worm_curves):
    """guard_model="calibrated": the muscle curve near eps -> 0 and at its working point, the
    springs, the pad servo, the constraints and the floor friction, each bounded; the working
    point is where F(eps, p_max) meets the return spring."""
    c = WormConfig(**V2ISH, guard_model="calibrated", timestep_s=5e-4)
    w = Worm(c, curves=worm_curves, stability="off")
    names = [e.name for e in w.stability.elements]
    assert names == ["muscle curve (rest)", "muscle curve (working point)", "pad servo",
                     "constraints", "floor friction", "return spring"]
    assert all(math.isfinite(e.limit_s) and e.limit_s > 0 for e in w.stability.elements)
    kw = working_stiffness_n_per_m(worm_curves, c)
    eps = np.linspace(1e-3, float(worm_curves.eps_max(50.0)), 400)
    F = worm_curves.force_n(eps, np.full_like(eps, 50.0))
    spring = c.spring_preload_n + c.spring_stiffness_n_per_m * eps * c.h_max_m
    i = np.nonzero(F <= spring)[0][0]
    k_fd = abs(F[i + 1] - F[i - 1]) / ((eps[i + 1] - eps[i - 1]) * c.h_max_m)
    assert kw == pytest.approx(k_fd, rel=0.1)
    # the chain's modal mass: at least m_lid / 4 (the bare lids' fastest mode), at most a lid
    m = Worm.chain_mass_kg(c)
    assert 0.25 * c.lid_mass_kg <= m < c.lid_mass_kg
    # the v0 guard is unchanged
    v0 = Worm(c.with_(guard_model="v0"), curves=worm_curves, stability="off")
    assert [e.name for e in v0.stability.elements] == ["muscle curve", "pad servo",
                                                       "return spring"]
