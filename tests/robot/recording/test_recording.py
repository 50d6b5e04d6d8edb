"""Rerun recordings of robot runs: streamed to the file, named from the model, read back with
RrdReader, values exact."""

import signal
import subprocess
import sys
import warnings

import numpy as np
import pytest

from hpam_robot.control.gait import TravellingWave
from hpam_robot.recording import SimRecorder
from hpam_robot.robots.worm import Worm, WormConfig


def read_chunks(path):
    from rerun.chunk import RrdReader

    with warnings.catch_warnings():  # a file still being written has no footer yet
        warnings.simplefilter("ignore")
        return list(RrdReader(str(path)).stream().to_chunks())


def column(chunks, entity: str, name: str):
    """Times (s, sorted) and values of one component of one entity on ``sim_time``."""
    rows = []
    for c in chunks:
        if str(c.entity_path) != entity:
            continue
        rb = c.to_record_batch()
        if name in rb.schema.names and "sim_time" in rb.schema.names:
            t = rb.column("sim_time").to_numpy().astype("int64") / 1e9
            rows += zip(t, rb.column(name).to_pylist())
    rows.sort(key=lambda r: r[0])
    return np.array([r[0] for r in rows]), [r[1] for r in rows]


def frame_poses(chunks, frame: str):
    """Times (s) and poses (translation (T, 3), quaternion xyzw (T, 4)) of one named frame,
    from the rows of ``/world/frames`` whose child frame it is (parent: the world)."""
    rows = []
    for c in chunks:
        if str(c.entity_path) != "/world/frames":
            continue
        rb = c.to_record_batch()
        t = rb.column("sim_time").to_numpy().astype("int64") / 1e9
        child = rb.column("Transform3D:child_frame").to_pylist()
        parent = rb.column("Transform3D:parent_frame").to_pylist()
        tr = rb.column("Transform3D:translation").to_pylist()
        q = rb.column("Transform3D:quaternion").to_pylist()
        for k in range(len(t)):
            if child[k] == [frame]:
                assert parent[k] == ["tf#/world"]
                rows.append((t[k], tr[k][0], q[k][0]))
    rows.sort(key=lambda r: r[0])
    return (np.array([r[0] for r in rows]), np.array([r[1] for r in rows]),
            np.array([r[2] for r in rows]))


