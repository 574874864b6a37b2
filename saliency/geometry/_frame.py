"""The shape's own principal frame: coordinates that turn with the shape.

A grid, a box or a voxel ordering laid out along the coordinate axes turns
against a shape that is rotated; laid out along the shape's principal axes
it turns with it. The frame of a point set (after the "PCA alignment" of
shape retrieval, e.g. Vranić & Saupe 2001):

1. origin at the centroid of the points;
2. axes the eigenvectors of the points' covariance, by decreasing variance;
3. each axis's sign chosen so that the third moment of the coordinates along
   it is positive (the longer tail points the positive way).

Rotating, translating or uniformly scaling the points leaves the frame
coordinates unchanged to round-off (scaled, for a scale). The frame is only
as well defined as the shape: two (nearly) equal principal variances leave
the axes in their plane free, and a (nearly) zero third moment leaves that
axis's sign free, so a shape with those symmetries is where a frame-based
construct can still move under rotation.
"""

from __future__ import annotations

import numpy as np

FRAMES = ("axes", "principal")
"""The frames a method's grid or box can be laid in: the coordinate axes (turn against the
shape) or the shape's principal axes (:func:`principal_frame`, turn with it)."""


def principal_frame(points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Centroid and principal axes of a point set, signs settled by the third moment.

    Parameters
    ----------
    points : (N, 3) float array, N >= 1

    Returns
    -------
    centroid : (3,) float64 array, point units
    axes : (3, 3) float64 array, orthonormal rows, by decreasing variance along
        them; the coordinates ``(points - centroid) @ axes.T`` have a
        non-negative sum of cubes in every column.
    """
    points = np.asarray(points, dtype=np.float64)
    centroid = points.mean(axis=0)
    centred = points - centroid
    variances, vectors = np.linalg.eigh(centred.T @ centred)
    axes = vectors[:, np.argsort(variances)[::-1]].T
    skew = ((centred @ axes.T) ** 3).sum(axis=0)
    return centroid, axes * np.where(skew < 0, -1.0, 1.0)[:, None]


def principal_coordinates(points: np.ndarray) -> np.ndarray:
    """(N, 3) float64 coordinates of ``points`` in their :func:`principal_frame`, point units."""
    centroid, axes = principal_frame(points)
    return (np.asarray(points, dtype=np.float64) - centroid) @ axes.T
