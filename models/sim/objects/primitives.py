"""Closed mesh primitives in an object's frame and the assembly of parts into a SimObject.

Every primitive is a closed, outward-oriented Open3D legacy ``TriangleMesh`` without
degenerate triangles, in metres. Generators build their objects standing on the floor
(z = 0) with +x as the front, then :func:`assemble` moves the parts so that the
footprint's centre is the origin and measures the extent.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

import numpy as np
import open3d as o3d

from models.sim.world import Material, Part, SimObject

Mesh = o3d.geometry.TriangleMesh

#: How far from z = 0 a generator's lowest vertex may lie (rounding only), metres.
_FLOOR_TOLERANCE_M = 1e-6


def box(lo: Sequence[float], hi: Sequence[float]) -> Mesh:
    """Axis-aligned box between corners ``lo`` and ``hi`` (each (x, y, z), m); 12 triangles."""
    lo_arr, hi_arr = np.asarray(lo, float), np.asarray(hi, float)
    size = hi_arr - lo_arr
    if np.any(size <= 0):
        raise ValueError(f"box needs lo < hi on every axis, got {lo_arr} and {hi_arr}")
    mesh = Mesh.create_box(*size)
    mesh.translate(lo_arr)
    return mesh


def centred_box(centre: Sequence[float], size: Sequence[float]) -> Mesh:
    """Axis-aligned box of ``size`` (x, y, z), m, centred on ``centre``; 12 triangles."""
    centre_arr, half = np.asarray(centre, float), np.asarray(size, float) / 2
    return box(centre_arr - half, centre_arr + half)


def cylinder_between(
    start: Sequence[float], end: Sequence[float], radius: float, *, resolution: int = 12
) -> Mesh:
    """Closed cylinder of ``radius`` (m) whose axis runs from ``start`` to ``end``;
    4 * resolution triangles."""
    start_arr, end_arr = np.asarray(start, float), np.asarray(end, float)
    axis = end_arr - start_arr
    length = float(np.linalg.norm(axis))
    if length <= 0 or radius <= 0:
        raise ValueError("cylinder needs a positive radius and distinct end points")
    mesh = Mesh.create_cylinder(radius=radius, height=length, resolution=resolution, split=1)
    mesh.rotate(_rotation_from_z(axis / length), center=(0.0, 0.0, 0.0))
    mesh.translate((start_arr + end_arr) / 2)
    return mesh


def bar_between(start: Sequence[float], end: Sequence[float], thickness: float) -> Mesh:
    """Square-section bar (``thickness`` x ``thickness``, m) whose axis runs from ``start``
    to ``end``; 12 triangles. The section's roll about the axis is whatever turns +z onto
    the axis most directly, so bars in a vertical plane keep one face horizontal."""
    start_arr, end_arr = np.asarray(start, float), np.asarray(end, float)
    axis = end_arr - start_arr
    length = float(np.linalg.norm(axis))
    if length <= 0 or thickness <= 0:
        raise ValueError("bar needs a positive thickness and distinct end points")
    mesh = centred_box((0.0, 0.0, 0.0), (thickness, thickness, length))
    mesh.rotate(_rotation_from_z(axis / length), center=(0.0, 0.0, 0.0))
    mesh.translate((start_arr + end_arr) / 2)
    return mesh


def ellipsoid(centre: Sequence[float], radii: Sequence[float], *, resolution: int = 8) -> Mesh:
    """Closed ellipsoid with semi-axes ``radii`` (x, y, z), m; 4 * resolution * (resolution
    - 1) triangles (a sphere when the radii are equal)."""
    mesh = Mesh.create_sphere(radius=1.0, resolution=resolution)
    vertices = np.asarray(mesh.vertices) * np.asarray(radii, float) + np.asarray(centre, float)
    mesh.vertices = o3d.utility.Vector3dVector(vertices)
    return mesh


def hexahedron(corners: np.ndarray) -> Mesh:
    """Closed convex hexahedron (a deformed box); 12 triangles.

    ``corners``: shape (2, 2, 2, 3), ``corners[i, j, k]`` is the corner at the low (0) or
    high (1) end of the x, y and z directions, m. Faces must stay planar enough that the
    solid is convex (frustums and wedges are fine).
    """
    corners = np.asarray(corners, float)
    if corners.shape != (2, 2, 2, 3):
        raise ValueError(f"corners must have shape (2, 2, 2, 3), got {corners.shape}")
    vertices = corners.reshape(8, 3)  # index = 4 i + 2 j + k
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    triangles = []
    centre = vertices.mean(axis=0)
    for a, b, c, d in quads:
        for tri in ((a, b, c), (a, c, d)):
            p = vertices[list(tri)]
            normal = np.cross(p[1] - p[0], p[2] - p[0])
            outward = np.dot(normal, p.mean(axis=0) - centre) > 0
            triangles.append(tri if outward else (tri[0], tri[2], tri[1]))
    return _mesh(vertices, np.array(triangles))


def lathe(profile_rz: Sequence[tuple[float, float]], *, resolution: int = 16) -> Mesh:
    """Closed surface of revolution about the z axis.

    ``profile_rz``: (radius, z) points, m, traversed so that the solid lies to the left
    (e.g. from the axis outwards along the bottom, up the outside, back to the axis along
    the top). The first and last points must lie on the axis (radius 0); interior points
    must not.
    """
    profile = np.asarray(profile_rz, float)
    if profile.ndim != 2 or len(profile) < 3 or profile[0, 0] != 0 or profile[-1, 0] != 0:
        raise ValueError("lathe profile needs >= 3 points, starting and ending on the axis")
    if np.any(profile[1:-1, 0] <= 0):
        raise ValueError("only the end points of a lathe profile may lie on the axis")
    angles = 2 * np.pi * np.arange(resolution) / resolution
    ring_radius, ring_z = profile[1:-1, 0], profile[1:-1, 1]
    rings = np.stack(
        [
            ring_radius[:, None] * np.cos(angles),
            ring_radius[:, None] * np.sin(angles),
            np.repeat(ring_z[:, None], resolution, axis=1),
        ],
        axis=-1,
    ).reshape(-1, 3)
    n_rings = len(ring_radius)
    bottom_pole, top_pole = len(rings), len(rings) + 1
    vertices = np.vstack([rings, [0.0, 0.0, profile[0, 1]], [0.0, 0.0, profile[-1, 1]]])
    sector = np.arange(resolution)
    following = (sector + 1) % resolution
    triangles = [np.stack([np.full(resolution, bottom_pole), following, sector], axis=1)]
    for ring in range(n_rings - 1):
        a, b = ring * resolution + sector, ring * resolution + following
        c, d = b + resolution, a + resolution
        triangles += [np.stack([a, b, c], axis=1), np.stack([a, c, d], axis=1)]
    last = (n_rings - 1) * resolution
    triangles.append(
        np.stack([last + sector, last + following, np.full(resolution, top_pole)], axis=1)
    )
    return _mesh(vertices, np.concatenate(triangles))


def set_on_floor(meshes: Sequence[Mesh]) -> None:
    """Translate ``meshes`` together, in place, so that their lowest vertex is at z = 0
    (for round parts such as caster wheels whose lowest vertex is not at centre - radius).
    """
    lowest = min(np.asarray(mesh.vertices)[:, 2].min() for mesh in meshes)
    for mesh in meshes:
        mesh.translate((0.0, 0.0, -lowest))


def merge(meshes: Iterable[Mesh]) -> Mesh:
    """One mesh holding all of ``meshes`` (their vertices are not welded)."""
    merged = Mesh()
    for mesh in meshes:
        merged += mesh
    return merged


def rotate_about_z(mesh: Mesh, angle: float, centre: Sequence[float] = (0.0, 0.0, 0.0)) -> Mesh:
    """``mesh`` rotated in place by ``angle`` (rad, counter-clockwise from above) about the
    vertical line through ``centre``; returned for chaining."""
    mesh.rotate(_rotation_yz(0.0, angle), center=np.asarray(centre, float))
    return mesh


def tilt_back(meshes: Iterable[Mesh], angle: float, pivot: Sequence[float]) -> None:
    """Rotate ``meshes`` in place about the line through ``pivot`` parallel to y so that
    their upper parts move towards -x by ``angle`` (rad): a backrest's recline, a
    monitor's tilt."""
    rotation = _rotation_yz(-angle, 0.0)
    for mesh in meshes:
        mesh.rotate(rotation, center=np.asarray(pivot, float))


