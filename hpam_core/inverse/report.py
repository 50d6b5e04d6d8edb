"""What ``hpam design`` writes beside its report.

- ``design-report.json`` / ``design-report.txt``: the targets and limits, whether any design
  meets them (if none does, it says so and gives the nearest within the limits: the best worst
  target margin), the ranked
  candidates with their verified values and margins, and the solves it took;
- ``winner-table.npz``: the winner's force table (:class:`hpam_core.table.ForceTable`, up to the
  problem's ``p_kpa_max``);
- ``winner-config.json``: the winner as a robot configuration, read by
  ``hpam_robot.robots.config_file.load_config(path, "worm" | "arm")``. Besides the design it
  holds the robot fields that depend on the muscle's size, scaled with r from the defaults of
  the Table 1 muscle (r = 25 mm): the worm's pipe radius 1.2 r, the arm's muscle offset 1.6 r
  and plate radius 2.6 r; and ``"table": "winner-table.npz"`` when the table is written, so that
  loading the config uses that table instead of building it again (3.3 s for the Table 1 muscle).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..infra.atomic import atomic_target
from .search import DesignSearch

CONFIG_FORMAT = "hpam-robot-config"
CONFIG_VERSION = 1
TABLE1_R_MM = 25.0
# robot fields of the defaults (WormConfig, ArmConfig) for the r = 25 mm muscle, per mm of r
WORM_PIPE_RADIUS_PER_R = 0.030 / TABLE1_R_MM  # m per mm: 1.2 r
ARM_OFFSET_PER_R = 0.040 / TABLE1_R_MM  # m per mm: 1.6 r
ARM_PLATE_RADIUS_PER_R = 0.065 / TABLE1_R_MM  # m per mm: 2.6 r


def robot_config(design, table: str | None = None) -> dict:
    """The JSON robot configuration of a design (see the module docstring); ``table``: the
    design's force table file, relative to the config's directory."""
    r = design.r_mm
    out = {
        "format": CONFIG_FORMAT,
        "version": CONFIG_VERSION,
        "design": design.to_dict(),
        "worm": {"pipe_radius_m": round(WORM_PIPE_RADIUS_PER_R * r, 9)},
        "arm": {"muscle_offset_m": round(ARM_OFFSET_PER_R * r, 9),
                "plate_radius_m": round(ARM_PLATE_RADIUS_PER_R * r, 9)},
    }
    if table is not None:
        out["table"] = str(table)
    return out


def _fmt_design(d) -> str:
    return (f"r = {d.r_mm:.3f} mm, h_max = {d.h_max_mm:.3f} mm (h/r {d.h_max_mm / d.r_mm:.3f}), "
            f"alpha = {d.alpha_deg:.2f} deg, t = {d.t_mm:.3f} mm, {d.n_fibers} fibers of "
            f"{d.fiber_diameter_mm:.4f} mm")


def report_dict(s: DesignSearch) -> dict:
    labels = s.problem.labels
    return {
        "met": s.met,
        "summary": summary(s),
        "problem": s.problem.to_dict(),
        "targets": list(labels[:-1]),
        "limits": [labels[-1]],  # the radius limit (its margin is the last of each candidate's)
        "solves": s.solves,
        "coarse": {"designs": s.coarse_designs, "solves": s.coarse_solves,
                   "best_worst_margin": s.coarse_best},
        "seconds": s.seconds,
        "candidates": [
            {"rank": k + 1, "meets": c.meets, "within_limits": c.within_limits,
             "worst_margin": c.worst,
             "margins": dict(zip(labels, c.margins.tolist())),
             "values": dict(zip(labels, c.values.tolist())),
             "design": c.design.to_dict(), "design_hash": c.design.design_hash(),
             "coarse_worst_margin": c.start_margin, "solves": c.solves,
             "sensitivities": c.sensitivities, "iterations": c.iterations,
             "optimizer": c.message}
            for k, c in enumerate(s.candidates)],
    }


def summary(s: DesignSearch) -> str:
    b = s.best
    if s.met:
        return (f"met: {_fmt_design(b.design)} meets every target with a worst margin of "
                f"{100 * b.worst:.2f} % ({s.solves} solves)")
    if not b.within_limits:
        return (f"no design found within the limits (r_max {b.values[-1]:.4g} mm > "
                f"{s.problem.limits.r_max_mm:g} mm at best: {_fmt_design(b.design)}; "
                f"{s.solves} solves)")
    worst = s.problem.labels[int(np.argmin(b.margins[:-1]))]
    return (f"no design within the limits meets the targets; the nearest, "
            f"{_fmt_design(b.design)}, misses '{worst}' by {-100 * b.worst:.2f} % "
            f"({s.solves} solves)")


def report_text(s: DesignSearch) -> str:
    lines = [summary(s), "", "targets:"]
    lines += [f"  {lab}" for lab in s.problem.labels[:-1]]  # the last: the radius limit
    lim = s.problem.limits
    lines += ["", (f"limits: r_max <= {lim.r_max_mm:g} mm (lids and bulge), h_max in "
                  f"[{lim.h_min_mm:g}, {lim.h_max_mm:g}] mm, r >= {lim.r_min_mm:g} mm, "
                  f"p <= {lim.p_kpa_max:g} kPa, alpha in {list(lim.alpha_deg)} deg, t in "
                  f"{list(lim.t_mm)} mm, fiber d in {list(lim.fiber_diameter_mm)} mm, fibers "
                  f"{list(lim.n_fibers)}"),
              (f"coarse map: {s.coarse_designs} designs, {s.coarse_solves} solves, best worst "
              f"margin {100 * s.coarse_best:.2f} %"),
              f"total: {s.solves} solves in {s.seconds:.1f} s", "", ("ranked (verified by direct "
              "solve):")]
    for k, c in enumerate(s.candidates):
        verdict = "MEETS" if c.meets else "misses" if c.within_limits else "outside limits"
        lines.append(f"{k + 1}. {verdict}  worst margin "
                     f"{100 * c.worst:+.2f} %  {_fmt_design(c.design)}")
        for lab, v, m in zip(s.problem.labels, c.values, c.margins):
            lines.append(f"     {lab:<44s} achieved {v:10.4g}  margin {100 * m:+7.2f} %")
        lines.append(f"     coarse start {100 * c.start_margin:+.2f} % -> refined, "
                     f"{c.iterations} SLSQP iterations, {c.solves} solves, {c.sensitivities} "
                     f"sensitivity evaluations ({c.message})")
    return "\n".join(lines)


def write_report(s: DesignSearch, out_dir, *, table: bool = True, executor=None,
                 table_resolution: dict | None = None) -> dict[str, Path]:
    """Write the files of the module docstring into ``out_dir``; returns name -> path."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {}
    if table:  # first: the config points at it
        from ..table import ForceTable

        res = {"p_kpa_max": s.problem.limits.p_kpa_max, **(table_resolution or {})}
        t = ForceTable.build(s.best.design, executor=executor, **res)
        paths["table"] = t.save(out / "winner-table.npz")
    config = robot_config(s.best.design, table="winner-table.npz" if table else None)
    files = {"report_json": ("design-report.json", json.dumps(report_dict(s), indent=1)),
             "report_txt": ("design-report.txt", report_text(s) + "\n"),
             "config": ("winner-config.json", json.dumps(config, indent=1))}
    for key, (name, text) in files.items():
        with atomic_target(out / name) as tmp:
            tmp.write_text(text)
        paths[key] = out / name
    return paths


__all__ = ["report_dict", "report_text", "robot_config", "summary", "write_report"]
