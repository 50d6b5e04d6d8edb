"""The worm builder: configuration checks, MJCF round trip, and the physics of the wall pads."""

import mujoco
import numpy as np
import pytest

from hpam_robot.robots.worm import Worm, WormConfig, wall_force_n


@pytest.mark.parametrize(
    "field,value",
    [("n_muscles", 0), ("n_muscles", 2.5), ("pipe_radius_m", 0.02), ("friction", -0.1),
     ("lid_mass_kg", 0.0), ("timestep_s", 0.1), ("n_wall_sides", 10), ("spring_preload_n", -1),
     ("limit_timeconst_s", 1e-5)],
)
def test_bad_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        WormConfig(**{field: value})


@pytest.fixture(scope="module")
def worm(worm_curves):
    return Worm(WormConfig(), curves=worm_curves)


@pytest.mark.parametrize("p", [20.0, 35.0, 50.0])
def test_wall_force_is_pressure_times_contact_area(worm, table, p):
    """A contracted muscle presses the pipe wall with p * A (A from the table's bulge r_max)."""
    worm.reset()
    cmd = np.zeros(worm.n)
    cmd[2] = p
    worm.bank.set_command(cmd)
    worm.bank.step(4000)
    eps = float(worm.bank.eps[2])
    F, _, r_mm = table.lookup(eps, p)
    expected = float(wall_force_n(worm.config, eps, p, r_mm * 1e-3))
    assert r_mm * 1e-3 > worm.config.pipe_radius_m  # the bulge reaches the wall
    got = worm.wall_force_n()
    assert got[2] == pytest.approx(expected, rel=0.01)
    assert np.all(np.delete(got, 2) == 0.0)  # relaxed muscles do not touch the wall
    # the muscle settles where its force balances the return spring
    c = worm.config
    spring = c.spring_preload_n + c.spring_stiffness_n_per_m * eps * c.h_max_m
    assert float(F) == pytest.approx(spring, rel=0.01)


def test_no_wall_force_while_the_bulge_is_inside_the_pipe(worm, table):
    worm.reset()
    p = 3.0
    worm.bank.set_command(np.full(worm.n, p))
    worm.bank.step(4000)
    r_mm = table.lookup(worm.bank.eps, p)[2]
    assert np.all(r_mm * 1e-3 < worm.config.pipe_radius_m)
    assert np.all(worm.bank.eps > 0.01)  # they did contract
    assert np.all(worm.wall_force_n() == 0.0)


def test_tether_pulls_the_tail_back_in_proportion_to_the_distance(worm_curves):
    from hpam_robot.robots.worm import Worm, WormConfig

    k = 2.0  # N/m
    w = Worm(WormConfig(n_muscles=2, tether_drag_n_per_m=k, floor_friction=0.0),
             curves=worm_curves)
    dof = w.lid_dof_adr[0]
    for x, f in ((0.1, -k * 0.1), (0.35, -k * 0.35), (-0.05, 0.0)):
        w.reset()
        w.data.qpos[w.lid_qpos_adr[0]] = x
        mujoco.mj_forward(w.model, w.data)
        assert w.data.qfrc_passive[dof] == pytest.approx(f, rel=1e-12, abs=1e-12)
    with pytest.raises(ValueError, match="tether_drag_n_per_m"):
        WormConfig(tether_drag_n_per_m=-1.0)


def test_the_weight_rests_on_the_floor_by_default():
    from hpam_robot.robots.worm import WormConfig

    assert WormConfig().floor_friction == 0.6


def test_pads_press_with_the_confined_tables_wall_force():
    # a table built in the worm's pipe: the pads' press force is the solution's wall force
    from concurrent.futures import ThreadPoolExecutor

    from hpam_core import preset
    from hpam_core.table import ForceTable
    from hpam_robot.robots.worm import pad_target_curve

    cfg = WormConfig()
    R_mm = cfg.pipe_radius_m * 1000.0
    with ThreadPoolExecutor(1) as ex:
        t = ForceTable.build(preset("table1-a60"), n_p=4, n_eps=6, p_kpa_max=100.0,
                             executor=ex, options={"pipe_radius_mm": R_mm})
    fn = pad_target_curve(cfg, t)
    p = 50.0
    eps = np.array([0.2 * float(t.eps_max(p)), float(t.eps_max(p))])
    F, _, r_max_mm = t.lookup(eps, p)
    target = fn(eps, np.full(2, p), F, r_max_mm / 1000.0)
    N = t.wall_force_n(eps, p)
    assert N[0] == 0.0 and N[1] > 0.0
    assert target[0] == pytest.approx(r_max_mm[0] / 1000.0 - cfg.r_m)  # clear of the wall
    press = (target[1] - (cfg.pipe_radius_m - cfg.r_m)) * cfg.n_pads * cfg.pad_servo_n_per_m
    assert press == pytest.approx(N[1])
    with pytest.raises(ValueError, match="pipe_radius_m"):
        pad_target_curve(WormConfig(pipe_radius_m=0.033), t)
