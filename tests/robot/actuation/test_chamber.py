"""The gas model in the banks: energy balance of a stroke, the numpy bank against the in-engine
actuator (bit for bit), the guard's view of the gas."""

import dataclasses

import numpy as np
import pytest

from hpam_core import preset
from hpam_core.infra.executors import SerialExecutor
from hpam_core.table import ForceTable
from hpam_robot.actuation.bank import MuscleCurves
from hpam_robot.actuation.chamber import ChamberModel
from hpam_robot.actuation.pneumatics import GasConfig
from hpam_robot.analysis.stress import random_pressure_run
from hpam_robot.robots.worm import Worm, WormConfig


@pytest.fixture(scope="module")
def t0_curves():
    """Curves of the Table 1 muscle without rubber and fiber bending: F = p dV/dh exactly (the
    shape does not depend on p), so a stroke's work equals the gas's p dV."""
    d = dataclasses.replace(preset("table1-a60"), t_mm=0.0, fiber_bending=False)
    table = ForceTable.build(d, n_p=4, n_eps=32, executor=SerialExecutor())
    return MuscleCurves(table)


@pytest.mark.parametrize("gas", [GasConfig(), GasConfig(polytropic_n=1.4, tube_volume_cm3=12.6),
                                 GasConfig(command="valve", sonic_conductance_dm3_s_bar=0.2)])
def test_stroke_work_equals_p_dv(t0_curves, gas):
    """A prescribed contraction 0.03 -> 0.20 in 0.1 s with the chamber's pressure integrated by
    the gas model (it sags as the volume grows and the valve refills it): the muscle's work
    sum F h d(eps) equals sum p dV of the gas, to 1e-3."""
    cv = t0_curves
    ch = ChamberModel(gas, cv)
    h = cv.h_max_m
    dt, T, e0, e1 = 1e-5, 0.1, 0.03, 0.20
    t = np.arange(round(T / dt) + 1) * dt
    eps = e0 + (e1 - e0) * 0.5 * (1 - np.cos(np.pi * t / T))
    eps_dot = (e1 - e0) * 0.5 * np.pi / T * np.sin(np.pi * t / T)
    p = np.array([40.0])
    u = np.array([1.0 if gas.command == "valve" else 50.0])
    w_mech = w_gas = 0.0
    p_min = p[0]
    for k in range(t.size - 1):
        L = np.array([h * (1 - eps[k])])
        p = p + ch.pressure_rate_kpa_s(p, u, L, np.array([-h * eps_dot[k]])) * dt
        if gas.command == "valve":
            u = np.array([1.0 if p[0] < 45.0 else 0.0])  # a bang-bang valve keeps p below p_max
        em = 0.5 * (eps[k] + eps[k + 1])
        w_mech += float(cv.force_n(em, p)[0]) * h * (eps[k + 1] - eps[k])
        dv = ch.volume_m3(eps[k + 1], p) - ch.volume_m3(eps[k], p)
        w_gas += p[0] * 1e3 * float(dv[0])
        p_min = min(p_min, p[0])
    assert p_min < 39.0  # the stroke did move the pressure
    assert w_mech > 0.5  # J
    assert w_gas == pytest.approx(w_mech, rel=1e-3)


def test_closed_chamber_compressed_by_the_stroke_follows_boyle(t0_curves):
    """Valve closed (opening 0): P (V + V_tube) stays constant over a stroke, isothermal."""
    gas = GasConfig(command="valve", tube_volume_cm3=50.0)
    ch = ChamberModel(gas, t0_curves)
    h, dt = t0_curves.h_max_m, 1e-5
    eps = np.linspace(0.05, 0.15, 5001)
    p = np.array([30.0])
    v0 = ch.volume_m3(eps[0], p)[0]
    P0 = (p[0] + gas.atmosphere_kpa) * v0
    for k in range(eps.size - 1):
        rate = -(eps[k + 1] - eps[k]) / dt * h
        p = p + ch.pressure_rate_kpa_s(p, np.zeros(1), np.array([h * (1 - eps[k])]),
                                       np.array([rate])) * dt
    v1 = ch.volume_m3(eps[-1], p)[0]
    assert p[0] < 30.0
    assert (p[0] + gas.atmosphere_kpa) * v1 == pytest.approx(P0, rel=1e-3)


@pytest.mark.parametrize("gas", [GasConfig(),
                                 GasConfig(command="valve", polytropic_n=1.4,
                                           tube_volume_cm3=12.6, critical_ratio=0.45)])
