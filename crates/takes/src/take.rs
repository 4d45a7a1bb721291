/// The parts of a ZeroEGGS take name, `015_Happy_4_mirror_x_1_0`: take number, style, index within
/// the style, an optional `_mirror`, and the time-stretch ratio (`x_1_0`, ratio 1.0) of the trimmed
/// files the DiffuseStyleGesture pipeline reads (PEERS.md §C.1).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TakeName {
    /// The file stem, `015_Happy_4_mirror_x_1_0`.
    pub stem: String,
    /// Without the ratio, `015_Happy_4_mirror` (the `info.csv` key).
    pub base: String,
    /// `Happy`: the second `_`-separated field, as the peers read it (PEERS.md §C.6).
    pub style: String,
    pub mirror: bool,
}

impl TakeName {
    /// Parses a stem; `None` when it has no `_`-separated style field.
    pub fn parse(stem: &str) -> Option<TakeName> {
        let style = stem.split('_').nth(1).filter(|s| !s.is_empty())?;
        let base = stem.rfind("_x_").map_or(stem, |i| &stem[..i]);
        Some(TakeName {
            stem: stem.into(),
            base: base.into(),
            style: style.into(),
            mirror: base.ends_with("_mirror"),
        })
    }

    /// The name ZeroEGGS gives take `index` (0-based) of `style`, numbered `number` (1-based) across
    /// all styles, trimmed at ratio 1.0: `numbered(3, "Happy", 2)` is `003_Happy_2_x_1_0`.
    pub fn numbered(number: usize, style: &str, index: usize) -> TakeName {
        let base = format!("{number:03}_{style}_{index}");
        TakeName { stem: format!("{base}_x_1_0"), base, style: style.into(), mirror: false }
    }

    /// The stem of the un-mirrored take (`015_Happy_4_x_1_0`), for a mirrored one.
    pub fn unmirrored_stem(&self) -> Option<String> {
        self.mirror.then(|| self.stem.replacen("_mirror", "", 1))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_as_the_peers_split_them() {
        let n = TakeName::parse("015_Happy_4_mirror_x_1_0").unwrap();
        assert_eq!((n.base.as_str(), n.style.as_str(), n.mirror), ("015_Happy_4_mirror", "Happy", true));
        assert_eq!(n.unmirrored_stem().as_deref(), Some("015_Happy_4_x_1_0"));
        let n = TakeName::parse("001_Neutral_0_x_0_9").unwrap();
        assert_eq!((n.base.as_str(), n.mirror, n.unmirrored_stem()), ("001_Neutral_0", false, None));
        assert_eq!(TakeName::parse("067_Speech_2").unwrap().base, "067_Speech_2");
        assert_eq!(TakeName::parse("take"), None);
        assert_eq!(TakeName::parse("take_"), None);
    }

    #[test]
    fn written_names_parse_back() {
        let n = TakeName::numbered(13, "Happy", 2);
        assert_eq!((n.stem.as_str(), n.base.as_str()), ("013_Happy_2_x_1_0", "013_Happy_2"));
        assert_eq!(TakeName::parse(&n.stem), Some(n));
    }

    proptest::proptest! {
        #[test]
        fn any_stem_parses_consistently(stem in "[A-Za-z0-9_]{0,30}") {
            if let Some(n) = TakeName::parse(&stem) {
                proptest::prop_assert_eq!(stem.split('_').nth(1), Some(n.style.as_str()));
                proptest::prop_assert!(stem.starts_with(&n.base));
            }
        }
    }
}