def assemble(
    label: str,
    kind: str,
    parts: Sequence[tuple[Mesh | Sequence[Mesh], Material]],
    attributes: dict | None = None,
) -> SimObject:
    """A SimObject from (mesh or meshes, material) pairs built standing on z = 0.

    The parts are shifted so that the centre of their joint bounding box is at x = y = 0;
    ``extent`` is that box's size. Generators build on the floor, so the lowest point
    must already be at z = 0 (within ``_FLOOR_TOLERANCE_M``; it is then set exactly) and
    height attributes (seat height, screen centre, ...) stay valid.
    """
    meshes = [
        (merge(mesh) if isinstance(mesh, Sequence) else mesh, material) for mesh, material in parts
    ]
    points = np.vstack([np.asarray(mesh.vertices) for mesh, _ in meshes])
    lo, hi = points.min(axis=0), points.max(axis=0)
    if abs(lo[2]) > _FLOOR_TOLERANCE_M:
        raise ValueError(f"{label}/{kind} was built with its lowest point at z = {lo[2]:.6f} m")
    shift = np.array([-(lo[0] + hi[0]) / 2, -(lo[1] + hi[1]) / 2, -lo[2]])
    built = []
    for mesh, material in meshes:
        mesh.translate(shift)
        mesh.compute_triangle_normals()
        mesh.compute_vertex_normals()
        built.append(Part(mesh=mesh, material=material))
    extent = hi - lo
    return SimObject(
        label=label,
        kind=kind,
        parts=built,
        extent=(float(extent[0]), float(extent[1]), float(extent[2])),
        attributes=dict(attributes or {}),
    )


