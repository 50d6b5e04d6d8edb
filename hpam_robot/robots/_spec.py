"""What every scene builder shares: the simulation options of an MjSpec, and writing its MJCF."""

from __future__ import annotations

from pathlib import Path

import mujoco

from hpam_core.infra.atomic import atomic_write

from ..actuation.plugin import xml_full_precision

SOLIMP = [0.99, 0.999, 1e-4, 0.5, 2.0]
"""solimp of the robots' stiff constraints (fiber limits, contacts, equalities): impedance 0.99
-> 0.999 over a 0.1 mm transition, so they act as nearly hard constraints."""


def new_spec(name: str, timestep_s: float, gravity) -> mujoco.MjSpec:
    """An empty MjSpec with the robots' options: explicit Euler (forces are computed outside the
    integrator, and Euler conserves momentum with spatial tendons), energy computed (for the
    stability figures), autolimits, a 640 x 480 offscreen buffer."""
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.option.timestep = timestep_s
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_EULER
    spec.option.gravity = list(gravity)
    spec.option.enableflags |= mujoco.mjtEnableBit.mjENBL_ENERGY
    spec.compiler.autolimits = True
    spec.visual.global_.offwidth = 640
    spec.visual.global_.offheight = 480
    return spec


def write_spec(spec: mujoco.MjSpec, path: str | Path) -> Path:
    """Compile ``spec`` (so the file is known to load) and write its MJCF atomically (the
    in-engine muscles' curves with all their digits)."""
    path = Path(path)
    spec.compile()
    with atomic_write(path) as f:
        f.write(xml_full_precision(spec, spec.to_xml()).encode())
    return path
