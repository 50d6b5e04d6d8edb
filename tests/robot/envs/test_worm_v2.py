"""hpam/Worm-v2 (issue 21, worm side): the muscle solved in its pipe, the gas model through a
named valve and tube, parts from material and size, air as an output, fiber stress reported."""

from __future__ import annotations

import math
import os
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import hpam_robot  # noqa: F401  (registers the envs)
from hpam_robot.actuation.pneumatics import GasConfig, net_inflow_kg_s
from hpam_robot.actuation.valves import VALVES, PneumaticLine
from hpam_robot.envs.worm_v2 import WormEnv, v2_config
from hpam_robot.robots.worm import Worm, WormConfig
from hpam_robot.robots.worm_parts import WORM_SPRING, TubeBundle

RES = {"n_p": 4, "n_eps": 6}  # coarse tables: built in seconds (the physics, not the figures)
KW = {"n_segments": 2, "table_resolution": RES, "control_period_s": 0.01}
STATE = mujoco.mjtState.mjSTATE_INTEGRATION


@pytest.fixture(scope="module", autouse=True)
def _cache_dir(tmp_path_factory):
    old = os.environ.get("HPAM_CACHE_DIR")
    os.environ["HPAM_CACHE_DIR"] = str(tmp_path_factory.mktemp("hpam-cache"))
    yield
    if old is None:
        os.environ.pop("HPAM_CACHE_DIR", None)
    else:
        os.environ["HPAM_CACHE_DIR"] = old


@pytest.fixture(scope="module")
def env():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        e = WormEnv(**KW)
    yield e
    e.close()


def _wave(t: int, n: int) -> np.ndarray:
    return np.where(((t * 0.05 + np.arange(n) / n) % 1.0) < 0.4, 1.0, -1.0)


def test_registered_with_the_faithful_defaults(env):
    u = gym.make("hpam/Worm-v2", **KW).unwrapped
    c = u.config
    assert c.muscle_table == "confined+elastic"
    t = u.robot.bank.curves.table
    assert t.pipe_radius_mm == pytest.approx(30.0) and t.fiber_compliance
    v = VALVES["ckd-m3ga1-2pos"]
    assert (c.gas.sonic_conductance_dm3_s_bar, c.gas.critical_ratio) == (v.c_dm3_s_bar, v.b)
    assert "CKD" in v.source and c.line.valve == "ckd-m3ga1-2pos"
    assert c.gas.tube_volume_cm3 == pytest.approx(math.pi / 4 * 0.4 ** 2 * 100.0)  # 4 mm x 1 m
    assert c.gas.supply_kpa == 50.0
    # masses from material and size: an Onyx disc (1.2 g/cm3), the spring's wire
    assert c.lid_mass_kg == pytest.approx(1200.0 * math.pi * 0.025 ** 2 * 0.004)
    k = 81.7e9 * 0.002 ** 4 / (8 * 0.02 ** 3 * 6)
    assert c.spring_stiffness_n_per_m == pytest.approx(k) and c.spring_preload_n == 0.0
    assert c.tether_drag_n_per_m == pytest.approx(
        0.5 * 9.81 * 2 * math.pi / 4 * (0.006 ** 2 - 0.004 ** 2) * 1120.0)  # 2 tubes here
    assert c.muscle_mass_kg > WORM_SPRING.mass_kg
    assert u.pressure_cost_weight == 0.0
    u.close()


def test_an_explicit_config_is_never_overridden():
    cfg = v2_config(n_muscles=2, friction=0.4, table_resolution=RES)
    e = WormEnv(worm_config=cfg, control_period_s=0.01)
    assert e.config == cfg
    # derived parts carry their source into params.describe
    from hpam_robot import params

    rows = {q.name: q.source for q in params.describe(cfg)}
    assert rows["spring_stiffness_n_per_m"].startswith("derived: music-wire spring")
    assert rows["lid_mass_kg"].startswith("derived:") and rows["friction"].startswith("assumed")
    e.close()


