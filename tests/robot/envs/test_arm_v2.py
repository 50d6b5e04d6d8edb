"""hpam/Arm-v2 (the faithful arm) and its parts: registration and the Gymnasium checks, the
modelled backbone and masses, the neighbour-contact stop, air as an output, fiber stress."""

from __future__ import annotations

import math
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import hpam_robot  # noqa: F401  (registers the envs)
from hpam_core import preset
from hpam_core.model.fiber import FIBER_STRENGTH_MPA
from hpam_core.table import get_table
from hpam_robot.analysis.air import normal_litres
from hpam_robot.envs.arm_v2 import ArmEnv
from hpam_robot.robots.arm import ARM_V2_CHANGES, Arm, ArmConfig
from hpam_robot.robots.arm_parts import (
    ARM_V2_LINE,
    CENTRAL_SPRING,
    MUSIC_WIRE,
    ONYX,
    HelicalSpring,
    Material,
    contact_radius_m,
    muscle_mass_kg,
    plate_mass_kg,
    v2_gas,
)

V2 = ArmConfig().with_(**ARM_V2_CHANGES)
SMALL = {"n_segments": 1, "frame_skip": 50, "target_settle_s": 0.05}


def test_registered_and_check_env_passes_without_warnings():
    assert "hpam/Arm-v2" in gym.registry
    env = gym.make("hpam/Arm-v2")
    u = env.unwrapped
    assert isinstance(u, ArmEnv) and u.gas == v2_gas() and u.pneumatics == "gas"
    assert u.config == V2 and V2.gas == v2_gas()  # the config owns the gas model
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(u, skip_render_check=True)
    env.close()


def test_random_actions_stay_in_the_observation_space():
    # the gas model's chambers go below the atmosphere (suction) when a venting muscle is
    # stretched: v0's [0, p_max] bound was left on the first step of this run
    env = gym.make("hpam/Arm-v2", n_segments=2)
    env.action_space.seed(1)
    obs, _ = env.reset(seed=1)
    seen_negative = False
    for _ in range(60):
        obs, _r, term, _trunc, _info = env.step(env.action_space.sample())
        assert env.observation_space.contains(obs)
        m = env.unwrapped.n_muscles
        seen_negative |= bool(np.min(obs[2 * m:3 * m]) < 0.0)
        assert not term
    assert seen_negative
    env.close()


def test_explicit_config_is_never_overridden():
    v1 = ArmConfig()
    env = ArmEnv(arm_config=v1, **SMALL)
    assert env.config == v1.with_(n_segments=1)  # the explicit config, gas (None) included
    assert env.config.backbone is None and env.config.plate_mass_kg == v1.plate_mass_kg
    assert env.gas is None and env.pneumatics == "lag"  # the config owns the pneumatics
    assert env.valve_tau_s == v1.valve_tau_s
    g = ArmEnv(arm_config=v1, pneumatics="gas", **SMALL)  # an explicit argument overrides it
    assert g.gas == v2_gas() and g.config.backbone is None
    mine = v2_gas().with_(sonic_conductance_dm3_s_bar=0.3)
    assert ArmEnv(arm_config=V2.with_(gas=mine), **SMALL).gas == mine
    lag = ArmEnv(pneumatics="lag", valve_tau_s=0.03, **SMALL)
    assert lag.gas is None and lag.bank.valve_tau_s == 0.03
    with pytest.raises(ValueError, match="pneumatics"):
        ArmEnv(pneumatics="ideal", **SMALL)
    with pytest.raises(ValueError, match="valve_tau_s"):
        ArmEnv(pneumatics="lag", gas=v2_gas(), **SMALL)
    assert ArmEnv(pneumatics="lag", arm_config=V2, **SMALL).gas is None
    with pytest.raises(ValueError, match="air_cost_weight"):
        ArmEnv(air_cost_weight=-1.0, **SMALL)


# ---- parts -------------------------------------------------------------------------------------
def test_spring_rates_from_the_handbook_formulas():
    s = CENTRAL_SPRING
    G, E = MUSIC_WIRE.shear_modulus_pa, MUSIC_WIRE.youngs_modulus_pa
    d, D, n = 1.2e-3, 8.0e-3, 7.5
    assert s.axial_stiffness_n_per_m == pytest.approx(G * d**4 / (8 * D**3 * n), rel=1e-12)
    # Wahl: one coil = a ring under a moment, half bending (E I), half torsion (G J, J = 2 I)
    ring = math.pi * (D / 2) * (1 / (E * math.pi * d**4 / 64) + 1 / (G * math.pi * d**4 / 32))
    assert s.bending_stiffness_nm_per_rad == pytest.approx(1.0 / (n * ring), rel=1e-12)
    # sized so three Table 1 muscles at 50 kPa just reach the contact stroke (class docstring)
    t = get_table(preset("table1-a60"))
    eps_c = V2.contact_eps
    rate = 3 * float(t.force_n(eps_c, 50.0)) / (eps_c * V2.h_max_m)
    assert 0.9 < s.axial_stiffness_n_per_m / rate < 1.1
    assert s.buckling_deflection_m(V2.h_max_m) > eps_c * V2.h_max_m  # does not buckle


