"""The plugin's implicit stiffness (issue 22; ``hpam_muscle.c``, "implicit stiffness"): each gas
muscle's damping coefficient D = alpha dt K from its local stiffness (curve slope + trapped-gas
spring), solved by ``implicitfast`` at the end-of-step velocity; explicit (D = 0, bit for bit the
plain model) under any other integrator; bad settings refused."""

import mujoco
import numpy as np
import pytest

from hpam_robot.actuation import plugin
from hpam_robot.actuation.pneumatics import GasConfig
from hpam_robot.robots.worm import Worm, WormConfig

ALPHA = 1.0


def _worm(worm_curves, alpha=ALPHA, dt=2.5e-4, **kw):
    cfg = WormConfig(n_muscles=2, gas=GasConfig(), timestep_s=dt, implicit_stiffness=alpha,
                     **kw)
    return Worm(cfg, curves=worm_curves, stability="off")


def _run(w, steps=400, kpa=(45.0, 10.0)):
    w.reset()
    m, d, mus = w.model, w.data, w.bank.actuator_ids
    d.ctrl[mus] = kpa
    mujoco.mj_step(m, d, steps)
    return m, d, mus


def test_the_model_carries_the_damping_state_and_implicitfast(worm_curves):
    w = _worm(worm_curves)
    m, mus = w.model, w.bank.actuator_ids
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    assert np.all(m.actuator_actnum[mus] == 2) and m.na == 4
    assert np.all(m.actuator_gaintype[mus] == mujoco.mjtGain.mjGAIN_AFFINE)
    np.testing.assert_array_equal(m.actuator_gainprm[mus, :3], [[0, 0, -1]] * 2)
    plain = _worm(worm_curves, alpha=0.0)
    assert plain.model.opt.integrator == mujoco.mjtIntegrator.mjINT_EULER
    assert plain.model.na == 2


def test_the_damping_is_alpha_dt_times_the_local_stiffness(worm_curves):
    """D (the second activation after a step) = alpha dt K, K = -(dF/dL + dF/dp dp/dL) from the
    curves' bilinear slopes at (L, p_next) and the chamber's dp/dt against the tendon velocity
    (finite differences of the numpy arithmetic, exact inside a cell)."""
    w = _worm(worm_curves)
    m, d, mus = _run(w)
    mujoco.mj_forward(m, d)  # act_dot and the next D at this state
    dt, cv, ch = m.opt.timestep, w.bank.curves, w.chamber
    adr = m.actuator_actadr[mus]
    p, L, v = d.act[adr], d.actuator_length[mus], d.actuator_velocity[mus]
    cmd = d.ctrl[mus]
    D_next = d.act[adr + 1] + dt * d.act_dot[adr + 1]
    rate = ch.pressure_rate_kpa_s(p, cmd, L, v)
    np.testing.assert_allclose(d.act_dot[adr], rate, rtol=1e-12)
    p_next = p + dt * rate
    h_max = w.config.h_max_m
    col = cv.field("tendon_force_n")

    def f(length, kpa):
        return cv.evaluate(1.0 - length / h_max, kpa)[..., col]

    dL, dp, dv = 1e-9, 1e-6, 1e-3
    dfdl = (f(L + dL, p_next) - f(L - dL, p_next)) / (2 * dL)
    dfdp = (f(L, p_next + dp) - f(L, p_next - dp)) / (2 * dp)
    dpdl = (ch.pressure_rate_kpa_s(p, cmd, L, v + dv) -
            ch.pressure_rate_kpa_s(p, cmd, L, v - dv)) / (2 * dv)
    K = -(dfdl + dfdp * dpdl)
    assert np.all(K > 1e4)  # stiff: the trapped gas and the curve
    np.testing.assert_allclose(D_next, ALPHA * dt * K, rtol=1e-5)
    # and the force carries the damping's explicit part -D v (the rest is MuJoCo's implicit term)
    np.testing.assert_allclose(d.actuator_force[mus], f(L, p_next) - D_next * v, rtol=1e-9)


def test_under_an_explicit_integrator_it_is_the_plain_model_bit_for_bit(worm_curves):
    """Euler ignores velocity derivatives, so the plugin sets D = 0: the same trajectory as the
    model without the implicit stiffness, bit for bit."""
    a, b = _worm(worm_curves), _worm(worm_curves, alpha=0.0)
    a.model.opt.integrator = mujoco.mjtIntegrator.mjINT_EULER
    _, da, mus = _run(a)
    _, db, _ = _run(b)
    np.testing.assert_array_equal(da.qpos, db.qpos)
    np.testing.assert_array_equal(da.act[a.model.actuator_actadr[mus]], db.act[:2])
    assert np.all(da.act[a.model.actuator_actadr[mus] + 1] == 0.0)


