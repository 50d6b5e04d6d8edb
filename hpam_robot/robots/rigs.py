"""Single-muscle test rigs: one h-PAM between a fixed lid and a lid on a slide.

Used by the statics tests and benchmarks of the actuator layer:

- ``hold_eps``: the moving lid is pinned (a joint equality) at a given contraction, so the
  constraint force on its slide is the muscle force the bank applies;
- ``load_kg`` with ``vertical=True``: the moving lid hangs below the fixed one and carries a mass,
  so under pressure the muscle settles where its force equals the weight.

Same conventions as the worm (:mod:`.worm`): the muscle is the spatial tendon ``muscle`` (length
limited to [0, h_max]) with the motor actuator ``muscle``; the slide joint is ``slide`` (its
coordinate is the muscle's extension beyond h_max, m). SI units, design in mm.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from hpam_core import MuscleDesign

from .. import units
from ..actuation.bank import MuscleBank, MuscleCurves
from ._spec import SOLIMP, new_spec


def muscle_rig_spec(
    design: MuscleDesign,
    *,
    vertical: bool = False,
    load_kg: float = 0.0,
    lid_mass_kg: float = 0.01,
    damping_ns_per_m: float = 0.0,
    hold_eps: float | None = None,
    timestep_s: float = 1e-4,
    gravity: bool = True,
) -> mujoco.MjSpec:
    """An MjSpec of the rig (see the module docstring). ``load_kg`` is added to the moving lid;
    ``damping_ns_per_m`` damps its slide; ``hold_eps`` pins it at that contraction."""
    if not (math.isfinite(load_kg) and load_kg >= 0):
        raise ValueError(f"load_kg must be >= 0 kg, got {load_kg!r}")
    if not (math.isfinite(lid_mass_kg) and lid_mass_kg > 0):
        raise ValueError(f"lid_mass_kg must be > 0 kg, got {lid_mass_kg!r}")
    if hold_eps is not None and not (0.0 <= hold_eps < 1.0):
        raise ValueError(f"hold_eps must be in [0, 1), got {hold_eps!r}")
    r = units.mm_to_m(design.r_mm)
    h = units.mm_to_m(design.h_max_mm)
    t = 0.004
    tc = 2.0 * timestep_s
    axis = np.array([0.0, 0.0, -1.0]) if vertical else np.array([1.0, 0.0, 0.0])
    spec = new_spec("hpam_muscle_rig", timestep_s, [0.0, 0.0, -9.81] if gravity else [0.0] * 3)
    w = spec.worldbody
    w.add_site(name="fixed", pos=[0, 0, 0])
    body = w.add_body(name="lid", pos=list((h + 0.5 * t) * axis))
    body.add_joint(name="slide", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=list(axis),
                   damping=[damping_ns_per_m, 0, 0])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[r, r, 0.5 * t] if vertical else
                  [0.5 * t, r, r], mass=lid_mass_kg + load_kg, contype=0, conaffinity=0)
    body.add_site(name="moving", pos=list(-0.5 * t * axis))
    ten = spec.add_tendon(name="muscle", limited=True, range=[0.0, h], solref_limit=[tc, 1.0],
                          solimp_limit=SOLIMP)
    ten.wrap_site("fixed")
    ten.wrap_site("moving")
    act = spec.add_actuator(name="muscle", target="muscle", trntype=mujoco.mjtTrn.mjTRN_TENDON)
    act.gainprm = [1.0] + [0.0] * 9
    act.ctrllimited = False
    if hold_eps is not None:
        eq = spec.add_equality(name="hold", type=mujoco.mjtEq.mjEQ_JOINT, name1="slide")
        d = np.zeros(len(eq.data))
        d[0] = -hold_eps * h  # slide coordinate = extension beyond h_max
        eq.data = d
        eq.solref = [tc, 1.0]
        eq.solimp = SOLIMP
    return spec


class MuscleRig:
    """A compiled rig with its one-muscle bank (``valve_tau_s`` as in :class:`MuscleBank`)."""

    def __init__(self, design: MuscleDesign, curves: MuscleCurves, *, valve_tau_s: float = 0.02,
                 **spec_kw) -> None:
        self.spec = muscle_rig_spec(design, **spec_kw)
        self.model = self.spec.compile()
        self.data = mujoco.MjData(self.model)
        self.bank = MuscleBank(self.model, self.data, curves, ["muscle"], ["muscle"],
                               valve_tau_s=valve_tau_s)
        self.dof = self.model.joint("slide").dofadr[0]
        self.bank.reset(0.0)

    def holding_force_n(self) -> float:
        """Force (N) the constraints exert on the moving lid along the muscle, toward extension
        (equals the muscle force when the lid is held still)."""
        return float(self.data.qfrc_constraint[self.dof])


__all__ = ["MuscleRig", "muscle_rig_spec"]