def pick_kind(rng: np.random.Generator, kinds: tuple[str, ...], kind: str | None) -> str:
    """``kind`` checked against ``kinds``, or one of them drawn uniformly when None."""
    if kind is None:
        return kinds[int(rng.integers(len(kinds)))]
    if kind not in kinds:
        raise ValueError(f"unknown kind {kind!r}; expected one of {', '.join(kinds)}")
    return kind


def _mesh(vertices: np.ndarray, triangles: np.ndarray) -> Mesh:
    mesh = Mesh()
    mesh.vertices = o3d.utility.Vector3dVector(np.ascontiguousarray(vertices, float))
    mesh.triangles = o3d.utility.Vector3iVector(np.ascontiguousarray(triangles, np.int32))
    return mesh


def _rotation_yz(pitch: float, yaw: float) -> np.ndarray:
    """Rotation by ``pitch`` about y followed by ``yaw`` about z."""
    cp, sp, cy, sy = np.cos(pitch), np.sin(pitch), np.cos(yaw), np.sin(yaw)
    about_y = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    about_z = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    return about_z @ about_y


def _rotation_from_z(direction: np.ndarray) -> np.ndarray:
    """Rotation taking +z onto the unit vector ``direction`` (Rodrigues' formula)."""
    z = np.array([0.0, 0.0, 1.0])
    cos = float(np.dot(z, direction))
    if cos > 1 - 1e-12:
        return np.eye(3)
    if cos < -1 + 1e-12:
        return np.diag([1.0, -1.0, -1.0])
    axis = np.cross(z, direction)
    skew = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + skew + skew @ skew / (1 + cos)
