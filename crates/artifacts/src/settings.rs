//! Setting enums that are recorded inside artifacts and shared by the stages and the binaries,
//! and the one error every stage's `check` reports a setting outside its range with.
//!
//! With the `clap` feature the enums are also command-line values (`ValueEnum`), spelled as
//! their serde names, so the binary needs no mirror of them.

use serde::{Deserialize, Serialize};
use std::fmt;

/// A setting outside its range, as a stage's `check` reports it: the setting's key (its
/// field name, the key headers and report.json record it under), the rule it breaks and the
/// value given. The binary names the flag instead of the key (`reseq_cli::flags`).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{key} must be {rule}, not {value}")]
pub struct InvalidSetting {
    pub key: &'static str,
    pub rule: &'static str,
    pub value: String,
}

impl InvalidSetting {
    pub fn new(key: &'static str, rule: &'static str, value: impl fmt::Display) -> Self {
        InvalidSetting { key, rule, value: value.to_string() }
    }
}

/// `value` must be finite and above 0.
pub fn positive(key: &'static str, value: f64) -> Result<(), InvalidSetting> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidSetting::new(key, "a positive finite number", value))
    }
}

/// `value` must be finite and 0 or more.
pub fn non_negative(key: &'static str, value: f64) -> Result<(), InvalidSetting> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(InvalidSetting::new(key, "a finite number >= 0", value))
    }
}

/// A count that must be at least 1.
pub fn at_least_one(key: &'static str, value: usize) -> Result<(), InvalidSetting> {
    if value >= 1 {
        Ok(())
    } else {
        Err(InvalidSetting::new(key, "at least 1", value))
    }
}

/// Whether the root's orientation and translation enter the frame vectors and the metric.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum GlobalDof {
    Include,
    Exclude,
}

/// The pose distance (METHOD section 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Metric {
    L2,
    Lee,
}

/// The neighbourhood graph construction (METHOD section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Method {
    Isomap,
    StIsomap,
}

/// The two readings of ST-Isomap (METHOD section 4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum StVariant {
    /// Jenkins & Mataric's released code: time chain plus K = k - 1 non-trivial neighbours.
    Jenkins,
    /// The paper's words: the distance matrix is reweighted, then Isomap with k.
    Reweight,
}

/// How connectivity of the kNN graph is judged for the minimum-k search.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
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
