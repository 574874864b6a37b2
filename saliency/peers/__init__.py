"""The peer methods the paper is compared with, one private module each.

Baselines: ``_random`` (RS) and ``_uniform`` (the constant map). Point-set
methods: ``_cluster`` (CS, with its supervoxel clustering ``_supervoxels``),
``_pca`` (PS), ``_shtrom`` (LS), ``_covariance`` (PW). Mesh methods:
``_spectral`` (SS) and ``_lee`` (Lee); the seed's Zernike-descriptor mesh
methods ``_tao`` (Tao 2015), ``_liu`` (Liu 2016; the two share
``_zernike_patches``) and ``_wu`` (Wu 2013), which also run on bare clouds
over a k-nearest graph; ``_leifman`` (Leifman 2012: spin-image distinctness,
extremities of a landmark-MDS embedding, association along the surface).
``_distinctness`` is the Goferman-style distinctness kernel LS and Leifman
share. Their shared geometry (neighbourhoods, normals, FPFH, mesh
operators) is :mod:`saliency.geometry`.
"""

from saliency.peers._cluster import ClusterSaliency
from saliency.peers._covariance import CovarianceSaliency
from saliency.peers._lee import LeeSaliency
from saliency.peers._leifman import LeifmanSaliency
from saliency.peers._liu import LiuSaliency
from saliency.peers._pca import PcaSaliency
from saliency.peers._random import RandomSaliency
from saliency.peers._shtrom import ShtromSaliency
from saliency.peers._spectral import SpectralSaliency
from saliency.peers._tao import TaoSaliency
from saliency.peers._uniform import UniformSaliency
from saliency.peers._wu import WuSaliency

__all__ = [
    "ClusterSaliency",
    "CovarianceSaliency",
    "LeeSaliency",
    "LeifmanSaliency",
    "LiuSaliency",
    "PcaSaliency",
    "RandomSaliency",
    "ShtromSaliency",
    "SpectralSaliency",
    "TaoSaliency",
    "UniformSaliency",
    "WuSaliency",
]
