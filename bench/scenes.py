"""Benchmark inputs: an analytic room seen by the rotating laser of paper 000."""

from __future__ import annotations

import numpy as np

from models.scan.polar import PolarScan


def room_scan(
    n_beam: int = 361, n_rot: int = 400, hole_fraction: float = 0.05, seed: int = 0
) -> PolarScan:
    """A 8 x 6 x 3 m box room from a scanner 1 m above the floor, off centre.

    ``n_beam`` beams over [-90, 90] deg, ``n_rot`` platform steps over 360 deg; ranges
    are exact ray-box intersections with 1 cm Gaussian noise, and ``hole_fraction`` of
    the returns are dropped in small clusters (as dark or grazing surfaces do).
    """
    rng = np.random.default_rng(seed)
    theta = np.deg2rad(np.linspace(-90, 90, n_beam))
    phi = np.deg2rad(np.linspace(0, 360, n_rot, endpoint=False))
    direction = np.stack(
        np.broadcast_arrays(
            np.cos(theta)[None, :] * np.sin(phi)[:, None],
            np.cos(theta)[None, :] * np.cos(phi)[:, None],
            np.sin(theta)[None, :],
        ),
        axis=-1,
    )
    origin = np.array([1.5, -0.5, 1.0])
    low, high = np.array([-4.0, -3.0, 0.0]), np.array([4.0, 3.0, 3.0])
    with np.errstate(divide="ignore", invalid="ignore"):
        exits = np.where(direction > 0, (high - origin) / direction, (low - origin) / direction)
    rho = np.nanmin(np.where(exits > 0, exits, np.inf), axis=-1)
    rho = rho + rng.normal(0, 0.01, rho.shape)
    seeds = rng.random(rho.shape) < hole_fraction / 9
    holes = np.zeros_like(seeds)
    for d_row in (-1, 0, 1):
        for d_col in (-1, 0, 1):
            holes |= np.roll(np.roll(seeds, d_row, 0), d_col, 1)
    rho[holes] = 0.0
    return PolarScan(range=rho.astype(np.float32), theta=theta, phi=phi)