def test_a_muscle_in_a_pipe_narrower_than_its_free_bulge_strokes_less():
    free_cfg = WormConfig(n_muscles=1, valve_tau_s=0.01, floor_friction=0.0)
    conf_cfg = free_cfg.with_(muscle_table="confined+elastic")
    from hpam_robot.envs import _common

    tf = _common.shared_table(free_cfg.design, RES, free_cfg.table_options())
    tc = _common.shared_table(conf_cfg.design, RES, conf_cfg.table_options())
    p = 50.0
    e_free = float(tf.eps_max(p))
    # the pipe is narrower than the free bulge at full stroke
    assert float(tf.lookup(e_free, p)[2]) > 1e3 * free_cfg.pipe_radius_m
    assert float(tc.eps_max(p)) < e_free
    strokes = []
    for cfg, tab in ((free_cfg, tf), (conf_cfg, tc)):
        w = Worm(cfg, tab)
        w.reset()
        w.set_pressures(p)
        w.step(3000)  # 0.3 s: settled
        strokes.append(float(w.bank.eps[0]))
    assert 0.0 < strokes[1] < strokes[0]


def test_the_wall_is_counted_once(env):
    """The pads press with the confined solution's wall force, not p x area on top of it."""
    env.reset(seed=0)
    r = env.robot
    r.set_pressures(50.0)
    r.step(4000)
    table = r.bank.curves.table
    # the gas ODE's explicit step may settle a few 1e-13 above the 50 kPa supply (at dt 2.5e-4 s)
    eps, p = r.bank.eps, np.minimum(r.bank.pressure_kpa, table.p_kpa_max)
    n_sol = np.asarray(table.wall_force_n(eps, p), dtype=float)
    n_contacts = r.wall_force_n()
    assert np.all(n_sol > 1.0)
    np.testing.assert_allclose(n_contacts, n_sol, rtol=0.05)
    # the contact-band p x A model of a free muscle would add a force the solution does not have
    r_max = r.bank.curves.evaluate(eps, p)[:, r.bank.curves.field("r_max_m")]
    assert np.all(r_max <= r.config.pipe_radius_m + 1e-9)  # the bulge never passes the wall


def test_air_mass_is_conserved(env):
    """The meter's flows integrate to the chambers' gas mass change (1e-9), and agree with the
    ISO 6358 flow law the integrator uses (to the explicit step's O(dt))."""
    env.reset(seed=1)
    m0 = env.meter.mass_kg()
    for t in range(30):
        env.step(_wave(t, env.n))
    net = env.meter.supply_kg - env.meter.vented_kg
    dm = env.meter.mass_kg() - m0
    scale = env.meter.supply_kg.sum()
    assert scale > 0
    assert np.max(np.abs(net - dm)) <= 1e-9 * scale
    # the flow law, step by step on the robot
    r, g = env.robot, env.config.gas
    k = g.flow_gain_kg_s_pa
    dt = env.config.timestep_s
    m_start = env.meter.mass_kg()
    r.set_pressures(np.array([50.0, 0.0]))
    q_int = np.zeros(env.n)
    for _ in range(600):
        P = (r.bank.pressure_kpa + g.atmosphere_kpa) * 1e3
        S = (r.bank.command_kpa + g.atmosphere_kpa) * 1e3
        q_int += dt * net_inflow_kg_s(P, S, k, g.critical_ratio)
        r.step(1)
    dm = env.meter.mass_kg() - m_start
    assert abs(dm[0]) > 1e-6  # the filling muscle drew air
    # 1.6e-3 at dt = 1e-4 s, 6e-4 at 5e-5 s (explicit Euler on the pressure)
    np.testing.assert_allclose(q_int, dm, rtol=0, atol=5e-3 * abs(dm[0]))


