//! The six subsets of EmbodiedBench's high-level suites, as the two skill-suite generators pose them.

use super::GenerateError;
use crate::import_eb::EB_SUBSETS;
use crate::pack::Family;

/// One subset (its code and names in [`EB_SUBSETS`], in the same order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Subset {
    Base,
    CommonSense,
    Complex,
    Spatial,
    Visual,
    Long,
}

impl Subset {
    const ALL: [Subset; 6] =
        [Subset::Base, Subset::CommonSense, Subset::Complex, Subset::Spatial, Subset::Visual, Subset::Long];

    /// The subset of `family`'s code, or the error naming the subsets' codes.
    pub(crate) fn of(family: &Family, suite: &'static str) -> Result<Self, GenerateError> {
        EB_SUBSETS.iter().position(|s| s.family == *family).map(|i| Subset::ALL[i]).ok_or_else(|| {
            GenerateError::UnknownFamily {
                suite,
                family: family.clone(),
                known: EB_SUBSETS.iter().map(|s| s.family.code()).collect::<Vec<_>>().join(", "),
            }
        })
    }

    /// Its family code.
    pub(crate) fn family(self) -> Family {
        EB_SUBSETS[self as usize].family.clone()
    }

    /// Every subset, in the seed report's order.
    pub(crate) fn all() -> [Subset; 6] {
        Subset::ALL
    }
}
