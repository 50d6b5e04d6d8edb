"""Single world: steps/s of the in-engine muscles (hpam.muscle plugin) against bare mj_step on the
same body and the same trajectory.

For each robot (worm, arm): a random-pressure run (a new command every 100 steps) of the numpy
reference bank gives, step by step, the controls it writes to the bare model (muscle forces,
pad targets). Then, in alternating repetitions:

- "in-engine": ``mujoco.rollout`` of the plugin model with the pressure commands as controls;
- "bare": ``mujoco.rollout`` of the bare model (motors, position servos) with the recorded
  controls replayed: the same physics minus the muscles' work.

Both run the same C loop (rollout, one thread), so the ratio is the plugin's cost; the two
trajectories are also checked to be bit-identical. Medians of the repetitions; the load average
is printed with the table (the machine may be shared).

Run: ``.venv/bin/python benchmarks/bench_engine.py [--steps N] [--reps R]``.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import mujoco
import numpy as np
from mujoco import rollout

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hpam_robot.robots.arm import Arm
from hpam_robot.robots.worm import Worm

STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


def _state(m, d) -> np.ndarray:
    s = np.empty(mujoco.mj_stateSize(m, STATE))
    mujoco.mj_getState(m, d, s, STATE)
    return s


def trajectories(cls, n_steps: int, seed: int = 1):
    """(engine model, its controls (n, nu), bare model, its controls (n, nu)) of one run."""
    eng, ref = cls(), cls(actuation="numpy")
    rng = np.random.default_rng(seed)
    cmd = np.repeat(rng.uniform(0.0, eng.p_kpa_max, (n_steps // 100, eng.n_muscles)), 100, axis=0)
    ctrl_eng = np.zeros((cmd.shape[0], eng.model.nu))
    ctrl_eng[:, eng.bank.actuator_ids] = cmd
    ctrl_bare = np.empty((cmd.shape[0], ref.model.nu))
    for k in range(cmd.shape[0]):  # the bank writes the bare model's controls of every step
        if k % 100 == 0:
            ref.set_pressures(cmd[k])
        ref.step(1)
        ctrl_bare[k] = ref.data.ctrl
    # the bank applied ctrl_bare[k] in step k: replaying it reproduces the run (checked below)
    return eng, ctrl_eng, ref, ctrl_bare


def bench(name: str, cls, n_steps: int, reps: int) -> tuple:
    eng, ctrl_eng, ref, ctrl_bare = trajectories(cls, n_steps)
    m_e, m_b = eng.model, ref.model
    d_e, d_b = mujoco.MjData(m_e), mujoco.MjData(m_b)
    eng.reset()
    s_e = _state(m_e, eng.data)
    ref_b = cls(actuation="numpy")
    s_b = _state(m_b, ref_b.data)
    times = {"in-engine": [], "bare": []}
    out = {}
    for _ in range(reps):
        for label, m, d, s0, u in (("in-engine", m_e, d_e, s_e, ctrl_eng),
                                   ("bare", m_b, d_b, s_b, ctrl_bare)):
            t0 = time.perf_counter()
            st, _ = rollout.rollout(m, d, s0, u[None])
            times[label].append((time.perf_counter() - t0) / u.shape[0])
            out[label] = st[0]
    # same trajectory: qpos, qvel of every step (the engine state also holds the pressures)
    nq, nv = m_e.nq, m_e.nv
    same = np.array_equal(out["in-engine"][:, 1:1 + nq + nv], out["bare"][:, 1:1 + nq + nv])
    med = {k: float(np.median(v)) for k, v in times.items()}
    return name, med["bare"], med["in-engine"], same


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--steps", type=int, default=20_000, help="physics steps per repetition")
    ap.add_argument("--reps", type=int, default=7, help="alternating repetitions (>= 5)")
    args = ap.parse_args()
    if args.reps < 5 or args.steps < 100:
        raise SystemExit("--reps must be >= 5 and --steps >= 100")
    print("== Single world: in-engine muscles vs bare mj_step, same trajectory (mujoco.rollout, "
          f"1 thread), median of {args.reps} alternating repetitions of {args.steps} steps")
    print(f"load average at start: {os.getloadavg()[0]:.2f} (1 min), {os.cpu_count()} CPUs")
    print(f"{'robot':6} {'bare us/step':>13} {'engine us/step':>15} {'bare steps/s':>13} "
          f"{'engine steps/s':>15} {'ratio':>7} {'same traj.':>11}")
    for name, cls in (("worm", Worm), ("arm", Arm)):
        n, tb, te, same = bench(name, cls, args.steps, args.reps)
        print(f"{n:6} {tb * 1e6:13.2f} {te * 1e6:15.2f} {1 / tb:13.0f} {1 / te:15.0f} "
              f"{tb / te:7.3f} {same!s:>11}")
    print(f"load average at end: {os.getloadavg()[0]:.2f} (1 min)")
    print("ratio = engine steps/s / bare steps/s (target >= 0.95); 'same traj.': qpos and qvel "
          "of every step bit-identical")


if __name__ == "__main__":
    main()
