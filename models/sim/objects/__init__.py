"""Procedural furniture, clutter and people for the simulated world.

Each generator ``make_<label>(rng, kind=None) -> SimObject`` builds one object in its
own frame (origin at the centre of its footprint on the floor, +x its front, +z up,
metres; see models/sim/world.py) with ``position = (0, 0, 0)`` and ``yaw = 0``; scenes
place it. ``kind`` picks the variant (drawn uniformly from :data:`OBJECT_KINDS` when
None); the same generator state always gives byte-identical meshes. The dimension
ranges of each kind are documented in the module that builds it.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from models.sim.objects.clutter import (
    BIN_KINDS,
    BOX_KINDS,
    CABINET_KINDS,
    PLANT_KINDS,
    SHELF_KINDS,
    make_bin,
    make_box,
    make_cabinet,
    make_plant,
    make_shelf,
)
from models.sim.objects.fixtures import DOOR_KINDS, RADIATOR_KINDS, make_door, make_radiator
from models.sim.objects.people import PERSON_KINDS, make_person
from models.sim.objects.screens import MONITOR_KINDS, make_monitor
from models.sim.objects.seating import CHAIR_KINDS, SOFA_KINDS, make_chair, make_sofa
from models.sim.objects.tables import DESK_KINDS, make_desk
from models.sim.world import SimObject

ObjectGenerator = Callable[[np.random.Generator, str | None], SimObject]

_GENERATORS: dict[str, tuple[ObjectGenerator, tuple[str, ...]]] = {
    "chair": (make_chair, CHAIR_KINDS),
    "monitor": (make_monitor, MONITOR_KINDS),
    "desk": (make_desk, DESK_KINDS),
    "sofa": (make_sofa, SOFA_KINDS),
    "cabinet": (make_cabinet, CABINET_KINDS),
    "shelf": (make_shelf, SHELF_KINDS),
    "box": (make_box, BOX_KINDS),
    "bin": (make_bin, BIN_KINDS),
    "plant": (make_plant, PLANT_KINDS),
    "door": (make_door, DOOR_KINDS),
    "radiator": (make_radiator, RADIATOR_KINDS),
    "person": (make_person, PERSON_KINDS),
}

#: The variants each label's generator can build.
OBJECT_KINDS: dict[str, tuple[str, ...]] = {
    label: kinds for label, (_, kinds) in _GENERATORS.items()
}


def make_object(label: str, rng: np.random.Generator, kind: str | None = None) -> SimObject:
    """An object of ``label`` (a key of :data:`OBJECT_KINDS`) and ``kind`` (one of its
    kinds, drawn uniformly when None)."""
    try:
        generator, _ = _GENERATORS[label]
    except KeyError:
        raise ValueError(
            f"no generator for label {label!r}; known: {', '.join(_GENERATORS)}"
        ) from None
    return generator(rng, kind)


__all__ = [
    "OBJECT_KINDS",
    "make_bin",
    "make_box",
    "make_cabinet",
    "make_chair",
    "make_desk",
    "make_door",
    "make_monitor",
    "make_object",
    "make_person",
    "make_plant",
    "make_radiator",
    "make_shelf",
    "make_sofa",
]