def test_reward_charges_air_not_pressure(env):
    env.reset(seed=2)
    for t in range(5):
        _, r, _, _, info = env.step(np.ones(env.n))
        assert info["air_nl"] >= 0.0 and info["reward_pressure"] == 0.0
        assert r == pytest.approx(info["reward_forward"] - env.air_cost_weight * info["air_nl"])
    assert info["air_nl_episode"] > 0.0 and info["supply_energy_j_episode"] > 0.0
    assert info["air_mass_flow_kg_s"].shape == (env.n,)


def test_fiber_stress_reported_and_over_strength_flagged_once(env, monkeypatch):
    from hpam_robot.actuation.fibers import fiber_stress_mpa, records_fiber_stress

    env.reset(seed=3)
    _, _, _, _, info = env.step(np.ones(env.n))
    d, b = env.config.design, env.bank
    expect = fiber_stress_mpa(b.curves.table, d, b.eps, b.force_n, b.pressure_kpa)
    np.testing.assert_array_equal(info["fiber_stress_mpa"], expect)
    assert info["fiber_stress_mpa"].shape == (env.n,)
    if not records_fiber_stress(b.curves.table):
        # independent: (F + p pi r^2) / (n_f A_f cos beta)
        f, p = b.force_n, b.pressure_kpa
        sig = (f + 1e-3 * p * math.pi * d.r_mm ** 2) / (
            d.n_fibers * math.pi * d.fiber_diameter_mm ** 2 / 4 * d.h_max_mm / d.fiber_length_mm)
        np.testing.assert_allclose(info["fiber_stress_mpa"], sig, rtol=1e-12)
    monkeypatch.setattr(env, "_fiber_strength_mpa", 1e-3)  # all "over" (read once per robot)
    for _ in range(2):
        env.reset(seed=4)
        with warnings.catch_warnings(record=True) as rec:
            warnings.simplefilter("always")
            flags = [env.step(np.ones(env.n))[4]["fiber_over_strength"] for _ in range(4)]
        assert all(flags)
        assert sum(issubclass(w.category, RuntimeWarning) and "fiber" in str(w.message)
                   for w in rec) == 1


def test_the_lag_is_an_option():
    e = WormEnv(pneumatics="lag", **KW)
    assert e.config.gas is None and e.config.line is None
    assert float(e.model.actuator_dynprm[0, 0]) == 0.05
    e.reset(seed=0)
    _, _, _, _, info = e.step(np.ones(e.n))
    assert info["air_nl"] > 0.0  # the air that idealised valve would need
    with pytest.raises(ValueError, match="pneumatics"):
        WormEnv(pneumatics="ideal", **KW)
    e.close()


@pytest.mark.parametrize("make, field", [
    (lambda: PneumaticLine(tube_bore_m=0.0), "tube_bore_m"),
    (lambda: PneumaticLine(tube_bore_m=-0.004), "tube_bore_m"),
    (lambda: PneumaticLine(tube_length_m=0.0), "tube_length_m"),
    (lambda: PneumaticLine(tube_length_m=-1.0), "tube_length_m"),
    (lambda: PneumaticLine(supply_kpa=0.0), "supply_kpa"),
    (lambda: PneumaticLine(supply_kpa=-50.0), "supply_kpa"),
    (lambda: PneumaticLine(conductance_scale=0.0), "conductance_scale"),
    (lambda: PneumaticLine(valve="festo-unknown"), "valve"),
    (lambda: GasConfig(sonic_conductance_dm3_s_bar=0.0), "sonic_conductance_dm3_s_bar"),
    (lambda: GasConfig(sonic_conductance_dm3_s_bar=-1.0), "sonic_conductance_dm3_s_bar"),
    (lambda: WormConfig(lid_mass_kg=0.0), "lid_mass_kg"),
    (lambda: WormConfig(muscle_mass_kg=-0.01), "muscle_mass_kg"),
    (lambda: TubeBundle(inner_diameter_m=0.006), "inner_diameter_m"),
    (lambda: TubeBundle(outer_diameter_m=0.0), "outer_diameter_m"),
    (lambda: v2_config(line="ckd-m3ga1"), "line"),
])
def test_bad_input_names_the_field_and_its_range(make, field):
    with pytest.raises(ValueError, match=field) as exc:
        make()
    msg = str(exc.value)
    assert field == "valve" and "ckd-m3ga1" in msg or "must be" in msg


