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
//! The real meshes split too: the YCB objects of the real-system protocol's development runs
//! ([`YCB_DEVELOPMENT`]) and those held out for its test ([`YCB_TEST`]); a development run may not
//! name a test mesh, nor a test run a development mesh or a procedural seed it does not hold out.
//!
//! Every results file names its split.

use serde::{Deserialize, Serialize};

/// Procedural seeds of the objects fields and the encoder are trained on.
pub const TRAINING_SEEDS: std::ops::Range<u64> = 0..60;

/// The YCB meshes (`scripts/setup-ycb.sh`, by file stem) every development run of the
/// real-system protocol used: the paper's three (006, 024, 025) and two more a category.
pub const YCB_DEVELOPMENT: [&str; 9] = [
    "006_mustard_bottle",
    "021_bleach_cleanser",
    "022_windex_bottle",
    "024_bowl",
    "065-i_cups",
    "065-j_cups",
    "025_mug",
    "065-c_cups",
    "065-e_cups",
];

/// The YCB meshes held out for the real-system protocol's test: every other object of the
/// package of the three categories that the Panda's 80 mm jaw can close on somewhere (the
/// tomato soup can, a round bottle's body without its neck; the stacking cups a, b, d and f,
/// under 85 mm across, as mugs, and g and h as bowls, as the development split has cup e, 76 mm,
/// a mug and cup i, 98 mm, a bowl; the pitcher by its handle or rim). Left out: the master chef
/// can (103 mm across everywhere) and the plate (27 mm tall, flat on the table).
pub const YCB_TEST: [&str; 8] = [
    "005_tomato_soup_can",
    "065-a_cups",
    "065-b_cups",
    "065-d_cups",
    "065-f_cups",
    "019_pitcher_base",
    "065-g_cups",
    "065-h_cups",
];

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

    /// Refuses an object this split may not use, naming it: in the development split a mesh of
    /// [`YCB_TEST`]; in the test split a mesh of [`YCB_DEVELOPMENT`] or a procedural seed it does
    /// not hold out (`mesh`: the mesh's file stem; `seed`: a procedural object's).
    pub fn check_object(self, mesh: Option<&str>, seed: Option<u64>) -> crate::Result<()> {
        let refuse =
            |why: String| Err(crate::Error::invalid(format!("object of the {} split", self.label()), why));
        match (self, mesh, seed) {
            (Split::Development, Some(m), _) if YCB_TEST.contains(&m) => {
                refuse(format!("{m} is held out for the test split (split::YCB_TEST)"))
            }
            (Split::Test, Some(m), _) if YCB_DEVELOPMENT.contains(&m) => refuse(format!(
                "{m} is a development mesh (split::YCB_DEVELOPMENT): settings were chosen on it"
            )),
            (Split::Test, _, Some(s)) if !self.holds_object(s) => {
                refuse(format!("procedural seed {s} is not held out for the test (seeds from 100)"))
            }
            _ => Ok(()),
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
        // The YCB meshes: no mesh in both; each split refuses the other's.
        assert!(YCB_TEST.iter().all(|m| !YCB_DEVELOPMENT.contains(m)));
        assert!(Split::Development.check_object(Some("065-a_cups"), None).is_err());
        assert!(Split::Development.check_object(Some("025_mug"), None).is_ok());
        let e = Split::Test.check_object(Some("025_mug"), None).unwrap_err().to_string();
        assert!(e.contains("025_mug") && e.contains("development"), "{e}");
        assert!(Split::Test.check_object(Some("my_own_mug"), None).is_ok());
        let e = Split::Test.check_object(None, Some(60)).unwrap_err().to_string();
        assert!(e.contains("seed 60"), "{e}");
        assert!(Split::Test.check_object(None, Some(100)).is_ok());
        // Rotation seed 1 chose Table II's variants: development's, never the test's.
        assert!(Split::Test.trial_seed() > 1);
    }
}
