"""The arm builder: configuration checks, MJCF round trip, statics of a segment, stability."""

import mujoco
import numpy as np
import pytest

from hpam_robot.robots.arm import Arm, ArmConfig, write_mjcf

SETTLE_S = 0.4  # ideal valves: the tip is within ~0.01 mm of its steady position after this


@pytest.fixture(scope="module")
def arm(arm_curves):
    return Arm(ArmConfig(), curves=arm_curves, valve_tau_s=0.0)


@pytest.mark.parametrize(
    "field,value",
    [("n_segments", 0), ("n_segments", 2.5), ("muscle_offset_m", 0.01), ("plate_radius_m", 0.03),
     ("plate_mass_kg", 0.0), ("axial_stiffness_n_per_m", -1.0), ("bending_stiffness_nm_per_rad",
                                                                 float("nan")),
     ("timestep_s", 0.1), ("limit_timeconst_s", 1e-5), ("gravity", (0.0, 1.0))],
)
def test_bad_config_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        ArmConfig(**{field: value})


def test_bad_pressure_shape_and_range(arm):
    with pytest.raises(ValueError, match="p_kpa"):
        arm.set_pressures(np.zeros(5))
    with pytest.raises(ValueError, match="p_kpa"):
        arm.set_pressures(np.full(12, 60.0))
    with pytest.raises(ValueError, match="rng"):
        arm.reset(qpos_noise=0.1)


def test_mjcf_sizes_and_relaxed_length(tmp_path):
    m = mujoco.MjModel.from_xml_path(str(write_mjcf(ArmConfig(n_segments=3), tmp_path / "a.xml")))
    # bodies: world, 4 plates, the massless tip_load
    assert (m.nq, m.nv, m.nu, m.ntendon, m.nsite, m.nbody) == (9, 9, 9, 9, 19, 6)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    # relaxed: every muscle at exactly h_max (50 mm in the design -> 0.05 m in MuJoCo)
    np.testing.assert_allclose(d.ten_length, 0.050, rtol=0, atol=1e-12)


def test_geometry_in_si(arm):
    """Muscle sites at the muscle offset; the relaxed arm hangs straight down from the origin."""
    c = arm.config
    arm.reset()
    np.testing.assert_allclose(arm.tip_pos(), [0, 0, -c.length_m], atol=1e-12)
    d = arm.muscle_directions()
    np.testing.assert_allclose(d @ d.T, np.where(np.eye(3) > 0, 1.0, -0.5), atol=1e-12)
    m = arm.model
    for i in range(3):
        site = arm.data.site_xpos[m.site(f"plate0_out{i}").id]
        assert np.hypot(site[0], site[1]) == pytest.approx(c.muscle_offset_m, abs=1e-12)


@pytest.mark.parametrize("seg,p", [(1, 10.0), (1, 40.0), (3, 25.0)])
def test_equal_pressures_shorten_without_bending(arm, seg, p):
    """Equal pressure in a segment's three muscles: the tip stays on the axis (< 0.5 mm) and the
    segment shortens to where 3 F(eps, p) balances the return spring plus the weight below."""
    c = arm.config
    arm.reset()
    P = np.zeros((c.n_segments, 3))
    P[seg] = p
    tip = arm.settle(P, SETTLE_S)
    assert np.hypot(tip[0], tip[1]) < 0.5e-3
    assert np.all(arm.bend_angles_rad() < 1e-6)
    ext = arm.segment_coords()[seg, 0]
    assert ext < -1e-3  # shortened by more than 1 mm
    assert tip[2] == pytest.approx(-c.length_m - ext, abs=1e-5)
    eps = arm.bank.eps[3 * seg: 3 * seg + 3]
    np.testing.assert_allclose(eps, eps[0], atol=1e-9)
    F = float(arm.bank.curves.force_n(eps[0], p))
    weight = (c.n_segments - seg) * c.plate_mass_kg * abs(c.gravity[2])
    spring = c.axial_preload_n - c.axial_stiffness_n_per_m * ext
    assert 3 * F == pytest.approx(spring + weight, rel=2e-3)


@pytest.mark.parametrize("i", [0, 1, 2])
def test_one_muscle_bends_the_segment_towards_it(arm, i):
    c = arm.config
    dirs = arm.muscle_directions()
    angles = []
    for p in (5.0, 20.0, 50.0):
        arm.reset()
        P = np.zeros((c.n_segments, 3))
        P[0, i] = p
        tip = arm.settle(P, SETTLE_S)
        lateral = tip.copy()
        lateral[2] = 0.0
        assert lateral @ dirs[i] > 0.999 * np.linalg.norm(lateral)  # towards muscle i
        assert np.linalg.norm(lateral) > 5e-3
        eps = arm.bank.eps[:3]
        assert eps[i] > 0.05  # the pressurised muscle contracts ...
        assert np.all(np.abs(np.delete(eps, i)) < 1e-3)  # ... the others stay taut at h_max
        ang = arm.bend_angles_rad()
        assert ang[0] > np.radians(3)
        assert np.all(ang[1:] < 1e-3)  # only segment 0 bends
        angles.append(ang[0])
    assert angles[0] < angles[1] < angles[2]  # more pressure, more bend


def test_pressure_difference_sets_the_bend_and_mirrors(arm):
    """With a common base pressure the bend grows with the pressure difference; muscles 1 and 2
    are mirror images about the plane through muscle 0 and the axis."""
    c = arm.config
    base = 15.0
    bends, tips = [], {}
    for dp in (0.0, 5.0, 15.0, 30.0):
        arm.reset()
        P = np.full((c.n_segments, 3), base)
        P[:, 1] += dp
        tips[dp] = arm.settle(P, SETTLE_S)
        bends.append(arm.bend_angles_rad().sum())
    assert bends[0] < 1e-6
    assert np.all(np.diff(bends) > 0)
    arm.reset()
    P = np.full((c.n_segments, 3), base)
    P[:, 2] += 15.0
    tip2 = arm.settle(P, SETTLE_S)
    # mirror: muscle directions 1 and 2 are mirror images in the plane of direction 0
    u = arm.muscle_directions()[0]
    mirrored = 2 * (tips[15.0] @ u) * u - tips[15.0]
    mirrored[2] = tips[15.0][2]
    np.testing.assert_allclose(tip2, mirrored, atol=1e-5)


def test_reset_noise_is_seeded(arm):
    arm.reset(qpos_noise=0.05, rng=np.random.default_rng(3))
    q1 = arm.data.qpos.copy()
    arm.reset(qpos_noise=0.05, rng=np.random.default_rng(3))
    np.testing.assert_array_equal(arm.data.qpos, q1)
    assert np.any(q1 != 0.0)
    assert arm.plate_pos().shape == (5, 3) and arm.plate_quat().shape == (5, 4)
    a, b = arm.tip_pos(), arm.tip_pos()
    a[0] = 99.0
    assert b[0] != 99.0  # fresh copies
