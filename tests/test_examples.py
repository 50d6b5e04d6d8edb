"""The README's examples run as a user runs them (``.venv/bin/python examples/NAME.py``), here
with tiny settings (a fraction of a simulated second, one generation), so an API change that
breaks one is caught: each exits 0 and prints its result line (about 15 s in all)."""

import importlib.util
import os
import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
STUB = Path(__file__).resolve().parent / "robot" / "learning" / "stub_trainer.py"  # no torch

# example, arguments, what its last lines say, the file it writes
CASES = [
    ("arm_env_reach.py", ["--segments", "1", "--generations", "1", "--population", "4",
                          "--elite", "2", "--envs", "2", "--seconds", "0.2", "--sync"],
     "CEM pressures (kPa", None),
    ("arm_reach.py", ["--levels", "2", "--targets", "1"], "max final error", None),
    ("arm_workspace.py", ["ws.png", "--levels", "2"], "wrote ws.png", "ws.png"),
    ("eval_policy.py", ["--env", "hpam/Worm-v0", "--seeds", "1", "--max-steps", "3",
                        "--no-randomized", "--cem-budget-steps", "0", "--out", "ev"],
     "| default | TravellingWave (hand-made) |", "ev/table.md"),
    ("train_sweep.py", ["--setting", f"s={STUB} --hidden 2", "--seeds", "0", "--engine",
                        "serial", "--eval-seeds", "1", "--no-baselines", "--out", "sw"],
     "| s | default | stub (seeds pooled) |", "sw/table.md"),
    ("worm_baseline.py", ["--seconds", "0.2", "--segments", "2"], "return ", None),
    ("worm_gait.py", ["--duration", "0.2", "--out", "traj.npz"], "trajectory (21 samples)",
     "traj.npz"),
    ("worm_search.py", ["--generations", "1", "--population", "4", "--elite", "2", "--envs",
                        "2", "--sync", "--seconds", "0.2", "--segments", "2"],
     "search beats the baseline:", None),
]


def _run(script, args, cwd):
    env = {**os.environ, "HPAM_CACHE_DIR": str(cwd / "cache"), "MPLBACKEND": "Agg"}
    return subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=300, check=False)


def test_every_example_is_covered():
    # the rl extra: train_*.py in tests/robot/learning/test_train_scripts.py, worm_ppo.py below
    rl = {"train_worm.py", "train_arm.py", "worm_ppo.py"}
    assert {p.name for p in EXAMPLES.glob("*.py")} == {c[0] for c in CASES} | rl


@pytest.mark.parametrize("script, args, says, writes", CASES, ids=[c[0] for c in CASES])
def test_example_runs(script, args, says, writes, tmp_path):
    r = _run(script, args, tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    assert says in r.stdout, r.stdout[-2000:]
    # an example makes the newest env, or an older one on purpose through hpam_robot.envs.make:
    # on main worm_search, arm_env_reach and eval_policy printed Gymnasium's "out of date"
    assert "out of date" not in r.stderr, r.stderr[-2000:]
    if writes is not None:
        assert (tmp_path / writes).stat().st_size > 0


def test_worm_ppo_without_the_rl_extra_prints_the_install_command(tmp_path):
    if importlib.util.find_spec("stable_baselines3") is not None:
        pytest.skip("the rl extra is installed: worm_ppo would train")
    r = _run("worm_ppo.py", ["--timesteps", "10"], tmp_path)
    assert r.returncode == 2
    assert "pip install" in r.stdout + r.stderr
