"""The evaluation of a run directory's policy beside its baselines, on fixed held-out seeds.

A run's ``config.json`` says what the policy sees and where it is judged (:class:`EvalSpec`,
:func:`spec_from_config`: the env id and keyword arguments, the clock features and the
incremental actions the policy was trained with, the episode length, the ranges of the
randomised evaluation). :func:`evaluate` runs each policy (``act(obs, info) -> action``) for one
episode per seed and condition:

- ``default``: the env's default physics;
- ``randomized``: every reset draws the physics from ``spec.randomize`` (the env's
  ``randomize=`` argument, :mod:`hpam_robot.envs.randomization`);
- one at a time (``one_at_a_time=True``): each randomised parameter at the low and at the high
  end of its range, the others nominal (``reset(options={"physics": {name: value}})``);
- variants (``with_variants=True``): the robot's parts that are no per-episode draw (the v2
  envs' pipe radius, valve size, tube length) at each end of their ranges (:func:`variants`).

:func:`episode_metrics` measures an episode from the env's info: the return; for a worm the
advance (mm), the speed (mm/s), the glide (mm moved with no muscle on the wall) and the gait's
commands (their dominant frequency, Hz, :func:`dominant_hz`, and mean, kPa); for an arm
the final tip error (mm) and success (< ``SUCCESS_MM``); and, where the env's info reports air
(cumulative normal litres, one of ``AIR_NL_KEYS``) the air used (NL, NL per metre crawled), and
where it reports the supply energy (J, one of ``ENERGY_J_KEYS``) the cost of transport
E / (m g d), m the model's total body mass. An env that reports neither gets ``nan`` ("n/a" in
the table). :func:`summarize` makes the table rows: mean +- std over the episodes of each group
(condition, policy; a sweep adds the setting and pools its training seeds).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from hpam_robot.analysis.air import cost_of_transport

__all__ = ["AIR_NL_KEYS", "ENERGY_J_KEYS", "EVAL_SEED0", "SUCCESS_MM", "Candidate", "EvalSpec",
           "dominant_hz", "episode_metrics", "evaluate", "format_table", "spec_from_config",
           "summarize", "variants"]

SUCCESS_MM = 5.0
EVAL_SEED0 = {"worm": 10_000, "arm": 20_000}
AIR_NL_KEYS = ("air_nl_episode",)
"""Info keys of the air used since the reset (normal litres, ANR), read in this order; without
one, the per-step ``AIR_STEP_NL_KEY`` is summed over the episode."""
AIR_STEP_NL_KEY = "air_nl"  # the v2 envs: the supply air drawn in the step (NL)
ENERGY_J_KEYS = ("supply_energy_j_episode", "supply_energy_j")
"""Info keys of the supply energy used since the reset (J), read in this order."""

# the randomised evaluation's ranges where a run's config gives none (those of the trainings of
# examples/train_worm.py and train_arm.py, which the committed runs were evaluated under)
DEFAULT_RANDOMIZE = {
    "hpam/Worm-v0": {"friction": (0.45, 0.75), "floor_friction": (0.45, 0.75),
                     "pipe_radius_m": (0.0295, 0.0305), "valve_tau_s": (0.035, 0.07)},
    "hpam/Worm-v1": {"friction": (0.45, 0.75), "floor_friction": (0.45, 0.75),
                     "pipe_radius_m": (0.0295, 0.0305), "valve_tau_s": (0.035, 0.07)},
    "hpam/Arm-v0": {"valve_tau_s": (0.035, 0.07), "payload_kg": (0.0, 0.02)},
    "hpam/Arm-v1": {"valve_tau_s": (0.035, 0.07), "payload_kg": (0.0, 0.02)},
    # v2 fills through the gas model (valve_tau_s is the first-order lag's, unused by default);
    # the worm's table is solved in its pipe, so another pipe radius is another table (minutes
    # to build): the pipe radius is left out of the per-episode draws
    "hpam/Arm-v2": {"payload_kg": (0.0, 0.02)},
    "hpam/Worm-v2": {"friction": (0.45, 0.75), "floor_friction": (0.45, 0.75)},
}


def robot_kind(env_id: str) -> str:
    """``"worm"`` or ``"arm"`` from an hpam env id; ValueError otherwise."""
    name = env_id.split("/")[-1].lower()
    for kind in ("worm", "arm"):
        if name.startswith(kind):
            return kind
    raise ValueError(f"env_id must be an hpam worm or arm env (hpam/Worm-vN, hpam/Arm-vN), got "
                     f"{env_id!r}")


@dataclass(frozen=True)
class EvalSpec:
    """What a policy sees and where it is evaluated.

    env_id, env_kwargs  the env (``gymnasium.make(env_id, **env_kwargs)``), its default physics
    clock_periods_s     periods (s) of the sin/cos clock appended to the observation
                        (:class:`~hpam_robot.learning.clock.ClockObservation`); () for none
    incremental_step    the incremental actions' step (:mod:`.incremental`); None: absolute
    max_episode_steps   episode length (env steps); None: the env's registered one
    randomize           {name: (lo, hi)} of the randomised evaluation; None or {}: none
    """

    env_id: str
    env_kwargs: dict = field(default_factory=dict)
    clock_periods_s: tuple = ()
    incremental_step: float | None = None
    max_episode_steps: int | None = None
    randomize: dict | None = None

    def __post_init__(self) -> None:
        robot_kind(self.env_id)
        object.__setattr__(self, "clock_periods_s", tuple(float(p) for p in self.clock_periods_s))
        if self.max_episode_steps is not None and (
                isinstance(self.max_episode_steps, bool) or int(self.max_episode_steps) < 1):
            raise ValueError(f"max_episode_steps must be an integer >= 1, got "
                             f"{self.max_episode_steps!r}")
        if "randomize" in self.env_kwargs:
            raise ValueError("env_kwargs: the evaluation's default physics takes no 'randomize' "
                             "(give the ranges as EvalSpec.randomize)")

    @property
    def kind(self) -> str:
        return robot_kind(self.env_id)

    def make_env(self, randomize: Mapping | None = None, max_episode_steps: int | None = None,
                 extra_kwargs: Mapping | None = None):
        """A fresh env with the policy's wrappers (clock, incremental actions); ``extra_kwargs``
        added to (or replacing) ``env_kwargs`` (a :func:`variants` condition)."""
        from hpam_robot.envs import make

        from .clock import ClockObservation
        from .incremental import IncrementalAction

        kw = dict(self.env_kwargs)
        kw.update(extra_kwargs or {})
        if randomize:
            kw["randomize"] = {k: tuple(v) for k, v in randomize.items()}
        steps = max_episode_steps or self.max_episode_steps
        if steps is not None:
            kw["max_episode_steps"] = int(steps)
        # the run's own env, an older version on purpose (the committed v0 policies are judged
        # on v0): made without Gymnasium's "out of date" warning (hpam_robot.envs.make)
        env = make(self.env_id, **kw)
        if self.clock_periods_s:
            env = ClockObservation(env, self.clock_periods_s)
        if self.incremental_step is not None:
            env = IncrementalAction(env, self.incremental_step)
        return env

    def to_dict(self) -> dict:
        return {"env_id": self.env_id, "env_kwargs": dict(self.env_kwargs),
                "clock_periods_s": list(self.clock_periods_s),
                "incremental_step": self.incremental_step,
                "max_episode_steps": self.max_episode_steps,
                "randomize": {k: list(v) for k, v in (self.randomize or {}).items()}}


def spec_from_config(cfg: Mapping) -> EvalSpec:
    """The :class:`EvalSpec` of a run's ``config.json``: its ``evaluation`` entry (written by
    today's training scripts, :meth:`EvalSpec.to_dict`) or, for older runs, the fields of
    ``examples/train_worm.py`` (``env_id``, ``eval_env_kwargs``, ``clock_periods_s``) and
    ``train_arm.py`` (``env_id``, ``env_kwargs``, ``incremental_step``)."""
    if not isinstance(cfg, Mapping):
        raise ValueError(f"config must be a JSON object, got {type(cfg).__name__}")
    if "evaluation" in cfg:
        e = cfg["evaluation"]
        if not isinstance(e, Mapping) or "env_id" not in e:
            raise ValueError("config: 'evaluation' must be an object with an 'env_id'")
        return EvalSpec(env_id=e["env_id"], env_kwargs=dict(e.get("env_kwargs") or {}),
                        clock_periods_s=tuple(e.get("clock_periods_s") or ()),
                        incremental_step=e.get("incremental_step"),
                        max_episode_steps=e.get("max_episode_steps"),
                        randomize=dict(e.get("randomize") or {}) or None)
    if "env_id" not in cfg:
        raise ValueError("config: neither an 'evaluation' entry nor an 'env_id'")
    env_id = cfg["env_id"]
    kw = dict(cfg.get("eval_env_kwargs", cfg.get("env_kwargs")) or {})
    kw.pop("randomize", None)  # the training's; the evaluation's default physics is nominal
    return EvalSpec(env_id=env_id, env_kwargs=kw,
                    clock_periods_s=tuple(cfg.get("clock_periods_s") or ()),
                    incremental_step=cfg.get("incremental_step"),
                    max_episode_steps=cfg.get("max_episode_steps"),
                    randomize=DEFAULT_RANDOMIZE.get(env_id))


@dataclass(frozen=True)
class Candidate:
    """A policy of the evaluation: ``act(obs, info) -> action`` and what it cost to make.

    budget_env_steps  env steps spent making it (training, a search; 0 for a hand-made one;
                      None if not counted in env steps)
    budget_note       the budget in words (e.g. "PPO 323112 env steps, 30 min")
    """

    name: str
    act: Callable
    budget_env_steps: int | None = None
    budget_note: str = ""


def dominant_hz(commands, dt_s: float) -> float:
    """The dominant frequency (Hz) of a gait's commands, ``commands`` (steps, muscles) at one
    row per ``dt_s``: the peak above 0 Hz of the power spectrum summed over the muscles, each
    with its mean removed (resolution 1 / (steps dt_s), at most the Nyquist 1 / (2 dt_s));
    ``nan`` for fewer than 4 steps or constant commands."""
    c = np.asarray(commands, dtype=float)
    if c.ndim == 1:
        c = c[:, None]
    if c.shape[0] < 4:
        return math.nan
    x = c - c.mean(axis=0)
    power = (np.abs(np.fft.rfft(x, axis=0)) ** 2).sum(axis=1)
    if not np.any(power[1:] > 1e-12 * max(float(np.sum(x * x)), 1e-300)):
        return math.nan
    f = np.fft.rfftfreq(c.shape[0], dt_s)
    return float(f[1 + int(np.argmax(power[1:]))])


def _first(info: Mapping, keys: Sequence[str]):
    for k in keys:
        if k in info:
            return float(np.sum(info[k]))
    return None


def episode_metrics(env, act: Callable, seed: int, options: Mapping | None = None) -> dict:
    """One episode of ``act(obs, info)`` from ``reset(seed=seed, options=options)``; its metrics
    (see the module docstring; ``nan`` where the env's info does not report a quantity)."""
    obs, info = env.reset(seed=seed, options=dict(options) if options else None)
    u = env.unwrapped
    kind = "worm" if "x_centroid_m" in info else "arm"
    x0, t0 = info.get("x_centroid_m"), float(info["time_s"])
    air0, e0 = _first(info, AIR_NL_KEYS), _first(info, ENERGY_J_KEYS)
    ret, steps, glide, free, done = 0.0, 0, 0.0, True, False
    commands = []
    air_steps = None if air0 is not None or AIR_STEP_NL_KEY not in info else 0.0
    while not done:
        obs, r, term, trunc, info = env.step(act(obs, info))
        ret += float(r)
        steps += 1
        if air_steps is not None:
            air_steps += float(info[AIR_STEP_NL_KEY])
        if kind == "worm":
            if "command_kpa" in info:
                commands.append(np.array(info["command_kpa"], dtype=float))
            free_now = float(np.max(info["wall_force_n"])) < 1.0
            if free and free_now:
                glide += 1000.0 * abs(float(info["x_velocity_m_s"])) * u.dt
            free = free_now
        done = bool(term or trunc)
    dur = float(info["time_s"]) - t0
    out = {"seed": int(seed), "return": ret, "steps": steps, "duration_s": dur,
           "failure": str(info.get("termination_reason", "")),
           "advance_mm": math.nan, "speed_mm_s": math.nan, "glide_mm": math.nan,
           "final_error_mm": math.nan, "success": math.nan, "air_nl": math.nan,
           "air_nl_per_m": math.nan, "energy_j": math.nan, "cost_of_transport": math.nan,
           "command_hz": math.nan, "command_kpa_mean": math.nan}
    air1, e1 = _first(info, AIR_NL_KEYS), _first(info, ENERGY_J_KEYS)
    if air0 is not None and air1 is not None:
        out["air_nl"] = air1 - air0
    elif air_steps is not None:
        out["air_nl"] = air_steps
    if e0 is not None and e1 is not None:
        out["energy_j"] = e1 - e0
    if kind == "worm":
        adv_m = float(info["x_centroid_m"]) - float(x0)
        out.update(advance_mm=1000.0 * adv_m, speed_mm_s=1000.0 * adv_m / dur if dur > 0
                   else math.nan, glide_mm=glide)
        if commands:
            out.update(command_hz=dominant_hz(commands, u.dt),
                       command_kpa_mean=float(np.mean(commands)))
        if adv_m > 0:
            out["air_nl_per_m"] = out["air_nl"] / adv_m
            out["cost_of_transport"] = cost_of_transport(out["energy_j"],
                                                         float(np.sum(u.model.body_mass)), adv_m)
    else:
        err = 1000.0 * float(info["distance_m"])
        out.update(final_error_mm=err, success=float(err < SUCCESS_MM))
    return out


def conditions(spec: EvalSpec, *, randomized: bool = True, one_at_a_time: bool = False):
    """The evaluation's conditions: ``(label, randomize ranges or None, reset options or None)``."""
    out = [("default", None, None)]
    ranges = spec.randomize or {}
    if randomized and ranges:
        out.append(("randomized", ranges, None))
    if one_at_a_time:
        for name in sorted(ranges):
            lo, hi = ranges[name]
            for end, v in (("lo", lo), ("hi", hi)):
                out.append((f"{name} {end} ({v:g})", None, {"physics": {name: float(v)}}))
    return out


def variants(spec: EvalSpec) -> list[tuple[str, dict]]:
    """The robot's parts one at a time at the ends of their ranges, beyond the per-episode draws
    of ``spec.randomize``: ``(label, env kwargs)`` for :meth:`EvalSpec.make_env`.

    - ``hpam/Worm-v2``: the pipe radius 30 +- 1.5 mm (each another confined table, built once and
      cached), the valve's size (its sonic conductance C x 0.5 and x 2: the CKD M3GA1's 0.99
      dm^3/(s bar) halved and doubled) and the supply tube's length (0.5 and 2 m instead of 1 m),
      each a :func:`~hpam_robot.envs.worm_v2.v2_config` with that change;
    - ``hpam/Arm-v2``: the valve's C x 0.5 and x 2 and the tube's length (0.5 and 2 m), each a
      gas model :func:`~hpam_robot.robots.arm_parts.v2_gas` of the changed line;
    - other envs: none (their parameters are all in ``randomize``)."""
    if spec.env_id == "hpam/Worm-v2":
        from hpam_robot.envs.worm_v2 import v2_config
        from hpam_robot.robots.worm_parts import V2_LINE

        n = int(spec.env_kwargs.get("n_segments", 6))
        changes = [("pipe radius 28.5 mm", {"pipe_radius_m": 0.0285}),
                   ("pipe radius 31.5 mm", {"pipe_radius_m": 0.0315}),
                   ("valve C x 0.5", {"line": V2_LINE.with_(conductance_scale=0.5)}),
                   ("valve C x 2", {"line": V2_LINE.with_(conductance_scale=2.0)}),
                   ("tube 0.5 m", {"line": V2_LINE.with_(tube_length_m=0.5)}),
                   ("tube 2 m", {"line": V2_LINE.with_(tube_length_m=2.0)})]
        return [(label, {"worm_config": v2_config(n_muscles=n, **c)}) for label, c in changes]
    if spec.env_id == "hpam/Arm-v2":
        from hpam_robot.robots.arm_parts import ARM_V2_LINE, v2_gas

        lines = [("valve C x 0.5", ARM_V2_LINE.with_(conductance_scale=0.5)),
                 ("valve C x 2", ARM_V2_LINE.with_(conductance_scale=2.0)),
                 ("tube 0.5 m", ARM_V2_LINE.with_(tube_length_m=0.5)),
                 ("tube 2 m", ARM_V2_LINE.with_(tube_length_m=2.0))]
        return [(label, {"gas": v2_gas(line)}) for label, line in lines]
    return []


def evaluate(spec: EvalSpec, candidates: Sequence[Candidate], seeds: Sequence[int], *,
             randomized: bool = True, one_at_a_time: bool = False,
             max_episode_steps: int | None = None, with_variants: bool = False,
             variant_seeds: int | None = None, log=lambda *a, **k: None) -> list[dict]:
    """Every candidate on every seed under every condition (:func:`conditions`, and with
    ``with_variants`` the :func:`variants` on the first ``variant_seeds`` seeds, all if None):
    one record per episode (:func:`episode_metrics` with ``condition``, ``policy``,
    ``budget_env_steps``, ``budget_note``). The same seeds give the same episodes under every
    candidate (the env's starting state and, randomised, its physics are drawn from the seed)."""
    if not seeds:
        raise ValueError("seeds must hold at least one seed")
    todo = [(label, ranges, options, None, seeds) for label, ranges, options in
            conditions(spec, randomized=randomized, one_at_a_time=one_at_a_time)]
    if with_variants:
        vs = list(seeds)[:variant_seeds] if variant_seeds else list(seeds)
        todo += [(label, None, None, kw, vs) for label, kw in variants(spec)]
    records = []
    for label, ranges, options, extra, seeds_c in todo:
        for c in candidates:
            try:
                env = spec.make_env(ranges, max_episode_steps, extra)
            except ValueError as e:  # a variant the model refuses (the stability guard)
                if extra is None:
                    raise
                log(f"  {label:>24}  refused: {e}", flush=True)
                records += [_refused(label, c, int(s), e) for s in seeds_c]
                continue
            try:
                for s in seeds_c:
                    rec = episode_metrics(env, c.act, int(s), options)
                    rec.update(condition=label, policy=c.name,
                               budget_env_steps=c.budget_env_steps, budget_note=c.budget_note)
                    records.append(rec)
            finally:
                env.close()
            log(f"  {label:>24}  {c.name:<32} return "
                f"{np.mean([r['return'] for r in records[-len(seeds_c):]]):9.2f}", flush=True)
    return records


def _refused(label: str, c: Candidate, seed: int, err: Exception) -> dict:
    """The record of an episode the env refused to build (metrics nan, the refusal as its
    failure)."""
    rec = {k: math.nan for k in ("return", "duration_s", "advance_mm", "speed_mm_s", "glide_mm",
                                 "final_error_mm", "success", "air_nl", "air_nl_per_m",
                                 "energy_j", "cost_of_transport", "command_hz",
                                 "command_kpa_mean")}
    rec.update(seed=seed, steps=0, failure=f"refused: {str(err).split(';')[0][:160]}",
               condition=label, policy=c.name, budget_env_steps=c.budget_env_steps,
               budget_note=c.budget_note)
    return rec


def _ms(values) -> tuple[float, float]:
    v = np.asarray(list(values), dtype=float)
    v = v[~np.isnan(v)]  # nan: not reported
    if v.size == 0:
        return math.nan, math.nan
    return float(v.mean()), float(v.std())


def summarize(records: Sequence[dict], keys: Sequence[str] = ("condition", "policy")) -> list:
    """One row (dict) per group of ``keys``, in first-seen order: episodes, the budget, mean and
    std of the return, speed, air and cost of transport, glide, success rate and final error
    (median, p90, max), failures (episodes that terminated on a physical failure)."""
    groups: dict[tuple, list] = {}
    for r in records:
        groups.setdefault(tuple(r[k] for k in keys), []).append(r)
    rows = []
    for key, rs in groups.items():
        row = dict(zip(keys, key, strict=True))
        row["episodes"] = len(rs)
        budgets = {r.get("budget_env_steps") for r in rs}
        row["budget_env_steps"] = budgets.pop() if len(budgets) == 1 else "varies"
        row["budget_note"] = rs[0].get("budget_note", "")
        for name in ("return", "speed_mm_s", "air_nl", "air_nl_per_m", "cost_of_transport",
                     "glide_mm", "final_error_mm", "command_hz", "command_kpa_mean"):
            row[name + "_mean"], row[name + "_std"] = _ms(r.get(name, math.nan) for r in rs)
        e = np.asarray([r["final_error_mm"] for r in rs], dtype=float)
        ok = e[np.isfinite(e)]
        row["success"] = float(np.mean(ok < SUCCESS_MM)) if ok.size else math.nan
        row["final_error_median_mm"] = float(np.median(ok)) if ok.size else math.nan
        row["final_error_p90_mm"] = float(np.percentile(ok, 90)) if ok.size else math.nan
        row["final_error_max_mm"] = float(ok.max()) if ok.size else math.nan
        row["failures"] = sum(1 for r in rs if r["failure"])
        rows.append(row)
    return rows


def _pm(row, name, digits=1) -> str:
    m, s = row[name + "_mean"], row[name + "_std"]
    return "n/a" if math.isnan(m) else f"{m:.{digits}f} +- {s:.{digits}f}"


def _g(v, fmt="{:.3g}") -> str:
    return "n/a" if isinstance(v, float) and math.isnan(v) else fmt.format(v)


def format_table(rows: Sequence[dict], kind: str, keys: Sequence[str] = ("condition", "policy")):
    """``(columns, cells)`` of the Markdown table of :func:`summarize`'s rows for a worm or an
    arm (cells are strings)."""
    if kind == "worm":
        cols = [*keys, "budget (env steps)", "episodes", "return", "speed mm/s", "air NL/m",
                "cost of transport", "gait Hz", "mean command kPa", "glide mm", "failures"]
        cells = [[*(str(r[k]) for k in keys), _budget(r), str(r["episodes"]), _pm(r, "return"),
                  _pm(r, "speed_mm_s"), _pm(r, "air_nl_per_m", 2),
                  _pm(r, "cost_of_transport", 2), _pm(r, "command_hz", 2),
                  _pm(r, "command_kpa_mean"), _pm(r, "glide_mm"), str(r["failures"])]
                 for r in rows]
    else:
        cols = [*keys, "budget (env steps)", "episodes", f"success < {SUCCESS_MM:g} mm",
                "error mm", "median mm", "p90 mm", "max mm", "air NL/reach", "return",
                "failures"]
        cells = [[*(str(r[k]) for k in keys), _budget(r), str(r["episodes"]),
                  _g(r["success"], "{:.0%}"), _pm(r, "final_error_mm", 2),
                  _g(r["final_error_median_mm"], "{:.2f}"), _g(r["final_error_p90_mm"], "{:.2f}"),
                  _g(r["final_error_max_mm"], "{:.2f}"), _pm(r, "air_nl", 3), _pm(r, "return"),
                  str(r["failures"])] for r in rows]
    return cols, cells


def _budget(row) -> str:
    b = row["budget_env_steps"]
    s = "n/a" if b is None else str(b)
    return f"{s} ({row['budget_note']})" if row.get("budget_note") else s
