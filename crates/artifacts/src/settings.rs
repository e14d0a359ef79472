//! Setting enums that are recorded inside artifacts and shared by the stages and the binaries.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Whether the root's orientation and translation enter the frame vectors and the metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum GlobalDof {
    Include,
    Exclude,
}

/// The pose distance (METHOD section 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Metric {
    L2,
    Lee,
}

/// The neighbourhood graph construction (METHOD section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Method {
    Isomap,
    StIsomap,
}

/// The two readings of ST-Isomap (METHOD section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum StVariant {
    /// Jenkins & Mataric's released code: time chain plus K = k - 1 non-trivial neighbours.
    Jenkins,
    /// The paper's words: the distance matrix is reweighted, then Isomap with k.
    Reweight,
}

/// How connectivity of the kNN graph is judged for the minimum-k search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Connectivity {
    /// One component of the union-symmetrised graph (what the graph stage embeds).
    Union,
    /// Strong connectivity of the directed chosen-neighbour graph (an analysis setting).
    Strong,
}

macro_rules! display_as {
    ($t:ty { $($v:path => $s:literal),* $(,)? }) => {
        impl fmt::Display for $t {
            fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str(match self { $($v => $s),* })
            }
        }
    };
}

display_as!(GlobalDof { GlobalDof::Include => "include", GlobalDof::Exclude => "exclude" });
display_as!(Metric { Metric::L2 => "l2", Metric::Lee => "lee" });
display_as!(Method { Method::Isomap => "isomap", Method::StIsomap => "st-isomap" });
display_as!(StVariant { StVariant::Jenkins => "jenkins", StVariant::Reweight => "reweight" });
display_as!(Connectivity { Connectivity::Union => "union", Connectivity::Strong => "strong" });
