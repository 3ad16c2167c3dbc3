//! One colour-blind-safe palette (Okabe and Ito, "Color Universal Design", 2008) and one meaning
//! per colour in every recording: a grasp or final pose is coloured by its outcome, whatever the
//! command that logged it.

/// What happened to a grasp, a level-set final pose or a planned grasp.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Outcome {
    /// Held through the shaking, the open hand clear of the object at the start.
    Held,
    /// Held, but the open hand starts inside the object: a failure in the clean column.
    HeldInCollision,
    /// Dropped (or never closed on the object).
    Dropped,
    /// Held, but its contact normals fail the antipodal filter: not learned from.
    FilteredOut,
}

impl Outcome {
    /// Every outcome, in the legend's order.
    pub const ALL: [Outcome; 4] =
        [Outcome::Held, Outcome::HeldInCollision, Outcome::Dropped, Outcome::FilteredOut];

    /// The outcomes of a simulated trial ([`Outcome::of_trial`]), in the legend's order.
    pub const TRIAL: [Outcome; 3] = [Outcome::Held, Outcome::HeldInCollision, Outcome::Dropped];

    /// The outcome of a simulated trial whose open hand may start in collision.
    pub fn of_trial(success: bool, starts_in_collision: bool) -> Self {
        match (success, starts_in_collision) {
            (true, false) => Outcome::Held,
            (true, true) => Outcome::HeldInCollision,
            (false, _) => Outcome::Dropped,
        }
    }

    /// The colour (Okabe-Ito): bluish green, orange, vermilion, sky blue.
    pub fn rgb(self) -> [u8; 3] {
        match self {
            Outcome::Held => BLUISH_GREEN,
            Outcome::HeldInCollision => ORANGE,
            Outcome::Dropped => VERMILION,
            Outcome::FilteredOut => SKY_BLUE,
        }
    }

    /// The colour as Rerun's.
    pub fn color(self) -> rerun::Color {
        let [r, g, b] = self.rgb();
        rerun::Color::from_rgb(r, g, b)
    }

    /// A short name, also the entity name of the group.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Held => "held",
            Outcome::HeldInCollision => "held_in_collision",
            Outcome::Dropped => "dropped",
            Outcome::FilteredOut => "filtered_out",
        }
    }

    /// What it means, for the legend.
    pub fn meaning(self) -> &'static str {
        match self {
            Outcome::Held => "held through the shaking, the open hand clear of the object",
            Outcome::HeldInCollision => "held, but the open hand starts inside the object (a failure)",
            Outcome::Dropped => "dropped or missed",
            Outcome::FilteredOut => "held, but its contact normals fail the antipodal filter",
        }
    }
}

/// Okabe-Ito bluish green.
pub const BLUISH_GREEN: [u8; 3] = [0, 158, 115];
/// Okabe-Ito orange.
pub const ORANGE: [u8; 3] = [230, 159, 0];
/// Okabe-Ito vermilion.
pub const VERMILION: [u8; 3] = [213, 94, 0];
/// Okabe-Ito sky blue.
pub const SKY_BLUE: [u8; 3] = [86, 180, 233];
/// Okabe-Ito blue.
pub const BLUE: [u8; 3] = [0, 114, 178];
/// Okabe-Ito reddish purple.
pub const REDDISH_PURPLE: [u8; 3] = [204, 121, 167];
/// Okabe-Ito yellow.
pub const YELLOW: [u8; 3] = [240, 228, 66];
/// The object's mesh: a light neutral, so outcome colours stand out on it.
pub const OBJECT: [u8; 3] = [205, 200, 190];
/// Clouds: Okabe-Ito blue, apart from every outcome colour and from the mesh.
pub const CLOUD: [u8; 3] = BLUE;
/// Poses whose outcome is not known yet (a level set before its trials, a plan without one).
pub const PENDING: [u8; 3] = REDDISH_PURPLE;
/// Reference poses (closest training grasps, goals): a light grey.
pub const REFERENCE: [u8; 3] = [170, 170, 170];
/// The robot's links.
pub const ROBOT: [u8; 3] = [215, 215, 222];

/// An RGB triple as Rerun's colour.
pub fn color(rgb: [u8; 3]) -> rerun::Color {
    rerun::Color::from_rgb(rgb[0], rgb[1], rgb[2])
}

/// The legend as markdown: each outcome's colour (hex) and meaning, with the counts when given.
pub fn legend(counts: &[(Outcome, usize)]) -> String {
    let mut text = String::from("| colour | outcome | meaning | n |\n|---|---|---|---|\n");
    for (o, n) in counts {
        let [r, g, b] = o.rgb();
        text.push_str(&format!("| #{r:02X}{g:02X}{b:02X} | {} | {} | {n} |\n", o.name(), o.meaning()));
    }
    text
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outcomes_have_distinct_colours_and_a_trial_in_collision_is_not_held() {
        let colours: std::collections::HashSet<[u8; 3]> = Outcome::ALL.iter().map(|o| o.rgb()).collect();
        assert_eq!(colours.len(), 4);
        assert_eq!(Outcome::of_trial(true, true), Outcome::HeldInCollision);
        assert_eq!(Outcome::of_trial(false, true), Outcome::Dropped);
        assert!(legend(&[(Outcome::Held, 3)]).contains("| #009E73 | held |"));
    }
}
