"""The compiled inner loop of the arm reproduces MuscleBank.step."""

import numpy as np
import pytest

from hpam_robot.robots.arm import Arm, ArmConfig, arm_curves


@pytest.mark.parametrize("tau", [0.05, 0.0])
def test_compiled_step_matches_the_numpy_bank(table, tau):
    cv = arm_curves(table)
    fast = Arm(ArmConfig(), curves=cv, valve_tau_s=tau)
    if not fast.compiled:
        pytest.skip("no C compiler: the compiled stepper is unavailable")
    ref = Arm(ArmConfig(), curves=cv, valve_tau_s=tau, compiled=False)
    rng = np.random.default_rng(4)
    for _ in range(20):
        cmd = rng.uniform(0, 50, 12)
        fast.set_pressures(cmd)
        ref.set_pressures(cmd)
        fast.step(100)
        ref.bank.step(100)
    np.testing.assert_allclose(fast.data.qpos, ref.data.qpos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.bank.pressure_kpa, ref.bank.pressure_kpa, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.bank.force_n, ref.bank.force_n, rtol=1e-12, atol=1e-9)
    assert np.any(fast.bank.force_n > 1.0)
    assert fast.time_s == pytest.approx(ref.time_s)
