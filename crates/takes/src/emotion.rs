use serde::Serialize;

/// The six styles, each variant's discriminant its position in the style one-hot.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize)]
pub enum Emotion {
    Happy,
    Sad,
    Neutral,
    Old,
    Angry,
    Relaxed,
}

/// The emotions' names in one-hot order, as in ZeroEGGS file names and checkpoints' configurations.
pub const NAMES: [&str; 6] = ["Happy", "Sad", "Neutral", "Old", "Angry", "Relaxed"];

impl Emotion {
    /// One-hot order: `ONE_HOT[i].index() == i`.
    pub const ONE_HOT: [Emotion; 6] =
        [Emotion::Happy, Emotion::Sad, Emotion::Neutral, Emotion::Old, Emotion::Angry, Emotion::Relaxed];

    /// ZeroEGGS take order (001–005 Neutral, 006–010 Sad, …), which the papers' tables follow.
    pub const TAKE_ORDER: [Emotion; 6] =
        [Emotion::Neutral, Emotion::Sad, Emotion::Happy, Emotion::Relaxed, Emotion::Old, Emotion::Angry];

    /// The position of this emotion in the style one-hot.
    pub const fn index(self) -> usize {
        self as usize
    }

    /// The name, e.g. `"Happy"`.
    pub const fn name(self) -> &'static str {
        NAMES[self.index()]
    }

    /// The emotion called `name` (case-insensitive).
    pub fn from_name(name: &str) -> Option<Emotion> {
        Emotion::ONE_HOT.into_iter().find(|e| e.name().eq_ignore_ascii_case(name))
    }

    /// The emotion a file stem names: its first `_`, `-`, `.` or space separated token that is an
    /// emotion's name (`001_Neutral_0_x_1_0` → Neutral, `angry-take2` → Angry).
    pub fn in_name(stem: &str) -> Option<Emotion> {
        stem.split(['_', '-', '.', ' ']).find_map(Emotion::from_name)
    }

    /// Position in [`Emotion::TAKE_ORDER`].
    pub fn take_rank(self) -> usize {
        Emotion::TAKE_ORDER.iter().position(|&e| e == self).expect("every emotion has a take rank")
    }
}

impl std::fmt::Display for Emotion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_one_hot_order_is_the_peers() {
        assert_eq!(NAMES, ["Happy", "Sad", "Neutral", "Old", "Angry", "Relaxed"]);
        for (i, e) in Emotion::ONE_HOT.into_iter().enumerate() {
            assert_eq!((e.index(), Emotion::from_name(&e.name().to_uppercase())), (i, Some(e)));
        }
    }

    #[test]
    fn take_order_is_a_permutation_of_the_one_hot() {
        let names: Vec<&str> = Emotion::TAKE_ORDER.iter().map(|e| e.name()).collect();
        assert_eq!(names, ["Neutral", "Sad", "Happy", "Relaxed", "Old", "Angry"]);
        let mut ranks: Vec<usize> = Emotion::ONE_HOT.iter().map(|e| e.take_rank()).collect();
        ranks.sort_unstable();
        assert_eq!(ranks, [0, 1, 2, 3, 4, 5]);
    }

    #[test]
    fn names_in_file_stems() {
        assert_eq!(Emotion::in_name("001_Neutral_0_x_1_0"), Some(Emotion::Neutral));
        assert_eq!(Emotion::in_name("026_angry_0_x_1_0"), Some(Emotion::Angry));
        assert_eq!(Emotion::in_name("my-take.old"), Some(Emotion::Old));
        assert_eq!(Emotion::in_name("067_Speech_2_x_1_0"), None);
        assert_eq!(Emotion::from_name("Bored"), None);
    }
}
