//! All-pairs shortest paths over a neighbourhood graph.
