//! Pose distance matrices (L2 and Lee) with the paper's Table 1 joint weights.