def test_it_damps_the_stiff_mode_an_explicit_step_cannot_resolve(worm_curves):
    """Held at 40 kPa, a light worm (4 g lids: its chain mode, 1.4 g, on the trapped gas's
    spring bounds explicit Euler near 1.6e-4 s) settles within 0.5 s in the converged run and
    with the implicit stiffness at dt 5e-4 and 1e-3 s; the explicit step at 5e-4 s keeps the
    muscles vibrating (~1 m/s)."""
    final = {}
    runs = ((0.0, 2.5e-5, ""), (ALPHA, 5e-4, ""), (ALPHA, 1e-3, ""), (ALPHA, 1e-3, "discrete"),
            (0.0, 5e-4, ""))
    for alpha, dt, integ in runs:
        w = _worm(worm_curves, alpha=alpha, dt=dt, lid_mass_kg=0.004, limit_timeconst_s=2e-3,
                  integrator=integ)
        _, d, mus = _run(w, steps=round(0.5 / dt), kpa=(40.0, 40.0))
        final[(alpha, dt, integ)] = float(np.max(np.abs(d.actuator_velocity[mus])))
    for key in runs[:-1]:
        assert final[key] < 1e-3, final
    assert final[runs[-1]] > 0.05, final


def test_the_discrete_integrator_solves_the_same_damping(worm_curves):
    """Under MuJoCo's discrete integrator the plugin sets the same D as under implicitfast
    (the state after one step is the same; only the step map differs)."""
    a = _worm(worm_curves, integrator="discrete")
    b = _worm(worm_curves)
    assert a.model.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    for w in (a, b):
        w.reset()
        w.data.ctrl[w.bank.actuator_ids] = (45.0, 10.0)
        mujoco.mj_forward(w.model, w.data)
    adr = a.model.actuator_actadr[a.bank.actuator_ids]
    np.testing.assert_array_equal(a.data.act_dot[adr + 1], b.data.act_dot[adr + 1])
    _, d, mus = _run(a)
    assert np.all(d.act[a.model.actuator_actadr[mus] + 1] > 0.0)
    with pytest.raises(ValueError, match="integrator"):
        WormConfig(integrator="rk5")


def test_bad_settings_are_refused(worm_curves):
    with pytest.raises(ValueError, match="implicit_stiffness"):
        WormConfig(implicit_stiffness=5.0)
    spec = Worm.build_spec(WormConfig(n_muscles=1))
    with pytest.raises(ValueError, match="needs the gas model"):
        plugin.use_plugin(spec, worm_curves, ["muscle0"], valve_tau_s=0.05,
                          implicit_stiffness=1.0)
    # a model whose muscle lacks the damping activation's affine gain: the plugin refuses it
    w = _worm(worm_curves)
    spec = w.spec.copy() if hasattr(w.spec, "copy") else w.spec
    spec.actuator("muscle0").gainprm = [0.0] * len(spec.actuator("muscle0").gainprm)
    with pytest.raises(Exception, match="plugin"):
        spec.compile()


@pytest.mark.parametrize("value", [np.nan, np.inf, -np.inf, 1e300])
def test_a_bad_damping_activation_is_flagged_and_recovers(worm_curves, value):
    """A non-finite D written into the state: the force is NaN (as for a bad pressure), MuJoCo
    warns BADQACC and resets, and the muscles then run normally. A finite one, however large, is
    replaced by the step's own D (its next value does not depend on it)."""
    w = _worm(worm_curves)
    m, d, mus = _run(w, steps=200, kpa=(40.0, 40.0))
    d.act[m.actuator_actadr[mus[0]] + 1] = value
    mujoco.mj_step(m, d, 1)
    assert d.warning[mujoco.mjtWarning.mjWARN_BADQACC].number == (0 if np.isfinite(value)
                                                                 else 1)
    d.ctrl[mus] = 40.0
    mujoco.mj_step(m, d, 2000)
    assert np.all(np.isfinite(d.act)) and np.all(d.act[m.actuator_actadr[mus]] > 20.0)
    assert np.all(np.isfinite(d.actuator_force[mus]))