def test_engine_gas_is_the_numpy_bank_bit_for_bit(worm_curves, gas):
    cfg = WormConfig(n_muscles=4)
    eng = Worm(cfg, curves=worm_curves, gas=gas)
    ref = Worm(cfg, curves=worm_curves, gas=gas, actuation="numpy")
    assert eng.model.na == 4
    if gas.command == "valve":
        rng = np.random.default_rng(1)
        for _ in range(30):
            u = rng.uniform(-1.0, 1.0, 4)
            for w in (eng, ref):
                w.set_pressures(u)
                w.step(100)
    else:
        random_pressure_run(eng, 3000, np.random.default_rng(7))
        random_pressure_run(ref, 3000, np.random.default_rng(7))
    for f in ("qpos", "qvel", "act"):
        np.testing.assert_array_equal(getattr(eng.data, f)[: ref.model.nq if f == "qpos" else None]
                                      if f != "act" else eng.bank.pressure_kpa,
                                      getattr(ref.data, f) if f != "act" else ref.bank.pressure_kpa)
    np.testing.assert_array_equal(eng.bank.force_n, ref.bank.force_n)
    assert np.ptp(eng.bank.pressure_kpa) > 1.0 and np.any(eng.bank.force_n > 1.0)


def test_regulator_fill_settles_on_the_setpoint(worm_curves):
    w = Worm(WormConfig(n_muscles=2), curves=worm_curves, gas=GasConfig())
    w.set_pressures([50.0, 20.0])
    w.step(3000)  # 0.3 s: several fill times (~70 ms)
    np.testing.assert_allclose(w.bank.pressure_kpa, [50.0, 20.0], atol=0.05)
    # filling is not instantaneous: after 10 ms the chamber is still far from 50 kPa
    w.reset()
    w.set_pressures([50.0, 50.0])
    w.step(100)
    assert np.all(w.bank.pressure_kpa < 25.0)


def test_a_bigger_volume_fills_slower(worm_curves):
    """The gas model's point: at a held length, the fill time grows with the chamber volume
    (84 cm^3 muscle alone vs + 100 cm^3 of tube; the lag fills every volume alike)."""
    out = []
    L = np.array([worm_curves.h_max_m * (1 - 0.05)])
    for tube in (0.0, 100.0):
        ch = ChamberModel(GasConfig(tube_volume_cm3=tube), worm_curves)
        p = np.zeros(1)
        for _ in range(200):  # 20 ms
            p = p + ch.pressure_rate_kpa_s(p, np.array([50.0]), L, np.zeros(1)) * 1e-4
        out.append(float(p[0]))
    v = float(ChamberModel(GasConfig(), worm_curves).volume_m3(0.05, out[0]))
    assert out[0] > 10.0
    # early in the fill the rate is nearly the choked-like rate, so p scales as 1 / V
    assert out[1] / out[0] == pytest.approx(v / (v + 100e-6), rel=0.15)


def test_valve_openings_are_checked(worm_curves):
    w = Worm(WormConfig(n_muscles=2), curves=worm_curves, gas=GasConfig(command="valve"))
    with pytest.raises(ValueError, match=r"\[-1, 1\]"):
        w.set_pressures([1.5, 0.0])
    with pytest.raises(ValueError, match="supply_kpa"):
        Worm(WormConfig(n_muscles=2), curves=worm_curves,
             gas=GasConfig(command="valve", supply_kpa=600.0))


def test_env_actions_are_regulator_setpoints_with_the_gas_model():
    import gymnasium as gym

    env = gym.make("hpam/Worm-v0", n_segments=2, gas=GasConfig())
    env.reset(seed=0)
    for _ in range(20):  # 0.4 s of full setpoints: the chambers fill to 50 kPa through the valve
        _obs, _r, _term, _trunc, info = env.step(np.ones(2, dtype=np.float32))
    bank = env.unwrapped.robot.bank
    np.testing.assert_allclose(info["command_kpa"], 50.0)
    assert np.all(bank.pressure_kpa > 45.0) and np.all(bank.pressure_kpa < 50.5)
    assert env.unwrapped.robot.model.actuator_dyntype[bank.actuator_ids[0]] == 7  # user: gas
    with pytest.raises(ValueError, match="regulator"):
        gym.make("hpam/Worm-v0", n_segments=2, gas=GasConfig(command="valve"))


def test_gas_model_does_not_depend_on_the_pressure_grid(table):
    """Below P_SLACK_KPA the chamber holds its volume at P_SLACK_KPA whatever the curves' n_p, so
    a contracted, still muscle fills at the same rate on a 1 kPa and a 0.125 kPa grid (with only
    the first cell flattened, the fine grid's cells below 1 kPa added ~10 cm^3 of compliance and
    the worm's gait speed fell from 19.3 to 13 mm/s at n_p = 400)."""
    from hpam_robot.actuation.bank import CurveResolution
    from hpam_robot.actuation.chamber import P_SLACK_KPA

    rates = []
    for n_p in (50, 400):
        cv = MuscleCurves(table, resolution=CurveResolution(n_eps=512, n_p=n_p))
        ch = ChamberModel(GasConfig(), cv)
        p = np.array([0.0, 0.3, 0.7 * P_SLACK_KPA])
        L = np.full(3, cv.h_max_m * (1.0 - 0.1))
        rates.append(ch.pressure_rate_kpa_s(p, np.full(3, 50.0), L, np.zeros(3)))
        V = ch.volume_nodes
        assert np.all(V[cv.p_nodes_kpa <= P_SLACK_KPA] == V[np.argmax(cv.p_nodes_kpa >=
                                                                       P_SLACK_KPA)])
    np.testing.assert_allclose(rates[1], rates[0], rtol=1e-9)
