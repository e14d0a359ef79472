//! Neighbourhood graphs (Isomap and ST-Isomap) and the minimum-k search.
