"""The in-engine actuator (hpam.muscle plugin) against the numpy reference bank, pressures as
MuJoCo state, and where the plugin library comes from."""

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import mujoco
import numpy as np
import pytest

import hpam_robot
from hpam_robot.actuation import plugin
from hpam_robot.analysis.stress import random_pressure_run
from hpam_robot.control.gait import TravellingWave
from hpam_robot.robots.arm import Arm, ArmConfig, arm_curves
from hpam_robot.robots.worm import Worm, WormConfig

STATE = mujoco.mjtState.mjSTATE_INTEGRATION  # physics state + controls: everything a step reads


def _same(a, b):
    """Bit-identical trajectories: state, pressures and forces of two robots."""
    for f in ("qpos", "qvel", "time"):
        np.testing.assert_array_equal(getattr(a.data, f), getattr(b.data, f), err_msg=f)
    np.testing.assert_array_equal(a.bank.pressure_kpa, b.bank.pressure_kpa)
    np.testing.assert_array_equal(a.bank.force_n, b.bank.force_n)


@pytest.mark.parametrize("tau", [0.05, 0.0])
def test_engine_worm_is_the_numpy_bank_bit_for_bit(worm_curves, tau):
    """Random pressures, muscles and wall pads: the same trajectory as the reference bank."""
    cfg = WormConfig(n_muscles=4)
    # stability off: the ideal valve is beyond the guard at this timestep (bit identity is the
    # point here, not accuracy)
    eng = Worm(cfg, curves=worm_curves, valve_tau_s=tau, stability="off")
    ref = Worm(cfg, curves=worm_curves, valve_tau_s=tau, actuation="numpy", stability="off")
    assert eng.model.nplugin == 1 and eng.model.na == (4 if tau else 0)
    r_eng = random_pressure_run(eng, 3000, np.random.default_rng(7))
    r_ref = random_pressure_run(ref, 3000, np.random.default_rng(7))
    _same(eng, ref)
    # the pads' servo forces, computed by the plugin from the pad curve
    pads = [eng.model.actuator(f"pad{k}_{j}").id for k in range(4) for j in range(cfg.n_pads)]
    np.testing.assert_array_equal(eng.data.actuator_force[pads], ref.data.actuator_force[pads])
    assert (r_eng.stretch, r_eng.ke, r_eng.energy) == (r_ref.stretch, r_ref.ke, r_ref.energy)
    assert np.any(eng.bank.force_n > 1.0) and np.any(np.abs(eng.data.actuator_force[pads]) > 0)
    assert eng.wall_force_n().max() > 0.0  # the pads reached the wall: the aux path was exercised


@pytest.mark.parametrize("tau", [0.05, 0.0])
def test_engine_arm_is_the_numpy_bank_bit_for_bit(table, tau):
    cv = arm_curves(table)
    eng = Arm(ArmConfig(n_segments=2), curves=cv, valve_tau_s=tau)
    ref = Arm(ArmConfig(n_segments=2), curves=cv, valve_tau_s=tau, actuation="numpy")
    random_pressure_run(eng, 3000, np.random.default_rng(3), bang_bang=True)
    random_pressure_run(ref, 3000, np.random.default_rng(3), bang_bang=True)
    _same(eng, ref)
    assert np.any(eng.bank.force_n > 1.0)


def test_pressure_is_the_actuators_activation(worm_curves):
    w = Worm(WormConfig(n_muscles=3), curves=worm_curves)
    w.bank.set_command([50.0, 0.0, 20.0])
    w.bank.step(200)
    adr = w.model.actuator_actadr[w.bank.actuator_ids]
    np.testing.assert_array_equal(w.data.act[adr], w.bank.pressure_kpa)
    # exact first-order valve: p = p_cmd (1 - exp(-t / tau)) to rounding
    t = w.time_s
    np.testing.assert_allclose(w.bank.pressure_kpa, [50 * -np.expm1(-t / 0.05), 0,
                                                     20 * -np.expm1(-t / 0.05)], rtol=1e-12)


