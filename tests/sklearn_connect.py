"""Writes tests/fixtures/sklearn_connect.json: scikit-learn's Isomap geodesics on a small
library that k = 4 disconnects (three well separated clusters of 3-D points), the known
answer of `--connect` (tests/real_clips.rs, `connect_matches_scikit_learn_geodesics`).

Run once from the repository root: python3 tests/sklearn_connect.py (scikit-learn >= 1.2,
whose Isomap joins components by `sklearn.utils.graph._fix_connected_components`).
"""
import json
import warnings

import numpy as np
import sklearn
from sklearn.manifold import Isomap

rng = np.random.default_rng(20261216)
centres = np.array([[0.0, 0.0, 0.0], [10.0, 1.0, 0.0], [3.0, 12.0, 4.0]])
sizes = [14, 9, 11]
X = np.vstack([c + rng.normal(scale=1.0, size=(s, 3)) for c, s in zip(centres, sizes)])
# Interleave the clusters so that component numbering by lowest frame is exercised.
X = X[rng.permutation(len(X))]
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    iso = Isomap(n_neighbors=4, n_components=2, path_method="D", eigen_solver="dense").fit(X)
assert any("connected components" in str(w.message) for w in caught), "not disconnected"
out = {
    "generator": "tests/sklearn_connect.py",
    "sklearn": sklearn.__version__,
    "n_neighbors": 4,
    "points": X.tolist(),
    "geodesics": iso.dist_matrix_.tolist(),
}
with open("tests/fixtures/sklearn_connect.json", "w") as f:
    json.dump(out, f, indent=0)
    f.write("\n")
print(f"{len(X)} points, sklearn {sklearn.__version__}")
