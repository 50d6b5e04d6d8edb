"""Every muscle type of hpam_core.muscles drops into the worm and the arm by config: the model
takes its geometry and the muscles pull with its force."""

import functools

import numpy as np
import pytest

from hpam_core.muscles import (
    ChouHannafordMuscle,
    McKibbenDesign,
    StraightFiberMuscle,
    mckibben_muscle,
)
from hpam_robot.actuation.bank import CurveResolution
from hpam_robot.robots.arm import Arm, ArmConfig
from hpam_robot.robots.worm import Worm, WormConfig

TYPES = {  # name -> (muscle, a timestep the stability guard accepts)
    # no rubber: F ~ eps^-1/2 down to the curves' eps_floor, 1.6e6 N/m at 100 kPa on the worm
    "straight-fiber": (lambda: StraightFiberMuscle(r_mm=25.0, h_max_mm=50.0), 1e-5),
    "chou-hannaford": (lambda: ChouHannafordMuscle(r_mm=25.0, h_max_mm=50.0), 5e-5),
    # coarse (15 meridian nodes, 3 x 9 table nodes: ~1 s to build); 8e5 N/m near eps = 0
    "mckibben": (functools.cache(lambda: mckibben_muscle(McKibbenDesign(n_nodes=15), n_p=3,
                                                         n_s=9)), 2e-5),
}
ROBOTS = {"worm": (Worm, WormConfig, {"n_muscles": 3}), "arm": (Arm, ArmConfig, {"n_segments": 2})}


@pytest.mark.parametrize("kind", sorted(ROBOTS))
@pytest.mark.parametrize("name", sorted(TYPES))
def test_muscle_type_runs_in_the_robot(kind, name):
    make, dt = TYPES[name]
    muscle = make()
    cls, cfg, base = ROBOTS[kind]
    r = cls(cfg(**base, design=muscle, timestep_s=dt), valve_tau_s=0.0)
    assert r.config.r_mm == muscle.r_mm and r.config.h_max_mm == muscle.h_max_mm
    np.testing.assert_allclose(r.model.tendon_range[r.bank.tendon_ids, 1], 0.050, rtol=1e-12)
    p = np.linspace(10.0, 40.0, r.n_muscles)
    r.set_pressures(p)
    r.step(round(0.02 / dt))
    eps = np.maximum(r.bank.eps, CurveResolution().eps_floor)
    F = muscle.lookup(eps, p)[0]
    assert np.all(r.bank.force_n > 0.0) and np.all(np.isfinite(r.data.qpos))
    # the bank's bilinear resample of the type's curves: close to the type's own force
    np.testing.assert_allclose(r.bank.force_n, F, rtol=2e-2)
    # the muscles contracted (they pull the lids together)
    assert np.all(r.bank.eps > 0.0)
