"""examples/eval_policy.py on a run directory made here: a tiny deterministic MLP policy saved as
plain arrays, evaluated without torch or stable-baselines3 (both hidden from the import system),
beside the hand-made and the CEM-tuned travelling waves; the table's numbers are checked against
episodes rerun in this test."""

import csv
import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hpam_robot  # noqa: F401
from hpam_robot.control.gait import TravellingWave
from hpam_robot.learning.baselines import HAND_MADE, gait_policy
from hpam_robot.learning.clock import ClockObservation
from hpam_robot.learning.evaluation import episode_metrics, spec_from_config, summarize
from hpam_robot.learning.normalization import ObsNormalization, save_normalization
from hpam_robot.learning.policy import MLPPolicy, save_policy_npz

ROOT = Path(__file__).resolve().parents[3]
HIDE = ("import runpy, sys; sys.modules['stable_baselines3'] = None; sys.modules['torch'] = None; "
        "sys.argv = sys.argv[1:]; runpy.run_path(sys.argv[0], run_name='__main__')")
STEPS = 8
N = 2  # muscles: observation 5 n + 2 = 12, and the clock's sin, cos


def _policy():
    rng = np.random.default_rng(0)
    d = 5 * N + 2 + 2
    norm = ObsNormalization(rng.standard_normal(d) * 0.01, rng.random(d) + 0.1, 100.0, 0.0, 1.0,
                            100.0, 10.0, 10.0, 0.99, 1e-8)
    return MLPPolicy((rng.standard_normal((8, d)), rng.standard_normal((N, 8))),
                     (rng.standard_normal(8), rng.standard_normal(N)), "tanh", "clip",
                     -np.ones(N), np.ones(N), norm)


def _run_dir(tmp_path):
    run = tmp_path / "stub-run"
    run.mkdir()
    pol = _policy()
    save_policy_npz(run / "policy.npz", pol)
    save_normalization(run / "policy.vecnormalize.json", pol.normalization)
    (run / "config.json").write_text(json.dumps({
        "algo": "stub", "seeds": {"eval": [5, 6, 7]},
        "evaluation": {"env_id": "hpam/Worm-v0", "env_kwargs": {"n_segments": N},
                       "clock_periods_s": [1.0], "max_episode_steps": STEPS,
                       "randomize": {"friction": [0.3, 0.4]}}}))
    (run / "timing.json").write_text(json.dumps({"env_steps": 123, "wall_s": 60.0}))
    return run, pol


