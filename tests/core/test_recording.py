import numpy as np
import pytest

from hpam_core import preset, sweep
from hpam_core.geometry import fiber_strips, surface_mesh
from hpam_core.recording import atomic_recording, record_sweep


def test_surface_and_fibers_lie_on_the_revolved_meridian():
    d = preset("table1-a60").with_(n_joints=12)
    P = sweep(d, 50.0, 3, keep_joints=True).joints[1]
    verts, tris = surface_mesh(P, n_around=16)
    assert verts.shape == (12 * 16, 3) and tris.max() == verts.shape[0] - 1
    r = np.hypot(P[:, 0], P[:, 1])
    np.testing.assert_allclose(np.hypot(verts[:, 0], verts[:, 1]).reshape(12, 16), r[:, None] * np.ones(16))
    f = fiber_strips(P, 60)
    assert f.shape == (60, 12, 3)
    np.testing.assert_allclose(np.hypot(f[..., 0], f[..., 1]), np.broadcast_to(r, (60, 12)), atol=1e-12)
    np.testing.assert_allclose(f[0], P, atol=1e-12)
    np.testing.assert_allclose(f[30, :, 1], -P[:, 1], atol=1e-12)  # the other braid direction
    with pytest.raises(ValueError, match="even"):
        fiber_strips(P, 7)


def test_sweep_recording_round_trip(tmp_path):
    from rerun.chunk import RrdReader

    s = sweep(preset("table1-a90").with_(n_joints=10), 50.0, 4, keep_joints=True)
    path = record_sweep(s, tmp_path / "fig8.rrd")
    chunks = list(RrdReader(str(path)).stream().to_chunks())
    paths = {str(c.entity_path) for c in chunks}
    assert {"/muscle/surface", "/muscle/fibers", "/plots/force_n", "/plots/eps"} <= paths
    force = [c for c in chunks if str(c.entity_path) == "/plots/force_n"
             and "Scalars:scalars" in c.to_record_batch().schema.names]
    vals = np.concatenate([
        np.concatenate(c.to_record_batch().column("Scalars:scalars").to_pylist()) for c in force
    ])
    np.testing.assert_allclose(np.sort(vals), np.sort(s.force_n))
    assert not list(tmp_path.glob("*.part"))
    # the robot recordings' conventions: the sim_time timeline, metres, a blueprint
    for c in force:
        assert "sim_time" in c.to_record_batch().schema.names
    r_max = [v for c in chunks if str(c.entity_path) == "/plots/r_max_m"
             and "Scalars:scalars" in c.to_record_batch().schema.names for v in c.to_record_batch().column("Scalars:scalars").to_pylist()]
    np.testing.assert_allclose(max(np.concatenate(r_max)), 1e-3 * s.r_max_mm.max())
    verts = [c for c in chunks if str(c.entity_path) == "/muscle/surface"
             and "Mesh3D:vertex_positions" in c.to_record_batch().schema.names]
    v = np.asarray(verts[0].to_record_batch().column("Mesh3D:vertex_positions").to_pylist()[0])
    assert np.isclose(np.hypot(v[0, 0], v[0, 1]), 1e-3 * s.design.r_mm)
    reader = RrdReader(str(path))
    assert reader.blueprints()
    views = [n for bp in reader.blueprints() for c in reader.stream(store=bp).to_chunks()
             for n in c.to_record_batch().schema.names if n == "ViewBlueprint:class_identifier"]
    assert len(views) == 5  # the 3D view and four plots


def test_interrupted_recording_leaves_nothing(tmp_path):
    target = tmp_path / "x.rrd"
    with pytest.raises(RuntimeError):
        with atomic_recording(target) as rec:
            rec.log("a", __import__("rerun").Scalars(1.0))
            raise RuntimeError("interrupted")
    assert not target.exists() and not list(tmp_path.iterdir())
    with pytest.raises(ValueError, match=".rrd"):
        with atomic_recording(tmp_path / "x.txt"):
            pass


def test_shapes_from_a_force_table_match_its_stored_joints():
    from hpam_core.shapes import ShapeTable
    from hpam_core.table import ForceTable

    d = preset("table1-a60").with_(n_joints=10)
    t = ForceTable.build(d, n_p=3, n_eps=4, keep_joints=True, executor=None)
    s = ShapeTable.from_force_table(t)
    # at a node (p node 2, u node 3) the interpolation returns the stored joints exactly
    p = t.p_nodes_kpa[2]
    eps = t.eps_max_nodes[2] * t.u_nodes[2] ** 2
    np.testing.assert_allclose(s.joints_at([eps], [p])[0], t.joints[2, 2], atol=1e-9)
    with pytest.raises(ValueError, match="keep_joints"):
        ShapeTable.from_force_table(ForceTable.build(d, n_p=3, n_eps=4, executor=None))
