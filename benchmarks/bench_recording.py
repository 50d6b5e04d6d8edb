"""Logging cost (issues 7 and 16): a default worm run with a Rerun recording at 30 frames per
simulated second (meshes and fibers included) against the same run without, in one process.

Targets: <= 0.5 ms per recorded frame and <= 25 % of the run. The recorder streams: it sends
and writes every simulated second inside the loop, and the rest at close.

What is counted (the machine is shared, so CPU time, not wall time, and the best of repeats):

- ``main``: CPU time of the simulating thread inside the recorder (its calls in the loop and
  ``close``): copying the state, computing shapes, converting and sending the columns;
- ``rerun thr``: CPU time of every other thread of the process (Rerun's batcher, encoder and
  file writer), the recorded run's minus the unrecorded run's: work the recording costs even
  though it does not block the loop;
- ``CPU ms/fr`` = (main + rerun thr) / frames, and ``of run`` that CPU time over the CPU time
  of the unrecorded run;
- ``wall ms/fr``: wall time the loop spends inside the recorder (noisy under load; it includes
  waiting for the file at each write);
- ``open ms``: main-thread CPU time of making the recorder (the static scene, the blueprint),
  once per recording, not in the per-frame figures.

    python benchmarks/bench_recording.py [--duration 10] [--repeat 3]
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

from hpam_core import preset
from hpam_core.drawing.shapes import shape_table
from hpam_core.table import get_table
from hpam_robot.analysis.locomotion import simulate
from hpam_robot.control.gait import TravellingWave
from hpam_robot.recording import SimRecorder
from hpam_robot.robots.worm import Worm, WormConfig, worm_curves


class Timed:
    """Wraps a recorder and accounts the main thread's CPU and wall time spent in it."""

    def __init__(self, rec):
        self.rec, self.cpu_s, self.wall_s = rec, 0.0, 0.0

    def _timed(self, f, *a, **k):
        c, w = time.thread_time(), time.perf_counter()
        try:
            return f(*a, **k)
        finally:
            self.cpu_s += time.thread_time() - c
            self.wall_s += time.perf_counter() - w

    def maybe_frame(self, *a, **k):
        return self._timed(self.rec.maybe_frame, *a, **k)

    def close(self):
        return self._timed(self.rec.close)


def run_once(cfg, curves, design, duration_s, fps, fibers, path):
    """One run; returns (process CPU s, other threads' CPU s, frames, main CPU s in the
    recorder, wall s in the recorder, file bytes, main CPU s to make the recorder)."""
    worm = Worm(cfg, curves=curves)
    p0, m0 = time.process_time(), time.thread_time()
    rec = None
    if fibers is not None:
        rec = Timed(SimRecorder(path, worm.model, worm.data, worm.bank, design, fps=fps,
                                fibers=fibers))
    opened = time.thread_time() - m0
    simulate(worm, TravellingWave(), duration_s, recorder=rec)
    frames = size = 0
    if rec is not None:
        rec.close()
        frames, size = rec.rec.frames_written, path.stat().st_size
    # process CPU counts every thread, also those that ended (Rerun's, at close)
    proc, main = time.process_time() - p0, time.thread_time() - m0
    return (proc, proc - main, frames, rec.cpu_s if rec else 0.0, rec.wall_s if rec else 0.0,
            size, opened)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    design = preset("table1-a60")
    cfg = WormConfig(design=design)
    curves = worm_curves(get_table(design), cfg)
    t0 = time.perf_counter()
    shape_table(design, curves.p_kpa_max)  # built once per process when logging is first asked
    t_shapes = time.perf_counter() - t0
    runs: dict = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeat):
            for fibers in (None, False, True):
                runs.setdefault(fibers, []).append(run_once(
                    cfg, curves, design, args.duration, args.fps, fibers,
                    Path(tmp) / f"run{fibers}-{rep}.rrd"))
    off = min(runs[None], key=lambda r: r[0])
    base_cpu, base_other = off[0], min(r[1] for r in runs[None])
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"worm: {cfg.n_muscles} muscles, {args.duration:g} s simulated at {args.fps:g} frames/s; "
          f"shape table built once in {t_shapes:.2f} s (only when logging); best of "
          f"{args.repeat} (CPU time); load average {load:.1f} on {os.cpu_count()} CPUs")
    print(f"{'logging':>16} {'run CPU s':>9} {'frames':>7} {'main ms/fr':>10} "
          f"{'rerun thr':>9} {'CPU ms/fr':>9} {'of run':>7} {'wall ms/fr':>10} {'MB':>6} "
          f"{'open ms':>7}")
    print(f"{'off':>16} {base_cpu:>9.2f} {0:>7} {'':>10} {'':>9} {'':>9} {'':>7} {'':>10} "
          f"{0:>6.1f}")
    for fibers in (False, True):
        def cost(r):
            return r[3] + max(r[1] - base_other, 0.0)
        proc, other, frames, main_s, wall_s, size, opened = min(runs[fibers], key=cost)
        name = "meshes + fibers" if fibers else "meshes only"
        thr = max(other - base_other, 0.0)
        print(f"{name:>16} {proc:>9.2f} {frames:>7} {1e3 * main_s / frames:>10.3f} "
              f"{1e3 * thr / frames:>9.3f} {1e3 * (main_s + thr) / frames:>9.3f} "
              f"{(main_s + thr) / base_cpu:>6.1%} {1e3 * wall_s / frames:>10.3f} "
              f"{size / 1e6:>6.1f} {1e3 * opened:>7.1f}")
    print("CPU ms/fr = (main thread in the recorder + Rerun's threads) / frames; 'of run' = that "
          "over the unrecorded run's CPU time")
    print("(targets: <= 0.5 ms per frame and <= 25 % of the run)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
