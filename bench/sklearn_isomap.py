"""scikit-learn's Isomap on reseq's features, timed, and the comparisons of bench/README.md.

Usage: sklearn_isomap.py FEATURES.npy OUT.json [--no-fit] [--geodesics G.npy]
       [--embedding NAME=E.npy ...] [--curve]

Fits Isomap(n_neighbors=10, n_components=4, path_method='D', eigen_solver='arpack') unless
--no-fit, records the fit's wall clock and the peak RSS at the end of the fit (ru_maxrss, so the
comparisons below do not count), then:
- the residual variance 1 - rho^2 of sklearn's embedding against its dist_matrix_ (all n^2
  entries, diagonal included, as reseq and Tenenbaum's Isomap.m compute it);
- the same figure for each --embedding (reseq's, first 4 coordinates) against dist_matrix_;
- the largest relative difference |G_reseq - G_sklearn| / G_sklearn over the off-diagonal
  entries, when --geodesics is given;
- with --curve, the reference residual-variance curve R(1..10) against dist_matrix_: the top 10
  eigenpairs of B = -1/2 J G^2 J by ARPACK (to its default tolerance), Y_d their first d
  coordinates, R(d) = 1 - rho^2 of G and Y_d's distances (after the timed fit, so not timed).
Everything is chunked by rows so that the comparisons add little memory.
"""
import time

# The process's own clock from here (before numpy and sklearn are imported): the time to the
# end of the fit is the end-to-end figure, without the comparisons that follow it.
T_START = time.perf_counter()

import json
import resource
import sys

import numpy as np


def residual_variance(G, Y, chunk=512):
    """1 - rho^2 of the entries of G (n x n) and the Euclidean distances of Y's rows."""
    n = G.shape[0]
    Y = np.ascontiguousarray(Y, dtype=np.float64)
    sq = (Y * Y).sum(axis=1)

    def dist(lo, hi):
        d2 = sq[lo:hi, None] + sq[None, :] - 2.0 * (Y[lo:hi] @ Y.T)
        d = np.sqrt(np.maximum(d2, 0.0))
        d[np.arange(hi - lo), np.arange(lo, hi)] = 0.0
        return d

    sx = sy = 0.0
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        sx += float(np.asarray(G[lo:hi], dtype=np.float64).sum())
        sy += float(dist(lo, hi).sum())
    mx, my = sx / (n * n), sy / (n * n)
    sxx = syy = sxy = 0.0
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        dx = np.asarray(G[lo:hi], dtype=np.float64) - mx
        dy = dist(lo, hi) - my
        sxx += float((dx * dx).sum())
        syy += float((dy * dy).sum())
        sxy += float((dx * dy).sum())
    return 1.0 - sxy * sxy / (sxx * syy)


def max_relative_difference(A, B, chunk=512):
    n = B.shape[0]
    worst = 0.0
    worst_abs = 0.0
    for lo in range(0, n, chunk):
        hi = min(n, lo + chunk)
        a = np.asarray(A[lo:hi], dtype=np.float64)
        b = np.asarray(B[lo:hi], dtype=np.float64)
        diff = np.abs(a - b)
        worst_abs = max(worst_abs, float(diff.max()))
        mask = b > 0
        if mask.any():
            worst = max(worst, float((diff[mask] / b[mask]).max()))
    return worst, worst_abs


def reference_curve(G, dims=10):
    """R(1..dims) of classical MDS on the geodesics G: top eigenpairs of -1/2 J G^2 J."""
    from scipy.sparse.linalg import eigsh
    B = np.asarray(G, dtype=np.float64) ** 2
    B -= B.mean(axis=0, keepdims=True)
    B -= B.mean(axis=1, keepdims=True)
    B *= -0.5
    values, vectors = eigsh(B, k=dims, which="LA")
    del B
    order = np.argsort(values)[::-1]
    values, vectors = values[order], vectors[:, order]
    Y = vectors * np.sqrt(np.maximum(values, 0.0))
    return [residual_variance(G, Y[:, :d]) for d in range(1, dims + 1)]


def main():
    args = sys.argv[1:]
    features, out = args[0], args[1]
    rest = args[2:]
    fit = "--no-fit" not in rest
    geodesics = None
    embeddings = {}
    i = 0
    while i < len(rest):
        if rest[i] == "--geodesics":
            geodesics = rest[i + 1]
            i += 2
        elif rest[i] == "--embedding":
            name, path = rest[i + 1].split("=", 1)
            embeddings[name] = path
            i += 2
        else:
            i += 1

    X = np.load(features)
    result = {"n": int(X.shape[0]), "dim": int(X.shape[1])}
    import sklearn
    import scipy
    import threadpoolctl

    result["versions"] = {
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "sklearn": sklearn.__version__,
    }
    result["blas_threads"] = [
        {"api": p["internal_api"], "threads": p["num_threads"]}
        for p in threadpoolctl.threadpool_info()
    ]
    if not fit and geodesics is not None:
        # No sklearn: score the embeddings against reseq's own geodesics.
        G = np.load(geodesics, mmap_mode="r")
        for name, path in embeddings.items():
            E = np.load(path)
            result["residual_variance_" + name] = residual_variance(G, E[:, :4])
    if fit:
        from sklearn.manifold import Isomap

        t0 = time.perf_counter()
        iso = Isomap(n_neighbors=10, n_components=4, path_method="D", eigen_solver="arpack")
        Y = iso.fit_transform(X)
        result["fit_seconds"] = time.perf_counter() - t0
        result["seconds_to_fit_end"] = time.perf_counter() - T_START
        result["fit_peak_rss_bytes"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
        G = iso.dist_matrix_
        result["residual_variance"] = residual_variance(G, Y)
        # sklearn's kNN graph: how many stored edges, to compare with reseq's union graph.
        graph = iso.nbrs_.kneighbors_graph(None, n_neighbors=10, mode="distance")
        sym = graph.maximum(graph.T)
        result["union_graph_edges"] = int(sym.nnz // 2)
        for name, path in embeddings.items():
            E = np.load(path)
            result["residual_variance_" + name] = residual_variance(G, E[:, :4])
        if geodesics is not None:
            R = np.load(geodesics, mmap_mode="r")
            rel, ab = max_relative_difference(R, G)
            del R
            result["geodesic_max_relative_difference"] = rel
            result["geodesic_max_absolute_difference"] = ab
            result["geodesic_max"] = float(np.max(G))
    if fit and "--curve" in rest:
        result["reference_curve"] = reference_curve(G)
    with open(out, "w") as f:
        json.dump(result, f, indent=1)


if __name__ == "__main__":
    main()