def test_the_model_carries_the_parts():
    arm = Arm(V2)
    m = arm.model
    seg = [m.joint(f"seg{k}_{j}") for k in range(V2.n_segments) for j in ("z", "rx", "ry")]
    assert seg[0].stiffness[0] == V2.backbone.axial_stiffness_n_per_m  # no assumed spring left
    assert seg[1].stiffness[0] == pytest.approx(
        V2.hinge_stiffness_nm_per_rad + CENTRAL_SPRING.bending_stiffness_nm_per_rad, rel=1e-12)
    masses = m.body_mass[arm.plate_body_ids]
    np.testing.assert_allclose(masses, V2.plate_masses_kg, rtol=1e-12)
    # mass conservation: n + 1 discs and n segments' parts
    disc = plate_mass_kg(ONYX, V2.plate_radius_m, V2.plate_thickness_m)
    parts = 3 * muscle_mass_kg(preset("table1-a60")) + CENTRAL_SPRING.mass_kg
    assert sum(V2.plate_masses_kg) == pytest.approx((V2.n_segments + 1) * disc
                                                    + V2.n_segments * parts, rel=1e-12)
    assert disc == pytest.approx(1200 * math.pi * 0.065**2 * 0.005, rel=1e-12)  # 79.6 g


@pytest.mark.parametrize("make, match", [
    (lambda: HelicalSpring(wire_diameter_m=0.0), "wire_diameter_m"),
    (lambda: HelicalSpring(wire_diameter_m=-1e-3), "wire_diameter_m"),
    (lambda: HelicalSpring(active_coils=0.5), "active_coils"),
    (lambda: HelicalSpring(mean_diameter_m=2e-3), "spring index"),
    (lambda: Material("x", density_kg_m3=0.0), "density_kg_m3"),
    (lambda: Material("x", density_kg_m3=-5.0), "density_kg_m3"),
    (lambda: Material("x", youngs_modulus_pa=0.0), "youngs_modulus_pa"),
    (lambda: Material("x", shear_modulus_pa=-1.0), "shear_modulus_pa"),
    (lambda: V2.with_(plate_thickness_m=0.0), "plate_thickness_m"),
    (lambda: V2.with_(plate_radius_m=-0.1), "plate_radius_m"),
    (lambda: V2.with_(plate_mass_kg=0.04), "exactly one of plate_mass_kg"),
    (lambda: ArmConfig(plate_mass_kg=0.0), "plate_mass_kg"),
    (lambda: ArmConfig(plate_mass_kg=-0.1), "plate_mass_kg"),
    (lambda: V2.with_(backbone=HelicalSpring(mean_diameter_m=12e-3)), "free centre"),
    (lambda: V2.with_(backbone=HelicalSpring(active_coils=60.0)), "solid length"),
    (lambda: V2.with_(neighbour_contact="soft"), "neighbour_contact"),
    (lambda: V2.with_(muscle_offset_m=0.027), "lids overlap"),
])
def test_bad_parts_raise_value_error_naming_the_field(make, match):
    with pytest.raises(ValueError, match=match) as e:
        make()
    assert "[" in str(e.value) or "(" in str(e.value)  # the allowed range or the rule


# ---- the neighbour contact -------------------------------------------------------------------
def test_contact_eps_is_where_the_bulges_touch():
    t = get_table(preset("table1-a60"))
    eps_c = V2.contact_eps
    r = float(t.lookup(eps_c, t.p_kpa_max)[2]) * 1e-3
    assert r == pytest.approx(contact_radius_m(V2.muscle_offset_m), rel=1e-9)
    assert 0.0 < eps_c < float(t.eps_max(t.p_kpa_max))  # the bulges meet within the stroke
    assert math.isinf(V2.with_(muscle_offset_m=0.045).contact_eps)  # 45 mm: they never meet


