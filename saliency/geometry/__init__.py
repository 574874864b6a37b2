"""The geometry layer every method and metric shares.

:class:`ShapeGeometry` is one shape's geometry, computed lazily and once per
parameter set: the runner builds it once per model and hands it to every
method. The functions below are its kernels, usable on their own.

* ``_points``: validation, scale normalisation and canonical order of raw point sets;
* ``_neighbour_search``: ball and k-nearest searches on a uniform grid;
* ``_neighbourhoods``: radius and k-nearest neighbourhoods (CSR) and their reductions;
* ``_normals``: PCA frames and consistently oriented normals;
* ``_frame``: the shape's own principal frame (axes that turn with the shape);
* ``_curvature``: quadric height-field fits (Gaussian and mean curvature);
* ``_fpfh``: Fast Point Feature Histograms and chi-square distances;
* ``_mesh``: mesh operators (edges, cotangent Laplacian, mean curvature,
  Gaussian-weighted averages, vertex-clustering simplification);
* ``_zernike``: Zernike height-map descriptors of neighbourhoods (Maximo et al. 2011);
* ``_surface_graph``: the surface graph (mesh edges or symmetrised k-NN, edge
  lengths, optionally joined into one piece);
* ``_geodesics``: shortest paths on it (farthest-point geodesic landmarks,
  Dijkstra in numba) and landmark MDS;
* ``_sampling``: farthest-point sampling, and values carried back from a
  sample by inverse-distance weighting;
* ``_patches``: the over-segmentation of the surface graph into connected
  patches, and Laplacian smoothing on it;
* ``_feature_graph``: k-nearest affinity graphs in a descriptor space;
* ``_areas``: triangle, vertex and total areas, and the point-cloud estimate;
* ``_spin_images``: Johnson & Hebert's spin images;
* ``_small_linalg``: tiny dense algebra inside numba kernels;
* ``_row_blocks``: row-wise kernels over blocks of rows in threads, one BLAS
  thread, side jobs;
* ``_shape``: :class:`ShapeGeometry`.
"""

from saliency.geometry._areas import (
    AREA_NEIGHBOURS,
    estimated_point_areas,
    estimated_surface_area,
    surface_area,
    triangle_areas,
    vertex_areas,
)
from saliency.geometry._curvature import (
    quadric_coefficients,
    quadric_curvatures,
    quadric_residuals,
)
from saliency.geometry._feature_graph import components_with, feature_affinity_graph
from saliency.geometry._fpfh import (
    MIN_DENSITY,
    N_BINS,
    N_FEATURES,
    PointSetDescriptors,
    chi_square,
    chi_square_pairs,
    chi_square_rows,
    density_neighbours,
    feature_bins,
    fpfh,
    normalise_subhistograms,
    pair_features,
    spfh,
)
from saliency.geometry._frame import FRAMES, principal_coordinates, principal_frame
from saliency.geometry._geodesics import geodesic_landmarks, landmark_mds
from saliency.geometry._mesh import (
    SimplifiedMesh,
    cluster_simplify,
    cotangent_laplacian,
    gaussian_weighted_average,
    gaussian_weighted_averages,
    mean_curvature,
    mesh_edges,
    vertex_adjacency,
    vertex_normals,
)
from saliency.geometry._neighbour_search import (
    PointGrid,
    ball_counts,
    ball_members,
    build_grid,
    floored_balls,
    in_cell_order,
    kth_neighbour_distances,
    runs_in_reach,
    squared_distance,
)
from saliency.geometry._neighbourhoods import (
    RADIUS_SLACK,
    Neighbourhoods,
    ball_neighbourhoods,
    effective_radii,
    floored_grid,
    knn_neighbourhoods,
    neighbourhood_grid,
    radius_neighbourhoods,
    tie_ordered_nearest,
)
from saliency.geometry._normals import neighbourhood_covariances, orient_normals, pca_frames
from saliency.geometry._patches import (
    over_segment,
    patch_adjacency,
    patch_means,
    smooth_on_graph,
    spread_patch_values,
)
from saliency.geometry._points import (
    bounding_radius,
    canonical_order,
    column_extremes,
    normalise_scale,
    validate_faces,
    validate_points,
)
from saliency.geometry._row_blocks import (
    SideJobs,
    kernel_threads,
    one_blas_thread,
    over_row_blocks,
    read_only,
    row_blocks,
    stable_argsort,
    stacked_over_row_blocks,
)
from saliency.geometry._sampling import (
    FARTHEST_TIE,
    farthest_point_sampling,
    interpolate_from_sample,
)
from saliency.geometry._shape import SURFACE_NEIGHBOURS, ShapeGeometry
from saliency.geometry._small_linalg import cholesky_solve, symmetric_eigen_3x3
from saliency.geometry._spin_images import ball_spin_images, spin_images
from saliency.geometry._surface_graph import knn_adjacency, surface_graph
from saliency.geometry._zernike import (
    disk_cells,
    zernike_basis,
    zernike_descriptors,
    zernike_moments,
    zernike_orders,
    zernike_radial,
)

__all__ = [
    "AREA_NEIGHBOURS",
    "FARTHEST_TIE",
    "FRAMES",
    "MIN_DENSITY",
    "N_BINS",
    "N_FEATURES",
    "RADIUS_SLACK",
    "SURFACE_NEIGHBOURS",
    "Neighbourhoods",
    "PointGrid",
    "PointSetDescriptors",
    "ShapeGeometry",
    "SideJobs",
    "SimplifiedMesh",
    "ball_counts",
    "ball_members",
    "ball_neighbourhoods",
    "ball_spin_images",
    "bounding_radius",
    "build_grid",
    "canonical_order",
    "chi_square",
    "chi_square_pairs",
    "chi_square_rows",
    "cholesky_solve",
    "cluster_simplify",
    "column_extremes",
    "components_with",
    "cotangent_laplacian",
    "density_neighbours",
    "disk_cells",
    "effective_radii",
    "estimated_point_areas",
    "estimated_surface_area",
    "farthest_point_sampling",
    "feature_affinity_graph",
    "feature_bins",
    "floored_balls",
    "floored_grid",
    "fpfh",
    "gaussian_weighted_average",
    "gaussian_weighted_averages",
    "geodesic_landmarks",
    "in_cell_order",
    "interpolate_from_sample",
    "kernel_threads",
    "knn_adjacency",
    "knn_neighbourhoods",
    "kth_neighbour_distances",
    "landmark_mds",
    "mean_curvature",
    "mesh_edges",
    "neighbourhood_covariances",
    "neighbourhood_grid",
    "normalise_scale",
    "normalise_subhistograms",
    "one_blas_thread",
    "orient_normals",
    "over_row_blocks",
    "over_segment",
    "pair_features",
    "patch_adjacency",
    "patch_means",
    "pca_frames",
    "principal_coordinates",
    "principal_frame",
    "quadric_coefficients",
    "quadric_curvatures",
    "quadric_residuals",
    "radius_neighbourhoods",
    "read_only",
    "row_blocks",
    "runs_in_reach",
    "smooth_on_graph",
    "spfh",
    "spin_images",
    "spread_patch_values",
    "squared_distance",
    "stable_argsort",
    "stacked_over_row_blocks",
    "surface_area",
    "surface_graph",
    "symmetric_eigen_3x3",
    "tie_ordered_nearest",
    "triangle_areas",
    "validate_faces",
    "validate_points",
    "vertex_adjacency",
    "vertex_areas",
    "vertex_normals",
    "zernike_basis",
    "zernike_descriptors",
    "zernike_moments",
    "zernike_orders",
    "zernike_radial",
]