def test_passes_gymnasium_env_checker():
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        e = WormEnv(**KW)
        check_env(e, skip_render_check=True)
    e.close()


def test_native_vector_env_meters_air_as_the_single_env():
    """The native vector env's air (and every other output) bit for bit that of single envs
    for the same actions, through autoresets: the plugin meters after every physics step in
    each world's state (it metered once per env step, and undercounted a muscle that filled
    and vented within one step: here the wave's 20 ms fills and vents do)."""
    kw = {**KW, "max_episode_steps": 4}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        venv = gym.make_vec("hpam/Worm-v2", num_envs=2, vectorization_mode="vector_entry_point",
                            num_threads=2, **kw)
        ref = gym.vector.SyncVectorEnv([lambda: gym.make("hpam/Worm-v2", **kw)] * 2)
    assert venv.unwrapped.envs[0].meter.in_engine
    for v in (venv, ref):
        v.reset(seed=0)
    drawn = np.zeros(2)
    for t in range(9):
        a = np.stack([_wave(t, 2), _wave(t + 7, 2)]).astype(np.float32)
        out, want = venv.step(a), ref.step(a)
        for x, y in zip(out[:4], want[:4], strict=True):
            np.testing.assert_array_equal(x, y)
        assert set(out[4]) == set(want[4])
        for key in want[4]:
            np.testing.assert_array_equal(np.asarray(out[4][key]), np.asarray(want[4][key]),
                                          err_msg=key)
        drawn += out[4]["air_nl"]
    assert np.all(drawn > 0.0) and out[4]["fiber_stress_mpa"].shape == (2, 2)
    np.testing.assert_allclose(out[1], out[4]["reward_forward"] - 5.0 * out[4]["air_nl"])
    venv.close()
    ref.close()


def test_in_engine_meter_is_the_python_meter():
    """The plugin's meter (after every physics step, in C) against the Python AirMeter updated
    after every physics step on the same trajectory: drawn and vented to rounding, and they
    telescope to the mass change."""
    from hpam_robot.analysis.air import AirMeter

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        e = WormEnv(**KW)
    e.reset(seed=5)
    py = AirMeter(e.meter.chamber, e.bank, engine=False)
    assert e.meter.in_engine and not py.in_engine
    m0 = py.mass_kg()
    for t in range(400):
        e.robot.set_pressures(50.0 * (_wave(t // 20, e.n) > 0))
        e.robot.step(1)
        py.update()
    scale = py.supply_kg.sum()
    assert scale > 0 and py.vented_kg.sum() > 0
    np.testing.assert_allclose(e.meter.supply_kg, py.supply_kg, rtol=0, atol=1e-12 * scale)
    np.testing.assert_allclose(e.meter.vented_kg, py.vented_kg, rtol=0, atol=1e-12 * scale)
    net = e.meter.supply_kg - e.meter.vented_kg
    np.testing.assert_allclose(net, py.mass_kg() - m0, rtol=0, atol=1e-12 * scale)
    # the meter is the data's state: restored with it
    state = np.empty(mujoco.mj_stateSize(e.model, STATE))
    mujoco.mj_getState(e.model, e.data, state, STATE)
    before = e.meter.supply_kg
    e.robot.step(50)
    mujoco.mj_setState(e.model, e.data, state, STATE)
    np.testing.assert_array_equal(e.meter.supply_kg, before)
    e.close()