def test_pair_contact_is_sufficient_on_the_table():
    """Where the pair limit eps_i + eps_j = 2 contact_eps binds, the bulges at most touch
    (r concave there): every split of the sum, every pressure pair, on the shipped table."""
    t = get_table(preset("table1-a60"))
    ec, rc = V2.contact_eps, contact_radius_m(V2.muscle_offset_m) * 1e3
    worst = np.inf
    for p1 in (2.0, 5.0, 20.0, 50.0):
        for p2 in (2.0, 5.0, 20.0, 50.0):
            e1 = np.linspace(0.0, 2 * ec, 401)
            e2 = 2 * ec - e1
            ok = (e1 <= float(t.eps_max(p1))) & (e2 <= float(t.eps_max(p2)))
            if not ok.any():  # low pressures cannot reach the limit at all
                continue
            r = t.lookup(e1[ok], p1)[2] + t.lookup(e2[ok], p2)[2]
            worst = min(worst, float(np.min(2 * rc - r)))
    assert 0.0 <= worst < 1e-3  # touching (within 1 um) at the tightest split, never overlapping


@pytest.mark.parametrize("contact", ["pairs", "stop"])
def test_contact_holds_where_the_free_model_overlaps(contact):
    # two neighbours of each segment at 50 kPa, the third vented: the segment bends between them
    # and both contract past the equal-pressure state, into each other
    cfg = V2.with_(neighbour_contact=contact)
    p = np.tile([50.0, 50.0, 0.0], V2.n_segments)
    free = Arm(V2.with_(neighbour_contact="off"))
    free.reset()
    free.settle(p, 0.6)
    assert free.bank.eps.max() > V2.contact_eps + 0.005  # unchecked: past the contact
    assert free.neighbour_gap_m().min() < -1e-4  # the bulges overlap
    arm = Arm(cfg)
    arm.reset()
    arm.settle(p, 0.6)
    # the limit (a soft constraint) holds: at Arm-v2's constraint time constant, 2e-3 s (issue
    # 22), it yields 2e-4 of eps (10 um of stroke) under 50 kPa
    e = arm.bank.eps.reshape(-1, 3)
    assert e[:, :2].max() <= V2.contact_eps + 3e-4
    assert arm.at_contact_stop().sum() == 2 * V2.n_segments
    assert arm.neighbour_gap_m().min() > -2e-5  # at most touching (12 um at 2e-3 s)
    assert arm.data.nefc > free.data.nefc  # the limits' constraint rows carry the excess pull
    # a muscle beside vented neighbours: 'stop' holds it at contact_eps all the same (the
    # stricter condition); 'pairs' lets it contract on, its bulge far from the vented ones
    one = Arm(cfg)
    one.reset()
    one.settle(np.tile([50.0, 0.0, 0.0], V2.n_segments), 0.6)
    assert one.neighbour_gap_m().min() > 5e-3
    if contact == "stop":
        assert one.at_contact_stop().sum() == V2.n_segments
        assert one.bank.eps.max() <= V2.contact_eps + 5e-4  # the soft stop yields 4e-4 here
    else:
        assert not one.at_contact_stop().any()
        assert one.bank.eps.max() > V2.contact_eps + 0.005


# ---- air and fibers ----------------------------------------------------------------------------
def test_air_drawn_matches_the_chamber_gas_from_the_table_volumes():
    env = ArmEnv(n_segments=1, air_cost_weight=2.0, target_sampling="fixed",
                 target_m=(0.0, 0.0, -0.06))
    env.reset(seed=0)
    arm = env.robot
    t = arm.bank.curves.table
    g = env.gas

    def gas_kg():  # P V / (R T) from the table's own volume, not the bilinear grid's
        fl = arm.bank.curves.resolution.eps_floor
        e = arm.bank.eps
        p = np.minimum(np.maximum(arm.bank.pressure_kpa, 1.0), t.p_kpa_max)  # slack floor 1 kPa
        # below eps_floor the gas model continues V linearly (actuation.chamber)
        dv = (t.volume_mm3(fl + 1e-4, p) - t.volume_mm3(fl - 1e-4, p)) / 2e-4
        v_mm3 = np.where(e >= fl, t.volume_mm3(np.maximum(e, fl), p),
                         t.volume_mm3(fl, p) + dv * (e - fl))
        v = v_mm3 * 1e-9 + ARM_V2_LINE.tube_volume_cm3 * 1e-6
        return (arm.bank.pressure_kpa + g.atmosphere_kpa) * 1e3 * v / g.rt_j_kg

    m0 = gas_kg()
    total, rewards = 0.0, 0.0
    for _ in range(40):  # 0.8 s of a full command: fill only
        _, _r, _, _, info = env.step(np.ones(3, dtype=np.float32))
        total += info["air_nl"]
        rewards += info["reward_air"]
        assert info["air_mass_flow_kg_s"].shape == (3,)
    assert info["air_nl_episode"] == pytest.approx(total, rel=1e-12)
    assert rewards == pytest.approx(-2.0 * total, rel=1e-12)
    want = float(normal_litres(np.sum(gas_kg() - m0)))
    assert total == pytest.approx(want, rel=5e-3)  # the grid's bilinear volumes: 0.2 % off
    # 3 muscles from ~98 cm^3 at the atmosphere to 126 cm^3 at 50 kPa, plus 4.9 cm^3 of tube
    # each: 3 x 0.099 NL
    assert 0.25 < total < 0.35
    assert np.all(arm.bank.pressure_kpa > 49.0)