def rotate(q_xyzw: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Vectors v (..., 3) turned by unit quaternions (..., 4) xyzw."""
    u, w = q_xyzw[..., :3], q_xyzw[..., 3:]
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def static_value(chunks, entity: str, name: str):
    for c in chunks:
        if str(c.entity_path) == entity:
            rb = c.to_record_batch()
            if name in rb.schema.names:
                return rb.column(name).to_pylist()[0]
    raise KeyError(f"{entity} {name}")


def run(worm, rec, n_steps: int, gait=None):
    """Steps of 10 ms, offering the recorder a frame after each; returns what was drawn."""
    gait = gait or TravellingWave(period_s=0.2)
    seen = {"F": [], "lid0": [], "site": [], "geom_xpos": []}
    lid0 = worm.model.body("lid0").id
    for _ in range(n_steps):
        worm.bank.set_command(gait.command_kpa(worm.time_s, worm.n))
        worm.bank.step(100)
        if rec.maybe_frame(worm.bank.command_kpa):
            seen["F"].append(worm.bank.force_n)
            seen["lid0"].append(worm.data.xpos[lid0].copy())
            seen["site"].append(worm.data.site_xpos[rec._sites[0, :]].copy())
            seen["geom_xpos"].append(worm.data.geom_xpos.copy())
    return {k: np.asarray(v) for k, v in seen.items()}


def test_worm_recording_is_named_from_the_model_and_exact(tmp_path, worm_curves, design):
    worm = Worm(WormConfig(design=design), curves=worm_curves)
    path = tmp_path / "worm.rrd"
    rec = SimRecorder(path, worm.model, worm.data, worm.bank, design, fps=100.0)
    seen = run(worm, rec, 30)  # 0.3 s
    rec.close()
    chunks = read_chunks(path)
    paths = {str(c.entity_path) for c in chunks}
    for p in ("/world/bodies/lid0", "/world/bodies/lid0/lid0", "/world/bodies/pad0_0/pad0_0",
              "/world/bodies/pipe0/wall0_0", "/world/muscles/muscle0",
              "/world/muscles/muscle0/surface", "/world/muscles/muscle5/fibers",
              "/muscles/force_n", "/muscles/pressure_kpa", "/muscles/command_kpa",
              "/muscles/eps", "/actions"):
        assert p in paths, p
    assert not [p for p in paths if "type" in p]  # no MuJoCo type numbers as names
    # scalars: one series per muscle, exact
    t, F = column(chunks, "/muscles/force_n", "Scalars:scalars")
    assert len(F) == len(seen["F"]) >= 25
    np.testing.assert_array_equal(np.asarray(F), seen["F"])
    assert np.all(np.diff(t) > 0)
    # the fibers' stress of every frame: the lid balance of its force and pressure (the
    # shipped table records no fiber stresses)
    from hpam_robot.actuation.fibers import lid_balance_stress_mpa

    _, S = column(chunks, "/muscles/fiber_stress_mpa", "Scalars:scalars")
    _, P = column(chunks, "/muscles/pressure_kpa", "Scalars:scalars")
    np.testing.assert_allclose(np.asarray(S), lid_balance_stress_mpa(
        design, np.asarray(F), np.clip(np.asarray(P), 0.0, worm.p_kpa_max)), rtol=1e-12)
    assert np.max(S) > 0.0
    # geometry in its body's frame: each moving body is the named frame body/<name>, its
    # geoms placed in it; the frame's pose per frame (on /world/frames) puts every geom where
    # MuJoCo has it
    _, tr, _ = frame_poses(chunks, "body/lid0")
    np.testing.assert_allclose(tr, seen["lid0"], atol=1e-6)
    m = worm.model
    for body, geom, centres in (("lid0", "lid0", "Cylinders3D:centers"),
                                ("pad3_2", "pad3_2", "Ellipsoids3D:centers")):
        entity = f"/world/bodies/{body}/{geom}"
        assert static_value(chunks, entity, "CoordinateFrame:frame") == [f"body/{body}"]
        local = np.asarray(static_value(chunks, entity, centres)[0])
        np.testing.assert_allclose(local, m.geom_pos[m.geom(geom).id], atol=1e-7)
        t, tr, q = frame_poses(chunks, f"body/{body}")
        assert len(t) == len(seen["F"])
        world = tr + rotate(q, local)
        np.testing.assert_allclose(world, seen["geom_xpos"][:, m.geom(geom).id], atol=2e-6)
    # each muscle is the frame tendon/<name>: origin at its tendon's first site, z along it
    _, org, q = frame_poses(chunks, "tendon/muscle0")
    np.testing.assert_allclose(org, seen["site"][:, 0], atol=1e-6)
    axis = seen["site"][:, 1] - seen["site"][:, 0]
    z = rotate(q, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(z, axis / np.linalg.norm(axis, axis=1)[:, None], atol=1e-6)
    surface = "/world/muscles/muscle0/surface"
    assert static_value(chunks, surface, "CoordinateFrame:frame") == ["tendon/muscle0"]
    # the surface is one sector per frame, drawn turned about z by its instance poses: turned,
    # the sectors make the whole revolved meridian (the MuJoCo tendon's length at the top)
    _, verts = column(chunks, surface, "Mesh3D:vertex_positions")
    _, normals = column(chunks, surface, "Mesh3D:vertex_normals")
    turns = np.asarray(static_value(chunks, surface, "InstancePoses3D:quaternions"))
    assert turns.shape == (rec.n_around, 4)
    v0 = np.asarray(verts[0]).reshape(-1, 2, 3)  # rings x (first, second meridian)
    n0 = np.asarray(normals[0]).reshape(-1, 2, 3)
    r = np.hypot(v0[..., 0], v0[..., 1])
    assert np.allclose(r[0], design.r_mm * 1e-3, rtol=1e-6)  # in metres, the lid's radius
    assert v0[:, :, 2].min() == 0.0
    np.testing.assert_allclose(v0[-1, 0, 2], np.linalg.norm(axis[0]), rtol=1e-6)
    for k in range(rec.n_around):  # instance k's second meridian is instance k+1's first
        np.testing.assert_allclose(rotate(turns[k], v0[:, 1]),
                                   rotate(turns[(k + 1) % rec.n_around], v0[:, 0]), atol=1e-7)
        np.testing.assert_allclose(rotate(turns[k], n0[:, 1]),
                                   rotate(turns[(k + 1) % rec.n_around], n0[:, 0]), atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(n0, axis=-1), 1.0, atol=1e-6)
    mid = len(v0) // 2  # at the waist the normal points out of the axis
    assert np.dot(n0[mid, 0, :2], v0[mid, 0, :2]) > 0.99 * np.linalg.norm(v0[mid, 0, :2])


def rerun_verify(*paths):
    """``rerun rrd verify``: the files load and every component is interpreted by Rerun itself
    (the CLI installed with rerun-sdk)."""
    from pathlib import Path

    exe = Path(sys.executable).with_name("rerun")
    out = subprocess.run([str(exe), "rrd", "verify", *map(str, paths)], capture_output=True,
                         check=False, text=True, env={"RERUN_ANALYTICS": "0", "PATH": ""},
                         timeout=120)
    assert out.returncode == 0, out.stderr[-2000:]
    assert f"{len(paths)} file" in out.stderr + out.stdout


def test_recordings_pass_rerun_verify(tmp_path, worm_curves, design):
    worm = Worm(WormConfig(design=design), curves=worm_curves)
    path = tmp_path / "worm.rrd"
    with SimRecorder(path, worm.model, worm.data, worm.bank, design, fps=100.0) as rec:
        run(worm, rec, 20)
    rerun_verify(path)


def test_series_are_named_coloured_and_in_the_blueprint(tmp_path, worm_curves, design):
    from rerun.chunk import RrdReader

    worm = Worm(WormConfig(design=design), curves=worm_curves)
    path = tmp_path / "worm.rrd"
    rec = SimRecorder(path, worm.model, worm.data, worm.bank, design, fps=100.0)
    run(worm, rec, 5)
    rec.close()
    chunks = read_chunks(path)
    names = [worm.model.tendon(int(t)).name for t in worm.bank.tendon_ids]
    assert static_value(chunks, "/muscles/pressure_kpa", "SeriesLines:names") == names
    assert static_value(chunks, "/muscles/command_kpa", "SeriesLines:names") == [
        n + " command" for n in names]
    colors = static_value(chunks, "/muscles/pressure_kpa", "SeriesLines:colors")
    assert len(set(colors)) == len(names)
    assert static_value(chunks, "/actions", "SeriesLines:names") == names
    reader = RrdReader(str(path))
    queries, panels, timeline = set(), [], None
    for bp in reader.blueprints():
        for c in reader.stream(store=bp).to_chunks():
            rb = c.to_record_batch()
            for name in rb.schema.names:
                if name in ("log_time", "blueprint") or "RowId" in name:
                    continue
                v = rb.column(name).to_pylist()[0]
                if name == "ViewContents:query":
                    queries.update(v)
                elif name.endswith("Blueprint:state"):
                    panels.append(v[0])
                elif name == "TimePanelBlueprint:timeline":
                    timeline = v[0]
    for q in ("muscles/force_n", "muscles/pressure_kpa", "muscles/command_kpa", "muscles/eps",
              "muscles/fiber_stress_mpa"):
        assert q in queries
    assert timeline == "sim_time"
    assert panels and set(panels) == {3}  # every panel expanded, none collapsed


def test_the_path_is_checked_when_the_recorder_is_made(tmp_path, worm_curves, design):
    import gymnasium as gym

    import hpam_robot  # noqa: F401 (registers the envs)
    from hpam_robot.recording import RecordRerun

    worm = Worm(WormConfig(design=design), curves=worm_curves)
    a_dir = tmp_path / "d.rrd"
    a_dir.mkdir()
    a_file = tmp_path / "f.rrd"
    a_file.write_bytes(b"")
    for bad, msg in ((a_dir, "is a directory"), (tmp_path / "x.txt", "must end in .rrd"),
                     (a_file / "x.rrd", "is not a directory")):
        with pytest.raises(ValueError, match=msg):
            SimRecorder(bad, worm.model, worm.data, worm.bank, design)
        with pytest.raises(ValueError, match=msg):
            RecordRerun(gym.make("hpam/Worm-v0"), bad)
    with pytest.raises(ValueError, match="fps"):
        SimRecorder(tmp_path / "x.rrd", worm.model, worm.data, worm.bank, design, fps=0.0)
    with pytest.raises(ValueError, match="n_around"):
        SimRecorder(tmp_path / "x.rrd", worm.model, worm.data, worm.bank, design, n_around=2)
    with pytest.raises(ValueError, match="n_around"):
        SimRecorder(tmp_path / "x.rrd", worm.model, worm.data, worm.bank, design, n_around=8.0)
    SimRecorder(tmp_path / "ok.rrd", worm.model, worm.data, worm.bank, design,
                n_around=np.int64(8)).abort()  # a numpy integer is an integer
    with pytest.raises(ValueError, match="flush_every_s"):
        SimRecorder(tmp_path / "x.rrd", worm.model, worm.data, worm.bank, design,
                    flush_every_s=float("nan"))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.rrd", "f.rrd"]


def test_a_recording_into_a_new_directory_makes_it(tmp_path, worm_curves, design):
    """``make demo`` records to out/worm.rrd on a fresh clone, where out/ does not exist yet."""
    worm = Worm(WormConfig(design=design), curves=worm_curves)
    path = tmp_path / "out" / "deeper" / "w.rrd"
    with SimRecorder(path, worm.model, worm.data, worm.bank, design) as rec:
        drawn = run(worm, rec, 3)
    assert path.is_file() and len(drawn["F"]) >= 1
    assert any("world/muscles" in str(c.entity_path) for c in read_chunks(path))


def test_the_file_holds_all_but_the_last_second_while_running(tmp_path, worm_curves, design):
    worm = Worm(WormConfig(design=design), curves=worm_curves)
    path = tmp_path / "worm.rrd"
    rec = SimRecorder(path, worm.model, worm.data, worm.bank, design, fps=100.0,
                      flush_every_s=0.1)
    seen = run(worm, rec, 35)  # 0.35 s, not closed
    t, F = column(read_chunks(path), "/muscles/force_n", "Scalars:scalars")
    assert t[-1] >= worm.time_s - 0.1 - 1e-9
    np.testing.assert_array_equal(np.asarray(F), seen["F"][: len(F)])
    assert len(rec._cols["t"]) <= 10  # memory holds one chunk, not the run
    # an exception in the run keeps everything recorded up to it
    with pytest.raises(KeyError), rec:
        run(worm, rec, 5)
        raise KeyError("stop")
    t2, _ = column(read_chunks(path), "/muscles/force_n", "Scalars:scalars")
    assert np.isclose(t2[-1], worm.time_s)
    rec2 = SimRecorder(tmp_path / "dropped.rrd", worm.model, worm.data, worm.bank, design)
    rec2.frame()
    rec2.abort()
    assert not (tmp_path / "dropped.rrd").exists()


CHILD = """
import sys
from hpam_core import preset
from hpam_core.table import get_table
from hpam_robot.control.gait import TravellingWave
from hpam_robot.recording import SimRecorder
from hpam_robot.robots.worm import Worm, WormConfig, worm_curves

d = preset("table1-a60")
cfg = WormConfig(design=d)
worm = Worm(cfg, curves=worm_curves(get_table(d), cfg))
rec = SimRecorder(sys.argv[1], worm.model, worm.data, worm.bank, d, fps=30.0)
gait = TravellingWave()
while True:
    worm.bank.set_command(gait.command_kpa(worm.time_s, worm.n))
    worm.bank.step(100)
    rec.maybe_frame(worm.bank.command_kpa)
    # stop at the worst moment after t_min: a write started and the next frame confirms it,
    # so the file is sure to hold only the chunks before
    pending = rec._pending_t
    if (worm.time_s >= float(sys.argv[2]) and pending is not None
            and rec._next_t + 1 / rec.fps > pending + rec._confirm_s + 1e-9):
        break
print(worm.time_s, rec.confirmed_t, flush=True)
sys.stdin.read()  # killed here: never closed
"""


def test_a_recording_killed_mid_run_is_readable_up_to_its_last_second(tmp_path):
    # killed at the worst moment after 1.5 s: the step before a started write is confirmed
    # (chunks of <= 0.9 s, each confirmed 0.1 s after it is sent), when only the chunks before
    # are sure to be on the file; the loop never waited for a write
    path = tmp_path / "killed.rrd"
    p = subprocess.Popen([sys.executable, "-c", CHILD, str(path), "1.5"], stdin=subprocess.PIPE,
                         stdout=subprocess.PIPE, text=True)
    try:
        t_kill, confirmed = map(float, p.stdout.readline().split())
    finally:
        p.send_signal(signal.SIGKILL)
        p.communicate(timeout=30)
    assert t_kill >= 1.5 and 0.8 <= t_kill - confirmed <= 1.0  # the bound nearly reached
    chunks = read_chunks(path)
    t, F = column(chunks, "/muscles/force_n", "Scalars:scalars")
    assert t[-1] >= confirmed >= t_kill - 1.0  # lost at most the last second of simulated time
    assert len(t) == len(F) >= 30 * (t_kill - 1.0)
    assert np.all(np.isfinite(np.asarray(F)))
    t_lid, _, _ = frame_poses(chunks, "body/lid0")
    assert len(t_lid) == len(t)  # the 3D scene up to the same frame


def test_writes_do_not_wait_and_are_confirmed_within_the_bound(tmp_path, worm_curves, design):
    """The loop starts each chunk's write without waiting (``flush(timeout_sec=0)``) and waits
    for the file (a blocking flush) only ``flush_every_s - chunk`` later, so at every frame the
    frames confirmed on the file reach back at most ``flush_every_s``."""
    worm = Worm(WormConfig(design=design), curves=worm_curves)
    rec = SimRecorder(tmp_path / "w.rrd", worm.model, worm.data, worm.bank, design, fps=100.0,
                      flush_every_s=0.2)
    calls = []
    inner = rec.rec.flush

    def flush(**kw):
        calls.append((worm.time_s, kw.get("timeout_sec")))
        inner(**kw)

    rec.rec.flush = flush
    lag = []
    gait = TravellingWave(period_s=0.2)
    for _ in range(100):  # 1 s in steps of 10 ms, a frame each
        worm.bank.set_command(gait.command_kpa(worm.time_s, worm.n))
        worm.bank.step(100)
        rec.maybe_frame()
        lag.append(worm.time_s - max(rec.confirmed_t, 0.0))  # opened at t = 0
    started = [t for t, timeout in calls if timeout == 0.0]
    waited = [t for t, timeout in calls if timeout is None]
    assert len(started) >= 5 and len(waited) >= 4
    for t0 in started[:-1]:  # each write confirmed 0.02 s (0.1 flush_every_s) after its start
        assert min(w for w in waited if w > t0) - t0 <= 0.02 + 1e-9
    assert max(lag) <= 0.2 + 1e-9  # the bound holds at every step
    t, _ = column(read_chunks(tmp_path / "w.rrd"), "/muscles/force_n", "Scalars:scalars")
    assert t[-1] >= rec.confirmed_t - 1e-9  # confirmed is on the file (times are whole ns)
    rec.close()


def test_logging_off_builds_no_shapes(monkeypatch, worm_curves, design):
    # a run without a recorder must never compute a shape
    from hpam_core.drawing import shapes

    def boom(*a, **k):
        raise AssertionError("shapes computed without a recorder")

    monkeypatch.setattr(shapes.ShapeTable, "build", boom)
    from hpam_robot.analysis.locomotion import simulate

    worm = Worm(WormConfig(design=design), curves=worm_curves)
    simulate(worm, TravellingWave(), 0.05)


def test_gym_wrapper_logs_every_step_action_and_reward(tmp_path):
    import gymnasium as gym

    import hpam_robot  # noqa: F401 (registers the envs)
    from hpam_robot.recording import RecordRerun

    env = RecordRerun(gym.make("hpam/Worm-v0"), tmp_path / "ep.rrd")  # 30 frames/s
    env.reset(seed=0)
    rewards, actions = [], []
    for _ in range(50):
        a = env.action_space.sample()
        _, r, *_ = env.step(a)
        rewards.append(r)
        actions.append(a)
    env.close()
    assert env.paths == [tmp_path / "ep.rrd"]
    chunks = read_chunks(env.paths[0])
    t, R = column(chunks, "/reward", "Scalars:scalars")
    np.testing.assert_allclose(np.concatenate(R), rewards)  # every step, not 30 per second
    _, A = column(chunks, "/actions", "Scalars:scalars")
    np.testing.assert_allclose(np.asarray(A), np.asarray(actions), rtol=1e-6)
    tf, _ = column(chunks, "/muscles/force_n", "Scalars:scalars")
    assert len(tf) < len(t)  # the physics at 30 frames/s


def test_tiled_strings_are_the_names_repeated():
    from hpam_robot.recording.recorder import TiledStrings

    names = ["body/lid0", "tendon/müscle", "", "x"]
    got = TiledStrings(names)(3)
    assert str(got.type) == "string" and got.to_pylist() == names * 3
    assert TiledStrings(names)(0).to_pylist() == []


def test_a_chunk_of_more_frames_than_its_first_buffer_keeps_every_frame(tmp_path, worm_curves,
                                                                        design):
    """frame() at every step: one chunk outgrows the buffer's first 32 rows (it doubles), and
    every frame's values reach the file in order."""
    worm = Worm(WormConfig(design=design), curves=worm_curves)
    path = tmp_path / "w.rrd"
    rec = SimRecorder(path, worm.model, worm.data, worm.bank, design, fibers=False)
    gait, F, lid = TravellingWave(period_s=0.2), [], []
    for _ in range(70):  # 0.7 s in steps of 10 ms, a frame each
        worm.bank.set_command(gait.command_kpa(worm.time_s, worm.n))
        worm.bank.step(100)
        rec.frame()
        F.append(worm.bank.force_n)
        lid.append(worm.data.xpos[worm.model.body("lid0").id].copy())
    assert len(rec._cols) == 69  # the first frame was written at once, the rest is one chunk
    rec.close()
    chunks = read_chunks(path)
    t, got = column(chunks, "/muscles/force_n", "Scalars:scalars")
    assert len(t) == 70 and np.all(np.diff(t) > 0)
    np.testing.assert_array_equal(np.asarray(got), np.asarray(F))
    _, tr, _ = frame_poses(chunks, "body/lid0")
    np.testing.assert_allclose(tr, np.asarray(lid), atol=1e-6)


def test_reusing_the_buffer_never_alters_what_was_sent(tmp_path, worm_curves, design):
    """Each chunk's rows are overwritten by the next chunk's frames while Rerun may still be
    writing the last one (the loop does not wait): over 20 chunks, every frame's forces and lid
    pose on the file are the values of its own step."""
    worm = Worm(WormConfig(design=design), curves=worm_curves)
    path = tmp_path / "w.rrd"
    rec = SimRecorder(path, worm.model, worm.data, worm.bank, design, fps=100.0,
                      flush_every_s=0.1, fibers=False)
    seen = run(worm, rec, 200)  # 2 s, a frame every 10 ms, chunks of 0.09 s
    rec.close()
    chunks = read_chunks(path)
    _, F = column(chunks, "/muscles/force_n", "Scalars:scalars")
    np.testing.assert_array_equal(np.asarray(F), seen["F"])
    _, tr, _ = frame_poses(chunks, "body/lid0")
    np.testing.assert_allclose(tr, seen["lid0"], atol=1e-6)


def _timelines(chunks, entity: str, name: str):
    """(sim_time s, step, episode, values) of every row of one component of one entity."""
    out = []
    for c in chunks:
        if str(c.entity_path) != entity:
            continue
        rb = c.to_record_batch()
        if name not in rb.schema.names:
            continue
        t = rb.column("sim_time").to_numpy().astype("int64") / 1e9
        out += zip(t, rb.column("step").to_pylist(), rb.column("episode").to_pylist(),
                   rb.column(name).to_pylist())
    out.sort(key=lambda r: r[0])
    return out


def test_step_and_episode_timelines_and_one_file_per_triggered_episode(tmp_path):
    """Every row carries sim_time, step and episode; ``episode_trigger`` (as RecordVideo's)
    picks the episodes, each its own file and recording id. On main: one timeline, no
    trigger."""
    import gymnasium as gym

    import hpam_robot  # noqa: F401 (registers the envs)
    from hpam_robot.recording import RecordRerun

    env = RecordRerun(gym.make("hpam/Worm-v1", n_segments=2), tmp_path / "run.rrd",
                      episode_trigger=lambda k: k % 2 == 0, fps=50)
    steps = 12
    for _ in range(3):  # episodes 0, 1, 2: 0 and 2 recorded
        env.reset(seed=0)
        for _ in range(steps):
            env.step(env.action_space.sample())
    env.close()
    assert env.paths == [tmp_path / "run.rrd", tmp_path / "run-ep2.rrd"]
    assert not (tmp_path / "run-ep1.rrd").exists()
    for path, episode in zip(env.paths, (0, 2)):
        chunks = read_chunks(path)
        rew = _timelines(chunks, "/reward", "Scalars:scalars")
        assert [r[1] for r in rew] == list(range(1, steps + 1))  # step k's reward at step k
        act = _timelines(chunks, "/actions", "Scalars:scalars")
        assert [a[1] for a in act] == [r[1] for r in rew]
        frames = _timelines(chunks, "/muscles/force_n", "Scalars:scalars")
        assert frames[0][1] == 0 and frames[-1][1] <= steps  # the reset's frame is step 0
        fs = [f[1] for f in frames]
        assert fs == sorted(fs) and len(set(fs)) == len(fs)
        for rows in (rew, act, frames):
            assert {r[2] for r in rows} == {episode}
        poses = _timelines(chunks, "/world/frames", "Transform3D:translation")
        assert {p[2] for p in poses} == {episode} and min(p[1] for p in poses) == 0
    from rerun.chunk import RrdReader

    ids = [RrdReader(str(path)).recordings() for path in env.paths]
    assert all(len(i) == 1 for i in ids) and ids[0] != ids[1], ids
    with pytest.raises(ValueError, match="not both"):
        RecordRerun(gym.make("hpam/Worm-v1", n_segments=2), tmp_path / "x.rrd", episodes=2,
                    episode_trigger=lambda k: True)


def test_a_plain_loop_counts_physics_steps(tmp_path, worm_curves, design):
    """A loop that logs no env steps gets MuJoCo's physics step on the step timeline."""
    from hpam_robot.recording import SimRecorder
    from hpam_robot.robots.worm import Worm, WormConfig

    worm = Worm(WormConfig(design=design), curves=worm_curves)
    rec = SimRecorder(tmp_path / "loop.rrd", worm.model, worm.data, worm.bank, design, fps=100,
                      episode=4)
    for _ in range(30):
        worm.step(10)
        rec.frame()
    rec.close()
    rows = _timelines(read_chunks(tmp_path / "loop.rrd"), "/muscles/eps", "Scalars:scalars")
    dt = worm.model.opt.timestep
    assert [r[1] for r in rows] == [round(r[0] / dt) for r in rows] == list(range(10, 301, 10))
    assert {r[2] for r in rows} == {4}


def test_rotation_to_quaternion_is_right_at_exact_half_turns():
    """2000 exact 180-degree rotations (R = 2 u u^T - I) and 2000 random ones: the quaternion
    gives the matrix back (on main 654 of the half turns came out wrong)."""
    import mujoco

    from hpam_robot.recording.recorder import _mat2quat_xyzw

    rng = np.random.default_rng(0)
    u = rng.normal(size=(2000, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    u[:3] = np.eye(3)  # the axes themselves too
    half = 2 * u[:, :, None] * u[:, None, :] - np.eye(3)
    q_rand = rng.normal(size=(2000, 4))
    q_rand /= np.linalg.norm(q_rand, axis=1, keepdims=True)
    rand = np.empty((2000, 9))
    for k in range(2000):
        mujoco.mju_quat2Mat(rand[k], q_rand[k])
    for mats in (half, rand.reshape(-1, 3, 3)):
        q = _mat2quat_xyzw(mats).astype(np.float64)
        assert q.shape == (2000, 4)
        back = np.empty((2000, 9))
        for k in range(2000):
            mujoco.mju_quat2Mat(back[k], q[k, [3, 0, 1, 2]] / np.linalg.norm(q[k]))
        np.testing.assert_allclose(back.reshape(-1, 3, 3), mats, atol=1e-6)  # float32 out
    assert _mat2quat_xyzw(half.reshape(40, 50, 3, 3)).shape == (40, 50, 4)