def _read(path):
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def test_eval_policy_table_from_a_stub_policy_without_torch(tmp_path):
    run, pol = _run_dir(tmp_path)
    p = subprocess.run([sys.executable, "-c", HIDE, str(ROOT / "examples" / "eval_policy.py"),
                        str(run), "--seeds", "2", "--cem-budget-steps", str(2 * STEPS + 1),
                        "--cem-population", "2"],
                       capture_output=True, text=True, timeout=300, cwd=ROOT, check=False)
    assert p.returncode == 0, p.stderr
    out = run / "evaluation"
    rows = {(r["condition"], r["policy"]): r for r in _read(out / "table.csv")}
    names = ["stub (stub-run)", "TravellingWave (hand-made)", "TravellingWave (CEM-tuned)"]
    assert set(rows) == {(c, n) for c in ("default", "randomized") for n in names}
    assert [rows[("default", n)]["budget_env_steps"] for n in names] == ["123", "0",
                                                                         str(2 * STEPS)]
    md = (out / "table.md").read_text()
    assert "| default | stub (stub-run) | 123 (stub, 123 env steps, 1 min) | 2 |" in md
    assert "n/a" in md  # Worm-v0 reports no air: air use and cost of transport are n/a

    # the episodes, rerun here: the same returns to the last bit (csv holds repr of the floats)
    eps = _read(out / "episodes.csv")
    cem = json.loads((out / "baselines.json").read_text())["cem"]
    acts = {names[0]: pol.act, names[1]: gait_policy(HAND_MADE, N, 50.0),
            names[2]: gait_policy(TravellingWave(**cem["gait"]), N, 50.0)}
    for name, act in acts.items():
        for seed in (5, 6):
            env = ClockObservation(gym.make("hpam/Worm-v0", n_segments=N,
                                            max_episode_steps=STEPS), (1.0,))
            want = episode_metrics(env, act, seed)
            env.close()
            got = next(e for e in eps if e["policy"] == name and e["seed"] == str(seed)
                       and e["condition"] == "default")
            assert float(got["return"]) == want["return"], (name, seed)
            assert float(got["speed_mm_s"]) == want["speed_mm_s"]
        r = rows[("default", name)]
        ret = [float(e["return"]) for e in eps if e["policy"] == name
               and e["condition"] == "default"]
        assert float(r["return_mean"]) == pytest.approx(np.mean(ret), rel=1e-12)
        assert float(r["return_std"]) == pytest.approx(np.std(ret), rel=1e-12, abs=1e-12)
    # the randomised condition draws other physics: other returns for the same seeds
    for name in names:
        assert rows[("randomized", name)]["return_mean"] != rows[("default", name)]["return_mean"]

    # a second run reuses the tuned gait (same env, budget and seed): no new search
    p2 = subprocess.run([sys.executable, "-c", HIDE, str(ROOT / "examples" / "eval_policy.py"),
                         str(run), "--seeds", "1", "--no-randomized", "--cem-budget-steps",
                         str(2 * STEPS + 1), "--cem-population", "2"],
                        capture_output=True, text=True, timeout=300, cwd=ROOT, check=False)
    assert p2.returncode == 0, p2.stderr
    assert "CEM gait search" not in p2.stdout and "CEM gait search" in p.stdout
    assert json.loads((out / "baselines.json").read_text())["cem"] == cem


def test_hpam_eval_is_the_same_command(tmp_path, capsys):
    from hpam_core.cli import main

    run, _ = _run_dir(tmp_path)
    assert main(["eval", str(run), "--seeds", "1", "--no-randomized", "--cem-budget-steps",
                 "0", "--out", str(tmp_path / "ev")]) == 0
    rows = {r["policy"]: r for r in _read(tmp_path / "ev" / "table.csv")}
    assert set(rows) == {"stub (stub-run)", "TravellingWave (hand-made)"}
    with pytest.raises(SystemExit) as e:  # a usage error, as argparse reports one
        main(["eval", "--seeds", "1"])  # neither a run nor --env
    assert e.value.code == 2
    assert "give a run directory or --env" in capsys.readouterr().err


def test_a_run_without_plain_array_policy_is_refused(tmp_path):
    run = tmp_path / "old"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"env_id": "hpam/Worm-v0"}))
    (run / "policy.vecnormalize.pkl").write_bytes(b"not loaded")
    p = subprocess.run([sys.executable, "-c", HIDE, str(ROOT / "examples" / "eval_policy.py"),
                        str(run), "--cem-budget-steps", "0"],
                       capture_output=True, text=True, timeout=120, cwd=ROOT, check=False)
    assert p.returncode == 2
    assert "no policy.npz" in p.stderr


def test_a_policy_of_another_env_is_refused(tmp_path):
    run, _ = _run_dir(tmp_path)
    cfg = json.loads((run / "config.json").read_text())
    cfg["evaluation"]["env_kwargs"]["n_segments"] = 3  # 17 + 2 observations, not 14
    (run / "config.json").write_text(json.dumps(cfg))
    p = subprocess.run([sys.executable, "-c", HIDE, str(ROOT / "examples" / "eval_policy.py"),
                        str(run), "--cem-budget-steps", "0"],
                       capture_output=True, text=True, timeout=120, cwd=ROOT, check=False)
    assert p.returncode == 2
    assert "maps 14 observations to 2 actions" in p.stderr and "(19,)" in p.stderr


