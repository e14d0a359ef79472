"""Which landmarks make Landmark MDS track full Isomap: R(4) of full classical MDS and of
Landmark MDS (METHOD section 6) with max-min and evenly spaced landmarks, on the exact
geodesics of a graph that `reseq export graph.art -o graph.csv` wrote.

    python bench/landmark_choice.py graph.csv [more.csv ...]

R(d) = 1 - rho^2 between geodesic and embedded distances over 2,000,000 random pairs
(seeded), so the figures are estimates of the all-pairs ones to about 1e-5.
"""
import sys

import numpy as np
import scipy.sparse as sp
import scipy.sparse.csgraph as cg
from scipy.sparse.linalg import eigsh


def main(paths):
    for path in paths:
        rows = np.loadtxt(path, delimiter=",", skiprows=1)
        a, b, w = rows[:, 0].astype(int), rows[:, 1].astype(int), rows[:, 2]
        ids = np.unique(np.r_[a, b])
        index = {v: i for i, v in enumerate(ids)}
        a = np.array([index[x] for x in a])
        b = np.array([index[x] for x in b])
        n = len(ids)
        g = sp.coo_matrix((np.r_[w, w], (np.r_[a, b], np.r_[b, a])), shape=(n, n)).tocsr()
        d = cg.dijkstra(g, directed=False)
        d = np.minimum(d, d.T)
        pairs = np.random.default_rng(1).integers(0, n, size=(2_000_000, 2))
        truth = d[pairs[:, 0], pairs[:, 1]]

        def r(y):
            e = np.linalg.norm(y[pairs[:, 0]] - y[pairs[:, 1]], axis=1)
            return 1 - np.corrcoef(truth, e)[0, 1] ** 2

        d2 = d**2
        bm = d2 - d2.mean(0)[None, :]
        bm -= bm.mean(1)[:, None]
        bm *= -0.5
        vals, vecs = eigsh(bm, k=4, which="LA")
        order = np.argsort(-vals)
        full = vecs[:, order] * np.sqrt(vals[order])
        del bm, d2

        def lmds(land):
            delta = d[land][:, land] ** 2
            mean = delta.mean(0)
            bl = -0.5 * (delta - delta.mean(0)[None, :] - delta.mean(1)[:, None] + delta.mean())
            v, e = np.linalg.eigh(bl)
            top = np.argsort(-v)[:4]
            return -0.5 * (d[land] ** 2 - mean[:, None]).T @ (e[:, top] / np.sqrt(v[top]))

        def max_min(k):
            chosen = [int(np.argmax(d[0]))]
            near = d[chosen[0]].copy()
            for _ in range(k - 1):
                chosen.append(int(np.argmax(near)))
                near = np.minimum(near, d[chosen[-1]])
            return np.array(chosen)

        line = [f"{path}: {n} nodes, full R(4) {r(full):.5f}"]
        for k in [100, 500]:
            if k < n:
                even = np.arange(k) * n // k
                line.append(f"L={k}: max-min {r(lmds(max_min(k))):.5f}, even {r(lmds(even)):.5f}")
        print("; ".join(line), flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
