"""Cost of domain randomisation at reset (hpam_robot.envs.randomization): a reset with each
parameter drawn anew, against a plain reset of the same env, and against one 10 s worm episode.

Parameters of the robot's config (the worm's friction coefficients, pipe radius) and the valve
time constant rebuild the robot at reset (a new MjModel; a new pipe radius also resamples the
wall-contact curves); the arm's payload is set in place. Prints a table: median reset time over
``--resets`` resets (after one warm-up), its ratio to the plain reset, and the share of a default
episode (500 steps) it adds.

Run: ``.venv/bin/python benchmarks/bench_randomization.py [--resets 5]`` (about a minute).
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from hpam_robot.envs.arm_v0 import ArmEnv
from hpam_robot.envs.worm_v0 import WormEnv

CASES = [
    ("worm", None, WormEnv, {}),
    ("worm", "friction", WormEnv, {"friction": (0.45, 0.75)}),
    ("worm", "floor_friction", WormEnv, {"floor_friction": (0.45, 0.75)}),
    ("worm", "valve_tau_s", WormEnv, {"valve_tau_s": (0.035, 0.07)}),
    ("worm", "pipe_radius_m", WormEnv, {"pipe_radius_m": (0.0295, 0.0305)}),
    ("worm", "all four", WormEnv, {"friction": (0.45, 0.75), "floor_friction": (0.45, 0.75),
                                   "valve_tau_s": (0.035, 0.07),
                                   "pipe_radius_m": (0.0295, 0.0305)}),
    ("arm", None, ArmEnv, {}),
    ("arm", "payload_kg", ArmEnv, {"payload_kg": (0.0, 0.02)}),
    ("arm", "valve_tau_s", ArmEnv, {"valve_tau_s": (0.035, 0.07)}),
]


def reset_ms(env, k: int) -> float:
    env.reset(seed=0)  # warm-up (caches)
    t = []
    for _ in range(k):
        t0 = time.perf_counter()
        env.reset()
        t.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(t))


def step_ms(env, k: int = 50) -> float:
    env.reset(seed=0)
    a = np.zeros(env.action_space.shape, dtype=np.float32)
    t0 = time.perf_counter()
    for _ in range(k):
        env.step(a)
    return 1e3 * (time.perf_counter() - t0) / k


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--resets", type=int, default=5)
    args = ap.parse_args(argv)
    plain, step = {}, {}
    print(f"== Reset cost of domain randomisation (median of {args.resets} resets; "
          "episode = 500 steps worm, 100 steps arm)")
    print(f"{'env':5} {'randomised':16} {'rebuild':>8} {'reset ms':>9} {'x plain':>8} "
          f"{'% of episode':>13}")
    for name, param, cls, ranges in CASES:
        env = cls(randomize=ranges or None)
        ms = reset_ms(env, args.resets)
        if param is None:
            plain[name] = ms
            step[name] = step_ms(env)
        episode_ms = step[name] * (500 if name == "worm" else 100)
        rebuild = "-" if param is None else ("yes" if env.rebuilds > 0 else "no")
        print(f"{name:5} {param or '(none)':16} {rebuild:>8} {ms:9.1f} {ms / plain[name]:8.2f} "
              f"{100 * (ms - plain[name]) / episode_ms:12.2f}%")
        env.close()
    print(f"(one env step: worm {step['worm']:.1f} ms, arm {step['arm']:.1f} ms, zero action)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