def test_spec_from_the_legacy_configs():
    cfg = json.loads((ROOT / "benchmarks/results/rl/bench-worm/config.json").read_text())
    s = spec_from_config(cfg)
    assert (s.env_id, s.env_kwargs, s.clock_periods_s, s.max_episode_steps) == (
        "hpam/Worm-v0", {"n_segments": 6}, (1.0,), 500)
    assert s.randomize["pipe_radius_m"] == (0.0295, 0.0305)
    arm = spec_from_config({"env_id": "hpam/Arm-v1", "incremental_step": 0.1,
                            "env_kwargs": {"n_segments": 4, "randomize": {"payload_kg": [0, 1]}}})
    assert arm.env_kwargs == {"n_segments": 4} and arm.incremental_step == 0.1
    with pytest.raises(ValueError, match="hpam worm or arm"):
        spec_from_config({"env_id": "CartPole-v1"})


def test_summarize_groups_and_counts_failures():
    recs = [{"condition": "c", "policy": p, "return": r, "speed_mm_s": 1.0, "air_nl": np.nan,
             "air_nl_per_m": np.nan, "cost_of_transport": np.nan, "glide_mm": 0.0,
             "final_error_mm": np.nan, "failure": f, "budget_env_steps": 5}
            for p, r, f in (("a", 1.0, ""), ("a", 3.0, "lid_speed"), ("b", 2.0, ""))]
    rows = summarize(recs)
    assert [(r["policy"], r["episodes"], r["return_mean"], r["return_std"], r["failures"])
            for r in rows] == [("a", 2, 2.0, 1.0, 1), ("b", 1, 2.0, 0.0, 0)]
    assert np.isnan(rows[0]["air_nl_per_m_mean"])


class _AirWorm:
    """A stand-in worm env: 1 mm per step forward, 0.25 NL of air and 2 J per step."""

    class _Model:
        body_mass = np.array([0.0, 1.5, 0.5])  # kg: 2 kg in all

    def __init__(self, cumulative: bool):
        self.cumulative, self.unwrapped, self.dt = cumulative, self, 0.02
        self.model = self._Model()

    def _info(self):
        info = {"time_s": self.k * self.dt, "x_centroid_m": 1e-3 * self.k,
                "x_velocity_m_s": 0.05, "wall_force_n": np.array([5.0]),
                "termination_reason": "", "supply_energy_j_episode": 2.0 * self.k}
        if self.cumulative:
            info["air_nl_episode"] = 0.25 * self.k
        else:
            info["air_nl"] = 0.25 if self.k else 0.0
        return info

    def reset(self, seed=None, options=None):
        self.k = 0
        return np.zeros(1), self._info()

    def step(self, action):
        self.k += 1
        return np.zeros(1), 1.0, False, self.k == 4, self._info()


@pytest.mark.parametrize("cumulative", [True, False])
def test_air_and_cost_of_transport_from_the_info(cumulative):
    m = episode_metrics(_AirWorm(cumulative), lambda obs, info: None, 0)
    assert m["advance_mm"] == pytest.approx(4.0) and m["speed_mm_s"] == pytest.approx(50.0)
    assert m["air_nl"] == pytest.approx(1.0)  # 4 steps x 0.25 NL
    assert m["air_nl_per_m"] == pytest.approx(1.0 / 4e-3)
    assert m["energy_j"] == pytest.approx(8.0)
    assert m["cost_of_transport"] == pytest.approx(8.0 / (2.0 * 9.81 * 4e-3))


