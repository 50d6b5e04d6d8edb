import numpy as np
import pytest

from hpam_core import preset, sweep
from hpam_core.drawing.geometry import (
    fiber_strips,
    sector_topology,
    sector_turns,
    surface_mesh,
    surface_normals,
    surface_sector,
)
from hpam_core.drawing.recording import atomic_recording, record_sweep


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


def _turn(q, v):
    u, w = q[..., :3], q[..., 3:]
    return v + 2 * np.cross(u, np.cross(u, v) + w * v)


def test_a_sector_turned_by_its_instance_poses_is_the_whole_surface():
    """What a recording sends per frame (one sector of the axisymmetric surface, with normals)
    drawn at each of its instance poses gives surface_mesh's vertices and triangles."""
    d = preset("table1-a60").with_(n_joints=12)
    P = sweep(d, 50.0, 3, keep_joints=True).joints[2]  # contracted: a waisted meridian
    n = 16
    full, full_tris = surface_mesh(P, n)
    V, N = surface_sector(P, n)
    assert V.shape == N.shape == (12 * 2, 3)
    tris, q = sector_topology(12), sector_turns(n)
    assert tris.shape == (2 * 11, 3) and tris.max() == V.shape[0] - 1
    drawn = np.stack([_turn(q[k], V) for k in range(n)])  # (instances, 2 N, 3)
    F = full.reshape(12, n, 3)
    for k in range(n):
        np.testing.assert_allclose(drawn[k, 0::2], F[:, k], atol=1e-12)
        np.testing.assert_allclose(drawn[k, 1::2], F[:, (k + 1) % n], atol=1e-12)
    # the instances' triangles are surface_mesh's, with the same winding
    def ring(k, i):  # vertex i of instance k -> its index in surface_mesh
        return i // 2 * n + (k + i % 2) % n

    got = {tuple(ring(k, i) for i in t) for k in range(n) for t in tris}
    assert got == {tuple(t) for t in full_tris}
    # normals: unit, across the meridian's chords, outward, and equal where sectors meet
    np.testing.assert_allclose(np.linalg.norm(N, axis=1), 1.0, atol=1e-12)
    chord = V[2::2] - V[:-2:2]  # along the first meridian
    mid = (N[2::2] + N[:-2:2]) / 2
    assert np.max(np.abs(np.sum(chord * mid, 1)) / np.linalg.norm(chord, axis=1)) < 0.05
    assert np.all(np.sum(N[:, :2] * V[:, :2], 1) > 0)
    np.testing.assert_allclose(_turn(q[0], N[1::2]), _turn(q[1], N[0::2]), atol=1e-12)
    # ... and the whole surface's normals, at surface_mesh's vertices, turned sector normals
    NF = surface_normals(P, n).reshape(12, n, 3)
    for k in range(n):
        np.testing.assert_allclose(_turn(q[k], N[0::2]), NF[:, k], atol=1e-12)
    # float32 in, float32 out (what the renderer takes); bad input named
    V32, N32 = surface_sector(P.astype(np.float32), n)
    assert V32.dtype == N32.dtype == np.float32
    with pytest.raises(ValueError, match="n_around"):
        surface_sector(P, 2)
    with pytest.raises(ValueError, match="joints"):
        surface_sector(P[:1], n)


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
    # the sweep's own timelines (contraction in ppm, height in um), not a made-up sim_time;
    # metres and a blueprint as the robot recordings
    ppm = []
    for c in force:
        rb = c.to_record_batch()
        assert "sim_time" not in rb.schema.names
        ppm += rb.column("eps_ppm").to_pylist()
        h_um = rb.column("height_um").to_pylist()
        np.testing.assert_allclose(h_um, 1e3 * s.design.h_max_mm
                                   * (1 - np.asarray(rb.column("eps_ppm").to_pylist()) / 1e6),
                                   atol=1.0)
    assert sorted(ppm) == sorted(round(1e6 * e) for e in s.eps)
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
    panels = [c.to_record_batch().column(n).to_pylist()[0][0]
              for bp in reader.blueprints() for c in reader.stream(store=bp).to_chunks()
              for n in c.to_record_batch().schema.names if n.endswith("Blueprint:state")]
    assert len(panels) == 3 and set(panels) == {3}  # time, blueprint, selection: expanded
    # the surface carries outward normals (so it is shaded)
    normals = np.asarray(verts[0].to_record_batch().column("Mesh3D:vertex_normals").to_pylist()[0])
    np.testing.assert_allclose(np.linalg.norm(normals, axis=1), 1.0, atol=1e-6)


def test_interrupted_recording_leaves_nothing(tmp_path):
    target = tmp_path / "x.rrd"
    with pytest.raises(RuntimeError), atomic_recording(target) as rec:
        rec.log("a", __import__("rerun").Scalars(1.0))
        raise RuntimeError("interrupted")
    assert not target.exists() and not list(tmp_path.iterdir())
    with pytest.raises(ValueError, match=".rrd"), atomic_recording(tmp_path / "x.txt"):
        pass


def test_shapes_from_a_force_table_match_its_stored_joints():
    from hpam_core.drawing.shapes import ShapeTable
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
