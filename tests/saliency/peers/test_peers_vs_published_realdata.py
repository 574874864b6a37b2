"""Each peer method's map on a real mesh correlates with Tasse 2016's published CS map
by a margin more than the random baseline's does (a check that the port is not noise)."""

from __future__ import annotations

import numpy as np
import pytest

from datasets.io import read_points, read_val
from saliency import make_method


@pytest.mark.realdata
@pytest.mark.parametrize(("name", "params", "model_id", "margin"), [
    ("lee", {}, "336", 0.4),
    ("leifman", {}, "336", 0.2),
    ("ls", {}, "47", 0.1),
    ("ps", {}, "47", 0.3),
    ("pw", {}, "336", 0.5),
    ("ss", {"max_vertices": 1000}, "381", 0.3),
])
def test_correlates_with_published_cs_more_than_random(shared_data, name, params, model_id,
                                                        margin):
    vertices, faces = read_points(shared_data / "shrec07-psb" / "Meshes" / f"{model_id}.off")
    published = read_val(shared_data / "tasse2016" / "CS" / "Saliency" / f"{model_id}.val",
                         len(vertices))
    saliency = make_method(name, **params).compute(vertices, faces)
    rs = make_method("rs").compute(vertices, faces)
    assert np.corrcoef(saliency, published)[0, 1] > np.corrcoef(rs, published)[0, 1] + margin