def test_dominant_hz_of_a_travelling_wave():
    """A 6-muscle square travelling wave of period 0.4 s (lag 1/6), 500 steps of 0.02 s: 2.5 Hz
    (a bin of the 0.1 Hz grid); the peak moves with the period; constant commands have none."""
    from hpam_robot.control.gait import TravellingWave
    from hpam_robot.learning.evaluation import dominant_hz

    t = 0.02 * np.arange(1, 501)
    for period, hz in ((0.4, 2.5), (1.0, 1.0), (0.2, 5.0)):
        g = TravellingWave(period_s=period, phase_lag=1 / 6, duty=1 / 3, pressure_kpa=50.0)
        c = np.array([g.command_kpa(ti, 6) for ti in t])
        assert dominant_hz(c, 0.02) == pytest.approx(hz, abs=1e-9)
    assert np.isnan(dominant_hz(np.full((500, 6), 20.0), 0.02))
    assert np.isnan(dominant_hz(np.zeros((3, 6)), 0.02))


def test_variants_change_one_part_each():
    """Worm-v2's variants are the v2 config with one field changed (pipe radius by 1.5 mm, the
    line's valve C or tube length); Arm-v2's are gas models of the changed line, and the
    evaluation runs them: the smaller valve draws less air in the first steps of a fill."""
    from dataclasses import fields

    from hpam_robot.envs.worm_v2 import v2_config
    from hpam_robot.learning.evaluation import Candidate, EvalSpec, evaluate, variants
    from hpam_robot.robots.arm_parts import v2_gas

    base = v2_config(n_muscles=2)
    vs = variants(EvalSpec("hpam/Worm-v2", {"n_segments": 2}))
    assert [v[0] for v in vs] == ["pipe radius 28.5 mm", "pipe radius 31.5 mm", "valve C x 0.5",
                                  "valve C x 2", "tube 0.5 m", "tube 2 m"]
    for label, kw in vs:
        cfg = kw["worm_config"]
        diff = {f.name for f in fields(cfg) if f.name != "sources"
                and getattr(cfg, f.name) != getattr(base, f.name)}
        assert diff == ({"pipe_radius_m"} if label.startswith("pipe") else {"line", "gas"}), label
    assert vs[0][1]["worm_config"].pipe_radius_m == pytest.approx(base.pipe_radius_m - 1.5e-3)
    assert vs[3][1]["worm_config"].line.conductance_scale == 2.0
    assert vs[5][1]["worm_config"].line.tube_length_m == 2.0
    assert variants(EvalSpec("hpam/Worm-v0")) == []

    spec = EvalSpec("hpam/Arm-v2", {"n_segments": 1}, max_episode_steps=3)
    arm = variants(spec)
    assert [v[0] for v in arm] == ["valve C x 0.5", "valve C x 2", "tube 0.5 m", "tube 2 m"]
    assert arm[0][1]["gas"] != v2_gas()
    full = Candidate("full", lambda obs, info: np.ones(3, dtype=np.float32))
    recs = evaluate(spec, [full], [20000, 20001], randomized=False, with_variants=True,
                    variant_seeds=1)
    by = {r["condition"]: r for r in recs if r["seed"] == 20000}
    assert set(by) == {"default", *(v[0] for v in arm)}
    assert sum(r["condition"] == "valve C x 2" for r in recs) == 1  # variant_seeds
    assert by["valve C x 0.5"]["air_nl"] < by["default"]["air_nl"] < by["valve C x 2"]["air_nl"]