def test_fiber_stress_reported_and_over_strength_warned_once_per_episode():
    # an ideal valve puts 50 kPa into a muscle at rest: the fibers near rest exceed the NiTi
    # strength (the lid's force balance gives 3.2 GPa at eps 0.01)
    # (read at the end of each step: one physics step per env step here)
    # (an ideal valve needs dt <= 4.2e-4 s: the guard refuses Arm-v2's 5e-4 s)
    env = ArmEnv(pneumatics="lag", valve_tau_s=0.0, n_segments=1, frame_skip=1,
                 target_settle_s=0.05, timestep_s=1e-4)
    for episode in range(2):
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            _, info = env.reset(seed=episode)
            assert info["fiber_stress_mpa"].shape == (3,) and not info["fiber_over_strength"]
            flags = []
            for _ in range(5):
                _, _, _, _, info = env.step(np.ones(3, dtype=np.float32))
                flags.append(info["fiber_over_strength"])
                assert np.all(info["fiber_stress_mpa"] > 0.0)
        over = [x for x in w if "exceeds the fibers' strength" in str(x.message)]
        assert flags[0] and len(over) == 1  # flagged at once, warned once
        stress = info["fiber_stress_mpa"]
        assert np.all(np.isfinite(stress))
    # vented: no stress at all
    env.reset(seed=3)
    _, _, _, _, info = env.step(-np.ones(3, dtype=np.float32))
    assert np.max(info["fiber_stress_mpa"]) < FIBER_STRENGTH_MPA


def test_v2_valve_and_tube_are_named_and_sourced():
    from hpam_robot.actuation.valves import VALVES

    v = VALVES[ARM_V2_LINE.valve]
    assert "CKD" in v.description and "SM-P00077" in v.source
    g = v2_gas()
    assert g == ARM_V2_LINE.gas_config() and V2.gas == g
    assert (g.sonic_conductance_dm3_s_bar, g.critical_ratio) == (0.99, 0.20)
    assert g.tube_volume_cm3 == pytest.approx(math.pi * 1.25**2 * 1000 / 1000, rel=1e-12)
    assert g.supply_kpa == 50.0


def test_fiber_stress_is_the_tables_own_when_it_records_them():
    """A table with fiber stresses (the core's, issue 20) is read; its fiber law's strength is
    the threshold; without them the lid's force-balance estimate stands in."""
    base = get_table(preset("table1-a60"))

    class Recorded:  # the shipped table plus recorded stresses and a weaker fiber law
        design, p_kpa_max = base.design, base.p_kpa_max
        fiber_stress_nodes = np.zeros((2, 2))
        model = type("M", (), {"fiber": type("F", (), {"strength_mpa": 500.0})()})()

        def lookup(self, eps, p_kpa):
            return base.lookup(eps, p_kpa)

        def volume_mm3(self, eps, p_kpa):
            return base.volume_mm3(eps, p_kpa)

        def fiber_stress_mpa(self, eps, p_kpa):
            return 100.0 + 10.0 * np.asarray(p_kpa) + 0.0 * np.asarray(eps)

    arm = Arm(ArmConfig(n_segments=1, design=Recorded()))
    arm.reset(pressure_kpa=20.0)
    np.testing.assert_allclose(arm.fiber_stress_mpa(), 300.0)
    assert arm.fiber_strength_mpa == 500.0
    plain = Arm(ArmConfig(n_segments=1))
    plain.reset(pressure_kpa=20.0)
    assert plain.fiber_strength_mpa == FIBER_STRENGTH_MPA
    from hpam_robot.actuation.fibers import lid_balance_stress_mpa

    np.testing.assert_allclose(plain.fiber_stress_mpa(), lid_balance_stress_mpa(
        preset("table1-a60"), plain.bank.force_n, plain.bank.pressure_kpa), rtol=1e-12)
