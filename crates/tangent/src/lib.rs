//! Lee-Shin tangent-space linearisation of a Motion into frame vectors.
