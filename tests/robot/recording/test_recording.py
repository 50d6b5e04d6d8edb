"""Rerun recordings of a worm run: written atomically, read back with RrdReader, values exact."""

import numpy as np
import pytest

from hpam_robot.control.gait import TravellingWave
from hpam_robot.recording import SimRecorder
from hpam_robot.robots.worm import Worm, WormConfig


def _series(chunks, path):
    vals, times = [], []
    for c in chunks:
        if str(c.entity_path) == path:
            rb = c.to_record_batch()
            vals += [v[0] for v in rb.column("Scalars:scalars").to_pylist()]
            times += list(rb.column("sim_time").to_numpy().astype("int64"))
    order = np.argsort(times)
    return np.asarray(vals)[order]


def test_worm_recording_round_trip(tmp_path, worm_curves, design):
    from rerun.chunk import RrdReader

    worm = Worm(WormConfig(design=design), curves=worm_curves)
    gait = TravellingWave(period_s=0.2)
    path = tmp_path / "worm.rrd"
    rec = SimRecorder(path, worm.model, worm.data, worm.bank, design, fps=100.0)
    forces = []
    for _ in range(30):  # 0.3 s at 10 ms control periods
        worm.bank.set_command(gait.command_kpa(worm.time_s, worm.n))
        worm.bank.step(100)
        if rec.maybe_frame(worm.bank.command_kpa, reward=float(worm.centroid_x())):
            forces.append(worm.bank.force_n)
    assert not path.exists()  # nothing half-written before close
    rec.close()
    assert path.is_file() and not list(tmp_path.glob("*.part"))
    chunks = list(RrdReader(str(path)).stream().to_chunks())
    paths = {str(c.entity_path) for c in chunks}
    for p in ("/world/muscles/surface", "/world/muscles/fibers", "/world/static/type6",
              "/muscles/0/force_n", "/muscles/5/pressure_kpa", "/actions/0", "/reward",
              "/world/frames/lid0", "/world/frames/lid6"):
        assert p in paths, p
    F = np.asarray(forces)
    assert F.shape[0] >= 25 and np.any(F > 0)
    for k in range(worm.n):
        np.testing.assert_array_equal(_series(chunks, f"/muscles/{k}/force_n"), F[:, k])


def test_abort_leaves_nothing_and_bad_fps(tmp_path, worm_curves, design):
    worm = Worm(WormConfig(design=design), curves=worm_curves)
    with pytest.raises(ValueError, match="fps"):
        SimRecorder(tmp_path / "x.rrd", worm.model, worm.data, worm.bank, design, fps=0.0)
    with pytest.raises(KeyError):
        with SimRecorder(tmp_path / "y.rrd", worm.model, worm.data, worm.bank, design) as rec:
            rec.frame()
            raise KeyError("stop")
    assert not list(tmp_path.iterdir())


def test_logging_off_builds_no_shapes(monkeypatch, worm_curves, design):
    # a run without a recorder must never compute a shape
    import hpam_core.shapes as shapes

    def boom(*a, **k):
        raise AssertionError("shapes computed without a recorder")

    monkeypatch.setattr(shapes.ShapeTable, "build", boom)
    from hpam_robot.analysis.locomotion import simulate

    worm = Worm(WormConfig(design=design), curves=worm_curves)
    simulate(worm, TravellingWave(), 0.05)


def test_gym_wrapper_records_actions_and_rewards(tmp_path):
    import gymnasium as gym
    from rerun.chunk import RrdReader

    import hpam_robot  # noqa: F401 (registers the envs)
    from hpam_robot.recording import RecordRerun

    env = RecordRerun(gym.make("hpam/Worm-v0"), tmp_path / "ep.rrd", fps=200.0)
    env.reset(seed=0)
    rewards = []
    for _ in range(5):
        _, r, *_ = env.step(env.action_space.sample() * 0 + 0.5)
        rewards.append(r)
    env.close()
    assert env.paths == [tmp_path / "ep.rrd"]
    chunks = list(RrdReader(str(env.paths[0])).stream().to_chunks())
    np.testing.assert_allclose(_series(chunks, "/reward"), rewards)
    assert "/actions/0" in {str(c.entity_path) for c in chunks}
