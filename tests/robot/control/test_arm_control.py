"""Reaching with the arm (a cheap version of examples/arm_reach.py) and the workspace figure."""

import numpy as np
import pytest

from hpam_robot.analysis.arm_workspace import plot_workspace, shared_pressures
from hpam_robot.control.arm_control import ReachController, SteadyMap, reachable_targets
from hpam_robot.robots.arm import Arm, ArmConfig, arm_curves


@pytest.fixture(scope="module")
def arm(table):
    return Arm(ArmConfig(), curves=arm_curves(table), valve_tau_s=0.0)


def test_reach_two_targets_within_5_mm(arm):
    model = SteadyMap.from_grid(arm, n_levels=4)  # 64 steady states
    targets = reachable_targets(arm, 2, np.random.default_rng(5))
    assert np.all(np.hypot(targets[:, 0], targets[:, 1]) > 5e-3)  # off the axis
    ctl = ReachController(arm, model, max_iter=6)
    arm.reset()
    for t in targets:
        r = ctl.reach(t)
        assert r.error_m < 5e-3
        assert np.linalg.norm(arm.tip_pos() - t) == pytest.approx(r.error_m, abs=1e-9)
        # the closed loop does not make the feedforward worse, and it converges
        assert r.error_m <= r.feedforward_error_m + 1e-9
        assert r.success


def test_steady_map_fits_its_samples(arm):
    u = np.array([[0, 0, 0], [50, 0, 0], [0, 50, 50], [20, 40, 10.0]])
    from hpam_robot.analysis.arm_workspace import steady_tips

    tips = steady_tips(arm, u)
    m = SteadyMap(u, tips, arm.p_kpa_max)
    np.testing.assert_allclose(m.predict(u), tips, atol=1e-9)
    with pytest.raises(ValueError, match="target_m"):
        m.inverse(np.zeros(2))
    with pytest.raises(ValueError, match="u_kpa"):
        shared_pressures(arm, [1.0, 2.0])


def test_workspace_png(arm, tmp_path):
    res = plot_workspace(tmp_path / "ws.png", arm.config, curves=arm.bank.curves, n_levels=2,
                         single_segment_levels=2)
    assert res["path"].stat().st_size > 10_000
    tips = res["tips_m"]
    assert tips.shape == (8, 3)
    # equal triples (0,0,0) and (50,50,50) stay on the axis; the latter is shorter
    u = res["u_kpa"]
    on_axis = np.all(u == u[:, :1], axis=1)
    assert np.all(np.hypot(tips[on_axis, 0], tips[on_axis, 1]) < 0.5e-3)
    assert tips[-1, 2] > tips[0, 2] + 5e-3
