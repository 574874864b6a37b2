"""What every saliency method shares: parameters in ``__init__``, work in :meth:`compute`.

A method never sees ground truth: it gets points (and faces, when the model is
a mesh and the method needs them) and returns one value per point in [0, 1].
"""

from __future__ import annotations

import inspect
from typing import Any, ClassVar

import numpy as np

from saliency.geometry import ShapeGeometry
from saliency.params import ParameterConstraints, parse_params, validate_params


class SaliencyMethod:
    """Base class, after scikit-learn's estimator conventions.

    Subclasses declare every parameter as a keyword argument of ``__init__``
    with its default and store it under the same attribute name, declare
    what each parameter may be in ``_parameter_constraints`` (the vocabulary
    of :mod:`saliency.params`), and implement :meth:`_compute`.
    :meth:`get_params` then lists the parameters (used for cache keys and
    result tables), :meth:`parse_params` reads them from text, and
    :meth:`compute` validates the parameters and the input before calling
    :meth:`_compute`.

    Class attributes
    ----------------
    name : str
        Registry name (``"scs"``, ``"rs"``, ...).
    needs_faces : bool
        True for mesh methods (they raise ``ValueError`` on a bare cloud).
    cloud_variant : bool
        True for mesh methods that run on a bare cloud through a documented
        point-cloud variant (a k-nearest graph in place of the mesh edges);
        they are not point-set methods (benchmarks of the point methods
        leave them out).
    min_points : int
        Fewest points the method accepts.
    _parameter_constraints : dict
        Parameter name -> list of allowed kinds (:mod:`saliency.params`),
        one entry per ``__init__`` parameter.
    """

    name: ClassVar[str] = ""
    needs_faces: ClassVar[bool] = False
    cloud_variant: ClassVar[bool] = False
    min_points: ClassVar[int] = 4
    _parameter_constraints: ClassVar[ParameterConstraints] = {}

    @classmethod
    def param_names(cls) -> list[str]:
        signature = inspect.signature(cls.__init__)
        return [p for p in signature.parameters if p != "self"]

    def get_params(self) -> dict[str, Any]:
        """Parameters as given to ``__init__`` (name -> value)."""
        return {name: getattr(self, name) for name in self.param_names()}

    @classmethod
    def map_identity(cls, params: dict[str, Any]) -> dict[str, Any]:
        """The parameters that decide the map, for a cache key: all of ``params``
        (:meth:`get_params`) unless a method knows some of them do not."""
        return params

    @classmethod
    def check_params(cls, params: dict[str, Any], context: str = "") -> None:
        """Check names and values of ``params`` (any subset) against ``_parameter_constraints``.

        Raises
        ------
        ValueError
            An unknown name, a wrong type or an out-of-range value; the
            message names the method, the parameter and what is allowed.
        """
        validate_params(cls.name, cls._parameter_constraints, params, context)

    @classmethod
    def parse_params(cls, texts: dict[str, str]) -> dict[str, Any]:
        """Parameter values from their text (:func:`saliency.params.parse_params`).

        ``{"suppression": "false"}`` -> ``{"suppression": False}``; raises
        ``ValueError`` for an unknown name or text that is no allowed value.
        """
        return parse_params(cls.name, cls._parameter_constraints, texts)

    def set_params(self, **params: Any) -> SaliencyMethod:
        self.check_params(params)
        for key, value in params.items():
            setattr(self, key, value)
        return self

    def __repr__(self) -> str:
        args = ", ".join(f"{k}={v!r}" for k, v in self.get_params().items())
        return f"{type(self).__name__}({args})"

    def compute(
        self, points: np.ndarray, faces: np.ndarray | None = None, *,
        geometry: ShapeGeometry | None = None,
    ) -> np.ndarray:
        """Saliency of every point.

        Parameters
        ----------
        points : (N, 3) float array
            Coordinates, any units.
        faces : (F, 3) int array, optional
            Triangles over ``points`` (required when ``needs_faces``).
        geometry : ShapeGeometry, optional
            The shape's geometry, shared with other methods run on it (the
            runner builds one per model); it must hold ``points`` and
            ``faces``. Default: built here.

        Returns
        -------
        (N,) float64 array in [0, 1], in the order of ``points``.

        Raises
        ------
        ValueError
            A parameter outside ``_parameter_constraints``, or bad input
            (see :meth:`shape_of`).
        """
        self.check_params(self.get_params())
        shape = self.shape_of(points, faces, geometry)
        result = np.asarray(self._compute(shape), dtype=np.float64)
        if result.shape != (shape.n_points,):
            raise RuntimeError(
                f"{self.name}: returned shape {result.shape}, expected ({shape.n_points},)"
            )
        return result

    __call__ = compute

    def shape_of(
        self, points: np.ndarray, faces: np.ndarray | None, geometry: ShapeGeometry | None
    ) -> ShapeGeometry:
        """The checked :class:`ShapeGeometry` of the input (``geometry`` or a new one).

        Raises
        ------
        ValueError
            Invalid points or faces, fewer than ``min_points`` points, no
            faces for a ``needs_faces`` method, or a ``geometry`` of another shape.
        """
        if geometry is None:
            shape = ShapeGeometry(points, faces, min_points=self.min_points)
        else:
            if not geometry.matches(points, faces):
                raise ValueError("geometry: it is not the geometry of the given points and faces")
            if geometry.n_points < self.min_points:
                raise ValueError(
                    f"points: {geometry.n_points} points, fewer than the {self.min_points} "
                    "required"
                )
            shape = geometry
        faces = shape.faces
        if self.needs_faces and (faces is None or len(faces) == 0):
            raise ValueError(
                f"method {self.name!r} needs a triangle mesh, but got a bare point cloud "
                "(no faces)"
            )
        return shape

    def compute_grid(
        self, points: np.ndarray, faces: np.ndarray | None, grid: list[dict[str, Any]], *,
        geometry: ShapeGeometry | None = None,
    ) -> list[np.ndarray]:
        """Maps for several parameter settings of this method (a sweep).

        The base implementation computes each setting from scratch on one
        shared :class:`ShapeGeometry`; methods whose expensive part does not
        depend on the swept parameters (SCS's features and dictionaries do
        not depend on ``lam`` or ``fusion``) override it to reuse that part.

        Parameters
        ----------
        grid : list of dict
            Each dict overrides some of this method's parameters.
        geometry : ShapeGeometry, optional
            As for :meth:`compute`.

        Returns
        -------
        list of (N,) float64 arrays, one per grid entry.
        """
        base = self.get_params()
        for overrides in grid:
            self.check_params({**base, **overrides}, "grid: ")
        shape = self.shape_of(points, faces, geometry)
        maps = []
        for overrides in grid:
            method = type(self)(**{**base, **overrides})
            maps.append(method.compute(points, faces, geometry=shape))
        return maps

    def _compute(self, shape: ShapeGeometry) -> np.ndarray:
        """The map of ``shape`` (checked by :meth:`shape_of`): (N,) values in [0, 1]."""
        raise NotImplementedError


def minmax(values: np.ndarray) -> np.ndarray:
    """Min–max normalise to [0, 1]; a constant array maps to zeros.

    Parameters
    ----------
    values : (N,) float array

    Returns
    -------
    (N,) float64 array in [0, 1]
    """
    values = np.asarray(values, dtype=np.float64)
    low, high = values.min(), values.max()
    span = high - low
    if not np.isfinite(span) or span <= 0:
        return np.zeros_like(values)
    return (values - low) / span