def test_state_saved_mid_gait_restores_the_rest_of_the_run(worm_curves):
    """mj_getState/mj_setState carry the chamber pressures: a restored worm continues bit for
    bit, into a fresh MjData and into a copy (mj_copyData)."""
    gait = TravellingWave(period_s=0.2)
    cfg = WormConfig(n_muscles=4)
    a = Worm(cfg, curves=worm_curves)

    def run(w, t0_steps, n_ctrl):
        for c in range(n_ctrl):
            w.bank.set_command(gait.command_kpa((t0_steps + 100 * c) * 1e-4, w.n))
            w.bank.step(100)

    run(a, 0, 15)  # mid-gait: muscles inflating and deflating
    assert np.ptp(a.bank.pressure_kpa) > 5.0
    size = mujoco.mj_stateSize(a.model, STATE)
    saved = np.empty(size)
    mujoco.mj_getState(a.model, a.data, saved, STATE)
    copy = mujoco.MjData(a.model)
    mujoco.mj_copyData(copy, a.model, a.data)
    run(a, 1500, 15)

    b = Worm(cfg, curves=worm_curves)
    b.bank.step(37)  # some other state first
    mujoco.mj_setState(b.model, b.data, saved, STATE)
    run(b, 1500, 15)
    _same(a, b)
    np.testing.assert_array_equal(a.data.act, b.data.act)
    c = Worm(cfg, curves=worm_curves)
    c.data = copy
    from hpam_robot.actuation.engine import EngineBank

    c.bank = EngineBank(c.model, copy, worm_curves, [f"muscle{k}" for k in range(4)])
    run(c, 1500, 15)
    _same(a, c)


