"""PS: the PCA-based FPFH baseline of Tasse, Kosinka & Dodgson 2016.

Each point's FPFH (``r = 0.01 R``, computed as for CS, see
:func:`saliency.geometry.point_set_fpfh`) is projected on the first principal
axis of all the model's descriptors (centred, as the authors'
``reduceDimension`` does); the saliency is the absolute value of that
coordinate, min-max normalised. The authors' code negates the coordinate
instead; its sign is that of an arbitrary SVD vector, so the absolute value
(docs/PROTOCOL.md §5) is the reproducible form: points far from the typical
descriptor, on either side, are salient.
"""

from __future__ import annotations

from numbers import Real
from typing import ClassVar

import numpy as np

from saliency.base import SaliencyMethod, minmax
from saliency.geometry import ShapeGeometry, one_blas_thread
from saliency.params import Boolean, Interval, ParameterConstraints


class PcaSaliency(SaliencyMethod):
    """FPFH projected on its first principal axis (PS).

    Parameters
    ----------
    radius : float
        FPFH radius as a fraction of the bounding radius ``R``, 0.01
        (docs/PROTOCOL.md §5).
    absolute_features : bool
        Absolute pair features in the FPFH, as in the authors' code (True).
    """

    name = "ps"
    min_points = 16
    _parameter_constraints: ClassVar[ParameterConstraints] = {
        "radius": [Interval(Real, 0, None, closed="neither")],
        "absolute_features": [Boolean()],
    }

    def __init__(self, radius: float = 0.01, absolute_features: bool = True):
        self.radius = radius
        self.absolute_features = absolute_features

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        unit = shape.normalised()  # at R = 1, shared with LS
        descriptors = unit.point_set_fpfh(self.radius, bool(self.absolute_features)).descriptors
        return minmax(np.abs(first_principal_coordinate(descriptors)))


def first_principal_coordinate(data: np.ndarray) -> np.ndarray:
    """Coordinate of each centred row of ``data`` (M, D) on the first principal axis -> (M,).

    The sign is fixed so that the largest-magnitude coordinate is positive
    (a principal axis has no sign of its own). All zeros for data constant up
    to round-off (every centred entry within ``1e-12`` of the data's largest
    magnitude, the test SCS's ``standard`` scaling uses): such data has no
    principal axis, and the leading eigenvector of its scatter would be that
    of the round-off, a different map after any jitter of 1e-12. This is the
    case of the smooth blobs, whose FPFH all fall in the same bins (CS returns
    its constant map there for the same reason). The axis is the leading
    eigenvector of the (D, D) scatter matrix (the first right singular vector
    of the centred data, without its (M, D) SVD).
    """
    centred = data - data.mean(axis=0)
    if np.abs(centred).max(initial=0.0) <= 1e-12 * np.abs(data).max(initial=0.0):
        return np.zeros(len(data))
    # D = 33 columns: too small for BLAS threads to pay (on a busy machine they cost 100x)
    with one_blas_thread():
        axis = np.linalg.eigh(centred.T @ centred)[1][:, -1]
        coordinate = centred @ axis
    return coordinate * (1.0 if coordinate[np.argmax(np.abs(coordinate))] >= 0 else -1.0)
