"""Logging cost (issue 7): a default worm run with a Rerun recording at 30 frames per simulated
second (meshes and fibers included) against the same run without, in one process.

Targets: <= 0.5 ms per recorded frame and <= 25 % of the run. The recorder streams: it writes
every simulated second inside the loop ('in-loop'), and the rest at close.

    python benchmarks/bench_recording.py [--duration 10]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from hpam_core import preset
from hpam_core.shapes import shape_table
from hpam_core.table import get_table
from hpam_robot.analysis.locomotion import simulate
from hpam_robot.control.gait import TravellingWave
from hpam_robot.recording import SimRecorder
from hpam_robot.robots.worm import Worm, WormConfig, worm_curves


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--duration", type=float, default=10.0, help="simulated s")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--repeat", type=int, default=2)
    args = ap.parse_args(argv)
    design = preset("table1-a60")
    cfg = WormConfig(design=design)
    curves = worm_curves(get_table(design), cfg)
    t0 = time.perf_counter()
    shape_table(design, curves.p_kpa_max)  # built once per process when logging is first asked
    t_shapes = time.perf_counter() - t0
    class Timed:
        """Wraps a recorder and accounts the time spent in it (in the loop and at close)."""

        def __init__(self, rec):
            self.rec, self.loop_s = rec, 0.0

        def maybe_frame(self, *a, **k):
            t = time.perf_counter()
            out = self.rec.maybe_frame(*a, **k)
            self.loop_s += time.perf_counter() - t
            return out

    rows = {}
    with tempfile.TemporaryDirectory() as tmp:
        for rep in range(args.repeat):
            for fibers in (None, False, True):
                worm = Worm(cfg, curves=curves)
                rec = None
                if fibers is not None:
                    rec = Timed(SimRecorder(Path(tmp) / f"run{fibers}.rrd", worm.model, worm.data,
                                            worm.bank, design, fps=args.fps, fibers=fibers))
                t0 = time.perf_counter()
                simulate(worm, TravellingWave(), args.duration, recorder=rec)
                t1 = time.perf_counter()
                frames = size = 0
                t_close = 0.0
                if rec is not None:
                    path = rec.rec.close()
                    frames = rec.rec.frames_written
                    t_close = time.perf_counter() - t1
                    size = path.stat().st_size
                wall = time.perf_counter() - t0
                rows.setdefault(fibers, []).append(
                    (wall, frames, size, rec.loop_s if rec else 0.0, t_close))
    med = {k: sorted(v, key=lambda r: r[0])[len(v) // 2] for k, v in rows.items()}
    base = med[None][0]
    print(f"worm: {cfg.n_muscles} muscles, {args.duration:g} s simulated at {args.fps:g} frames/s; "
          f"shape table built once in {t_shapes:.2f} s (only when logging); medians of "
          f"{args.repeat}")
    print(f"{'logging':>16} {'run s':>7} {'frames':>7} {'in-loop ms/fr':>13} {'close s':>8} "
          f"{'ms/frame':>9} {'of run':>7} {'wall diff':>9} {'MB':>6}")
    for fibers, (wall, frames, size, loop_s, t_close) in med.items():
        name = "off" if fibers is None else ("meshes + fibers" if fibers else "meshes only")
        cost = loop_s + t_close
        per = cost / frames * 1e3 if frames else 0.0
        print(f"{name:>16} {wall:>7.2f} {frames:>7} {1e3 * loop_s / max(frames, 1):>13.3f} "
              f"{t_close:>8.2f} {per:>9.3f} {cost / base:>6.1%} {(wall - base) / base:>8.1%} "
              f"{size / 1e6:>6.1f}")
    print("ms/frame = (time in the recorder during the run + writing the file) / frames; "
          "'wall diff' is the noisier whole-run difference on this shared machine")
    print("(targets: <= 0.5 ms per frame and <= 25 % of the run)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
