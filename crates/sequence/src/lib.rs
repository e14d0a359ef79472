//! Re-sequencing: shortest paths through the embedding from a start to an end frame.