def test_hpam_eval_of_a_checkpoint(tmp_path):
    """--stem checkpoints/policy_<steps>: that policy, its budget the checkpoint's env steps and
    the wall time of the training's last episode by then (curve.csv), its own output dir."""
    from hpam_core.cli import main

    run, pol = _run_dir(tmp_path)
    (run / "checkpoints").mkdir()
    other = MLPPolicy(tuple(-w for w in pol.weights), pol.biases, pol.activation, pol.output,
                      pol.action_low, pol.action_high, pol.normalization)
    save_policy_npz(run / "checkpoints" / "policy_60.npz", other)
    save_normalization(run / "checkpoints" / "policy_60.vecnormalize.json", pol.normalization)
    (run / "curve.csv").write_text("env_steps,wall_s,env_time_s,return,length\n"
                                   "40,30.0,20.0,1.0,8\n56,90.0,60.0,1.0,8\n64,120.0,80.0,1.0,8\n")
    assert main(["eval", str(run), "--seeds", "1", "--no-randomized", "--no-baselines",
                 "--stem", "checkpoints/policy_60"]) == 0
    rows = _read(run / "evaluation-policy_60" / "table.csv")
    assert [(r["policy"], r["budget_env_steps"]) for r in rows] == [
        ("stub (stub-run, policy_60)", "60")]
    assert "stub checkpoint, 60 env steps, 1.5 min" in rows[0]["budget_note"]
    env = ClockObservation(gym.make("hpam/Worm-v0", n_segments=N, max_episode_steps=STEPS),
                           (1.0,))
    want = episode_metrics(env, other.act, 5)
    env.close()
    assert float(rows[0]["return_mean"]) == want["return"]
    assert want["return"] != episode_metrics(
        ClockObservation(gym.make("hpam/Worm-v0", n_segments=N, max_episode_steps=STEPS),
                         (1.0,)), pol.act, 5)["return"]


def test_hpam_eval_of_an_arm_run_beside_the_reach_controller(tmp_path):
    """An arm run's table has the policy's and the ReachController's rows (episodes.csv holds
    both, the controller's gait columns empty)."""
    from hpam_core.cli import main

    rng = np.random.default_rng(1)
    d, m = 16 * 1 + 9, 3  # Arm-v2 with one segment: 25 observations, 3 muscles
    pol = MLPPolicy((rng.standard_normal((8, d)), rng.standard_normal((m, 8))),
                    (np.zeros(8), np.zeros(m)), "tanh", "tanh", -np.ones(m), np.ones(m))
    run = tmp_path / "arm-run"
    run.mkdir()
    save_policy_npz(run / "policy.npz", pol)
    (run / "config.json").write_text(json.dumps({
        "algo": "stub", "evaluation": {"env_id": "hpam/Arm-v2", "env_kwargs": {"n_segments": 1},
                                       "max_episode_steps": 2}}))
    assert main(["eval", str(run), "--seeds", "2", "--no-randomized", "--reach-levels",
                 "2"]) == 0
    rows = {r["policy"]: r for r in _read(run / "evaluation" / "table.csv")}
    assert set(rows) == {"stub (arm-run)", "ReachController"}
    assert 0.0 <= float(rows["ReachController"]["success"]) <= 1.0
    eps = _read(run / "evaluation" / "episodes.csv")
    assert sorted(e["policy"] for e in eps) == ["ReachController"] * 2 + ["stub (arm-run)"] * 2
    assert all(e["command_hz"] == "nan" for e in eps)


def test_a_variant_the_model_refuses_is_a_refused_row(monkeypatch):
    """A variant whose env the stability guard refuses gives one failed record per seed
    ('refused: ...', metrics nan) and the evaluation goes on; the table counts the failures."""
    from hpam_robot.learning import evaluation as ev

    spec = ev.EvalSpec("hpam/Arm-v2", {"n_segments": 1}, max_episode_steps=2)
    monkeypatch.setattr(ev, "variants", lambda s: [("dt 10 ms", {"timestep_s": 0.01})])
    c = ev.Candidate("zero", lambda obs, info: np.zeros(3, dtype=np.float32), 0)
    recs = ev.evaluate(spec, [c], [20000, 20001], randomized=False, with_variants=True)
    bad = [r for r in recs if r["condition"] == "dt 10 ms"]
    assert len(bad) == 2 and all(r["failure"].startswith("refused: ") for r in bad)
    assert all(np.isnan(r["final_error_mm"]) for r in bad)
    rows = {r["condition"]: r for r in ev.summarize(recs)}
    assert rows["dt 10 ms"]["failures"] == 2 and rows["default"]["failures"] == 0
    with pytest.raises(ValueError):  # the default condition still raises
        ev.evaluate(ev.EvalSpec("hpam/Arm-v2", {"n_segments": 1, "timestep_s": 0.01}), [c],
                    [1], randomized=False)
