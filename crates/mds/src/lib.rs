//! Classical MDS: top eigenpairs with fixed signs, residual variance and its elbow.
