//! The held-out splits, named once: which procedural objects and which seeded orientations and
//! trials each split owns, so that nothing is tuned on what a result is reported on.
//!
//! - Training: procedural seeds `0..60` of every family (the fields' training objects and the
//!   encoder's pretraining clouds).
//! - Development: held-out seeds `60..100`, Table II's rotation seeds 0 (its committed table)
//!   and 1 (where its variants were chosen), the real-system protocol's trial seed 0. Every
//!   setting so far was chosen on these.
//! - Test: held-out seeds from `100`, rotation and trial seed `100`: no development run has seen
//!   them; a result on them is reported once a setting is fixed, beside its development number.
//!
//! Every results file names its split.

use serde::{Deserialize, Serialize};

/// Procedural seeds of the objects fields and the encoder are trained on.
pub const TRAINING_SEEDS: std::ops::Range<u64> = 0..60;

/// A held-out split.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Split {
    /// What settings are chosen on.
    Development,
    /// What results are reported on, once.
    Test,
}

impl Split {
    /// The first `n` held-out procedural seeds of each family.
    pub fn held_out_objects(self, n: usize) -> Vec<u64> {
        let first = match self {
            Split::Development => 60,
            Split::Test => 100,
        };
        (first..first + n as u64).collect()
    }

    /// Whether procedural seed `seed` is held out in this split.
    pub fn holds_object(self, seed: u64) -> bool {
        match self {
            Split::Development => (60..100).contains(&seed),
            Split::Test => seed >= 100,
        }
    }

    /// The seed of a table's orientations (Table II, the intra-category trials) and of the
    /// real-system protocol's drops, noise and segmentation.
    pub fn trial_seed(self) -> u64 {
        match self {
            Split::Development => 0,
            Split::Test => 100,
        }
    }

    /// Its name in tables.
    pub fn label(self) -> &'static str {
        match self {
            Split::Development => "development",
            Split::Test => "test",
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_splits_share_no_object_and_no_trial_seed() {
        for s in [Split::Development, Split::Test] {
            assert!(
                s.held_out_objects(40).iter().all(|&o| s.holds_object(o) && !TRAINING_SEEDS.contains(&o))
            );
        }
        let dev = Split::Development.held_out_objects(40);
        assert!(Split::Test.held_out_objects(40).iter().all(|o| !dev.contains(o)));
        assert_ne!(Split::Development.trial_seed(), Split::Test.trial_seed());
        // Rotation seed 1 chose Table II's variants: development's, never the test's.
        assert!(Split::Test.trial_seed() > 1);
    }
}
