"""Ray casting against a scene with Open3D's RaycastingScene, returning what each ray
hit: distance, instance, material, surface normal."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import open3d as o3d

from models.sim.world import Material, Scene


@dataclass(frozen=True)
class Hits:
    """Per-ray results, each of shape (n_rays, ...).

    ``distance``: metres along the unit direction, inf for a miss. ``instance``: index
    of the hit object in ``scene.objects``, -1 for a miss. ``material``: index into
    :attr:`RayCaster.materials`, -1 for a miss. ``normal``: unit surface normal (n, 3)
    facing the ray (dot with the direction <= 0), world frame.
    """

    distance: np.ndarray
    instance: np.ndarray
    material: np.ndarray
    normal: np.ndarray

    @property
    def hit(self) -> np.ndarray:
        return self.instance >= 0

    def points(self, origins: np.ndarray, directions: np.ndarray) -> np.ndarray:
        """Hit points (n, 3), NaN for misses."""
        with np.errstate(invalid="ignore"):
            points = origins + directions * self.distance[:, None]
        points[~self.hit] = np.nan
        return points


class RayCaster:
    """A scene loaded into Open3D's ray casting structure (built once, cast many times).

    ``materials``: every distinct part material, in the order ``Hits.material`` indexes.
    ``exclude``: instance ids left out (e.g. to measure an object's unoccluded view).
    """

    def __init__(self, scene: Scene, exclude: frozenset[int] = frozenset(), only=None):
        self._raycasting = o3d.t.geometry.RaycastingScene()
        self.materials: list[Material] = []
        material_index: dict[Material, int] = {}
        geometry_instance, geometry_material = [], []
        for instance, obj in enumerate(scene.objects):
            if instance in exclude or (only is not None and instance not in only):
                continue
            for mesh, material in obj.world_meshes():
                if not mesh.has_triangles():
                    continue
                if material not in material_index:
                    material_index[material] = len(self.materials)
                    self.materials.append(material)
                geometry_id = self._raycasting.add_triangles(
                    o3d.t.geometry.TriangleMesh.from_legacy(mesh)
                )
                assert geometry_id == len(geometry_instance)  # ids are consecutive
                geometry_instance.append(instance)
                geometry_material.append(material_index[material])
        self._instance = np.array(geometry_instance + [-1], dtype=np.int32)
        self._material = np.array(geometry_material + [-1], dtype=np.int32)

    def cast(self, origins: np.ndarray, directions: np.ndarray) -> Hits:
        """Cast rays from ``origins`` (n, 3) along unit ``directions`` (n, 3), metres."""
        origins = np.broadcast_to(np.asarray(origins, np.float32), directions.shape)
        rays = np.concatenate([origins, directions.astype(np.float32)], axis=1)
        result = self._raycasting.cast_rays(o3d.core.Tensor(np.ascontiguousarray(rays)))
        distance = result["t_hit"].numpy().astype(np.float64)
        geometry = result["geometry_ids"].numpy().astype(np.int64)
        missed = ~np.isfinite(distance)
        geometry[missed] = -1  # Open3D's INVALID_ID; index -1 is the "miss" entry
        normal = result["primitive_normals"].numpy().astype(np.float64)
        facing = np.einsum("ij,ij->i", normal, directions) > 0
        normal[facing] *= -1
        return Hits(
            distance=np.where(missed, np.inf, distance),
            instance=self._instance[geometry],
            material=self._material[geometry],
            normal=normal,
        )