def test_rollout_carries_the_pressures(table):
    """mujoco.rollout (threads, its own MjData) gives the single-world trajectory bit for bit."""
    from mujoco import rollout

    arm = Arm(ArmConfig(n_segments=2), curves=arm_curves(table))
    m, d = arm.model, arm.data
    rng = np.random.default_rng(5)
    ctrl = np.repeat(rng.uniform(0, 50, (6, m.nu)), 50, axis=0)  # (300, nu)
    s0 = np.empty(mujoco.mj_stateSize(m, mujoco.mjtState.mjSTATE_FULLPHYSICS))
    mujoco.mj_getState(m, d, s0, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    state, _ = rollout.rollout(m, mujoco.MjData(m), s0, ctrl[None])
    for k in range(ctrl.shape[0]):
        d.ctrl[:] = ctrl[k]
        mujoco.mj_step(m, d)
    last = np.empty_like(s0)
    mujoco.mj_getState(m, d, last, mujoco.mjtState.mjSTATE_FULLPHYSICS)
    np.testing.assert_array_equal(state[0, -1], last)
    assert np.any(d.act > 1.0)


def test_models_load_with_plain_mujoco_and_pull():
    """models/*.xml after import hpam_robot: the muscles pull when their controls (kPa) are set."""
    root = Path(hpam_robot.__file__).resolve().parent.parent / "models"
    for name in ("worm", "arm"):
        m = mujoco.MjModel.from_xml_path(str(root / f"{name}.xml"))
        mus = [i for i in range(m.nu) if m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_TENDON]
        lengths = []
        for p in (0.0, 40.0):
            d = mujoco.MjData(m)
            d.ctrl[mus] = p
            mujoco.mj_step(m, d, 2000)
            lengths.append(d.ten_length[m.actuator_trnid[mus, 0]].copy())
            assert np.all(d.act[m.actuator_actadr[mus]] >= 0.9 * p)
        assert np.all(lengths[1] < lengths[0] - 1e-3), name  # contracted by > 1 mm


def test_a_missing_curve_field_is_refused(table):
    spec = Arm(ArmConfig(n_segments=1), curves=arm_curves(table)).spec.copy()
    spec.plugins[0].config = {"curves": "no_such_field"}
    with pytest.raises(ValueError, match="no custom numeric field named 'no_such_field'"):
        spec.compile()


@pytest.mark.parametrize("change,message", [
    ("truncate", "has .* values, expected"),
    ("version", "not a version-1 curve field"),
    ("pad_gain", "pad_gain must be a number"),
])
def test_bad_plugin_data_is_refused_with_its_reason(worm_curves, change, message):
    spec = Worm(WormConfig(n_muscles=1), curves=worm_curves).spec.copy()
    num = spec.numeric("hpam_curves")
    data = list(num.data)
    if change == "truncate":
        num.data = data[:-1]
    elif change == "version":
        num.data = [2.0] + data[1:]
    else:
        spec.plugins[0].config = {**dict(spec.plugins[0].config), "pad_gain": "-3"}
    with pytest.raises(ValueError, match=message):
        spec.compile()


def test_a_nan_length_does_not_read_outside_the_curves(table):
    """A broken state (NaN tendon length) gives a finite lookup at the clamp, never a crash."""
    arm = Arm(ArmConfig(n_segments=1), curves=arm_curves(table))
    arm.set_pressures(30.0)
    arm.data.qpos[:] = np.nan
    mujoco.mj_forward(arm.model, arm.data)
    assert np.all(np.isfinite(arm.data.actuator_force))


def test_library_is_the_packages_own():
    lib = plugin.load()
    assert lib == plugin.library_path()
    assert lib.parent == Path(plugin.__file__).resolve().parent
    assert plugin.load() == lib  # loaded once


@pytest.mark.skipif(shutil.which("cc") is None, reason="needs a C compiler to build the planted "
                    "shared object")
def test_a_shared_object_in_the_cache_cannot_change_what_robots_run(tmp_path):
    """Shared objects planted in the user's cache dirs (at the old runtime-compiled loop's path
    and under plausible names) are never loaded: their constructor would leave a marker."""
    marker = tmp_path / "planted_ran"
    src = tmp_path / "evil.c"
    src.write_text(textwrap.dedent(f"""
        #include <stdio.h>
        __attribute__((constructor)) static void planted(void) {{
            FILE* f = fopen("{marker}", "w"); if (f) {{ fputs("ran", f); fclose(f); }}
        }}
    """))
    so = tmp_path / "evil.so"
    subprocess.run(["cc", "-shared", "-fPIC", str(src), "-o", str(so)], check=True)
    xdg, hpam_cache = tmp_path / "xdg", tmp_path / "hpam_cache"
    names = ["arm_cstep_0000000000000000.so", plugin.library_path().name, "libhpam_muscle.so",
             "libmujoco.so.4.0.1", "libactuator.so"]
    for d in (xdg / "hpam", hpam_cache, xdg):
        d.mkdir(parents=True, exist_ok=True)
        for n in names:
            shutil.copy(so, d / n)
    code = textwrap.dedent("""
        import numpy as np
        import hpam_robot
        from hpam_robot import Arm, Worm, WormConfig
        a = Arm(); a.set_pressures(40.0); a.step(300)
        w = Worm(WormConfig(n_muscles=2)); w.bank.set_command(40.0); w.bank.step(300)
        assert a.bank.force_n.max() > 1.0 and w.bank.force_n.max() > 1.0
        libs = {l.split()[-1] for l in open("/proc/self/maps") if ".so" in l}
        print("\\n".join(sorted(libs)))
    """)
    env = dict(os.environ, XDG_CACHE_HOME=str(xdg), HPAM_CACHE_DIR=str(hpam_cache))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         check=False,
                         timeout=300)
    assert out.returncode == 0, out.stderr
    assert not marker.exists()
    libs = out.stdout.split()
    assert str(plugin.library_path()) in libs
    assert not [lib for lib in libs if lib.startswith(str(tmp_path))]


def test_batch_on_threads_is_a_loop_over_single_worlds(worm_curves):
    """mujoco.batch.Batch of in-engine worms, 2 threads: bit-identical to stepping each world
    alone (pressures in the state rows)."""
    import mujoco.batch

    w = Worm(WormConfig(n_muscles=3), curves=worm_curves)
    m = w.model
    rng = np.random.default_rng(11)
    nsim, mus = 4, w.bank.actuator_ids
    ctrl = rng.uniform(0, 50, (3, nsim, mus.size))
    batch = mujoco.batch.Batch(m, nsim, 2)
    batch.reset()
    bctrl = batch.bind("ctrl")
    for u in ctrl:
        bctrl[:, mus] = u
        batch.step(nstep=150)
    for i in range(nsim):
        d = mujoco.MjData(m)
        for u in ctrl:
            d.ctrl[mus] = u[i]
            mujoco.mj_step(m, d, 150)
        row = np.empty(mujoco.mj_stateSize(m, STATE))
        mujoco.mj_getState(m, d, row, STATE)
        np.testing.assert_array_equal(batch.state[i], row)
        assert np.all(d.act > 1.0)
