"""Drawing geometry of one muscle from its fiber's joints: the rubber surface and the braid.

Pure functions of joint positions ``joints`` (N, 3) in mm (one fiber from (r, 0, 0) to the top
lid). The shell is axisymmetric: the surface is the fiber's meridian (r_i, z_i) revolved about z;
the braid is the fiber repeated around the axis in both handednesses (the mirror image y -> -y
winds the other way).
"""

from __future__ import annotations

import functools

import numpy as np


@functools.lru_cache(maxsize=32)
def _mesh_topology(n_rings: int, n_around: int) -> np.ndarray:
    """Triangle indices (2 (n_rings - 1) n_around, 3) of a tube of rings of n_around vertices."""
    i = np.arange(n_rings - 1)[:, None]
    j = np.arange(n_around)[None, :]
    a = i * n_around + j
    b = i * n_around + (j + 1) % n_around
    c = a + n_around
    d = b + n_around
    tris = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)], axis=1)
    out = tris.reshape(-1, 3).astype(np.uint32)
    out.setflags(write=False)
    return out


def _joints(joints, min_joints: int = 0) -> np.ndarray:
    """``joints`` as an array (..., N, 3) of N >= min_joints joints, float32 kept (what a
    renderer takes, at half the cost), any other type as float64."""
    joints = np.asarray(joints)
    if joints.dtype not in (np.float32, np.float64):
        joints = joints.astype(float)
    if joints.ndim < 2 or joints.shape[-1] != 3 or joints.shape[-2] < min_joints:
        n = "N" if min_joints <= 1 else f"N >= {min_joints}"
        raise ValueError(f"joints must have shape (..., {n}, 3), got {joints.shape}")
    return joints


def _check_n_around(n_around: int) -> None:
    if n_around < 3:
        raise ValueError(f"n_around must be >= 3, got {n_around}")


def _around(radial: np.ndarray, axial: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """The vectors (radial, 0, axial) of a meridian (..., N) turned about z to each of the
    ``angles`` (A,): (..., N * A, 3), ring-major, in ``radial``'s float type."""
    c, s = np.cos(angles).astype(radial.dtype), np.sin(angles).astype(radial.dtype)
    out = np.empty(radial.shape + (angles.size, 3), dtype=radial.dtype)
    out[..., 0] = radial[..., None] * c
    out[..., 1] = radial[..., None] * s
    out[..., 2] = axial[..., None]
    return out.reshape(radial.shape[:-1] + (-1, 3))


def _full_turn(n_around: int, dtype) -> np.ndarray:
    """The angles of n_around vertices around a ring, in ``dtype`` (as the meshes always had)."""
    return np.linspace(0.0, 2.0 * np.pi, n_around, endpoint=False).astype(dtype)


def surface_vertices(joints: np.ndarray, n_around: int = 48) -> np.ndarray:
    """Vertices (..., N * n_around, 3) of the revolved meridian of joints (..., N, 3), in the
    joints' float type (float32 stays float32)."""
    joints = _joints(joints)
    _check_n_around(n_around)
    r = np.hypot(joints[..., 0], joints[..., 1])
    return _around(r, joints[..., 2], _full_turn(n_around, joints.dtype))


def _meridian_normal(joints: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The outward unit normal of the revolved meridian at each joint (..., N), as its radial
    and axial parts (n_r, n_z) = (dz, -dr) / |(dr, dz)|, from central differences of (r, z)
    along the joints (one-sided at the ends)."""
    r = np.hypot(joints[..., 0], joints[..., 1])
    dr = np.gradient(r, axis=-1)
    dz = np.gradient(joints[..., 2], axis=-1)
    norm = np.hypot(dr, dz)
    return dz / norm, -dr / norm


def surface_normals(joints: np.ndarray, n_around: int = 48) -> np.ndarray:
    """Outward unit normals (..., N * n_around, 3) at :func:`surface_vertices`' vertices."""
    joints = _joints(joints, min_joints=2)
    _check_n_around(n_around)
    return _around(*_meridian_normal(joints), _full_turn(n_around, joints.dtype))


def surface_mesh(joints: np.ndarray, n_around: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """The rubber surface: vertices (N * n_around, 3) in mm and triangles (T, 3) (uint32)."""
    joints = np.asarray(joints, dtype=float)
    if joints.ndim != 2 or joints.shape[1] != 3:
        raise ValueError(f"joints must have shape (N, 3), got {joints.shape}")
    return surface_vertices(joints, n_around), _mesh_topology(joints.shape[0], n_around)


@functools.lru_cache(maxsize=32)
def sector_topology(n_rings: int) -> np.ndarray:
    """Triangle indices (2 (n_rings - 1), 3) of one sector of a tube: the band between two
    meridians, vertices ring-major (ring i: 2 i at the first meridian, 2 i + 1 at the next),
    wound as :func:`surface_mesh` winds its triangles."""
    i = np.arange(n_rings - 1)[:, None]
    a, b = 2 * i, 2 * i + 1
    c, d = a + 2, b + 2
    out = np.concatenate([np.stack([a, b, d], -1), np.stack([a, d, c], -1)], axis=1)
    out = out.reshape(-1, 3).astype(np.uint32)
    out.setflags(write=False)
    return out


def surface_sector(joints: np.ndarray, n_around: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """One sector of the revolved meridian, to be drawn ``n_around`` times turned about z by
    :func:`sector_turns` (the surface is axisymmetric, so this is all of it at 2/n_around of
    the data): vertices and outward unit normals, each (..., 2 N, 3), ring-major at the angles 0
    and 2 pi / n_around, in the joints' float type.

    Normals are :func:`surface_normals`' (the meridian's, turned out of the axis), equal on the
    shared edge of two sectors, so the drawn surface has no seams."""
    joints = _joints(joints, min_joints=2)
    _check_n_around(n_around)
    sector = np.array([0.0, 2.0 * np.pi / n_around])
    r = np.hypot(joints[..., 0], joints[..., 1])
    return (_around(r, joints[..., 2], sector),
            _around(*_meridian_normal(joints), sector))


def sector_turns(n_around: int) -> np.ndarray:
    """Unit quaternions (n_around, 4), xyzw, turning a sector about z by 2 pi k / n_around."""
    half = np.pi * np.arange(n_around) / n_around
    q = np.zeros((n_around, 4))
    q[:, 2], q[:, 3] = np.sin(half), np.cos(half)
    return q


def fiber_strips(joints: np.ndarray, n_fibers: int) -> np.ndarray:
    """All fibers of the braid as polylines (..., n_fibers, N, 3) in mm for joints (..., N, 3):
    n_fibers // 2 copies of the fiber evenly around the axis and as many of its mirror image
    (the other braid direction)."""
    joints = _joints(joints)
    if n_fibers < 2 or n_fibers % 2:
        raise ValueError(f"n_fibers must be an even number >= 2, got {n_fibers}")
    half = n_fibers // 2
    t = 2.0 * np.pi * np.arange(half) / half
    c, s = np.cos(t)[:, None].astype(joints.dtype), np.sin(t)[:, None].astype(joints.dtype)
    x = joints[..., None, :, 0]
    z = joints[..., None, :, 2]
    out = np.empty(joints.shape[:-2] + (n_fibers,) + joints.shape[-2:], dtype=joints.dtype)
    for k, sign in enumerate((1.0, -1.0)):
        y = sign * joints[..., None, :, 1]
        sl = slice(k * half, (k + 1) * half)
        out[..., sl, :, 0] = c * x - s * y
        out[..., sl, :, 1] = s * x + c * y
        out[..., sl, :, 2] = z
    return out
