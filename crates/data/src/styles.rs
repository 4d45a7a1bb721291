//! Styles to emotions: the six emotions of the paper, in the peers' one-hot order (PEERS.md §C.6),
//! plus user mappings of other styles (`--styles Speech=Neutral,Tired=Sad`).

use crate::error::{Error, Result};
use model::EMOTIONS;
use std::collections::HashMap;

/// Which emotion index (into [`EMOTIONS`]) each style gets. The six emotion names map to themselves
/// (case-insensitive); any other style is skipped unless mapped.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StyleMap {
    extra: HashMap<String, usize>,
}

impl StyleMap {
    /// Parses `Name=Emotion,Name=Emotion` (spaces allowed; the emotion is one of [`EMOTIONS`], any case).
    pub fn parse(spec: &str) -> Result<Self> {
        let mut extra = HashMap::new();
        for item in spec.split(',').map(str::trim).filter(|s| !s.is_empty()) {
            let (style, emotion) = item
                .split_once('=')
                .ok_or_else(|| styles_error(spec, format!("'{item}' is not Style=Emotion")))?;
            let (style, emotion) = (style.trim(), emotion.trim());
            let index = emotion_index(emotion).ok_or_else(|| {
                styles_error(spec, format!("'{emotion}' is not an emotion (one of {})", EMOTIONS.join(", ")))
            })?;
            if style.is_empty() || style.contains('_') {
                return Err(styles_error(spec, format!("'{style}' is not a style name (no '_', not empty)")));
            }
            extra.insert(style.to_lowercase(), index);
        }
        Ok(Self { extra })
    }

    /// The emotion index of `style`, or `None` when the style is neither an emotion nor mapped.
    pub fn emotion_of(&self, style: &str) -> Option<usize> {
        self.extra.get(&style.to_lowercase()).copied().or_else(|| emotion_index(style))
    }
}

fn styles_error(spec: &str, what: String) -> Error {
    Error::Setting { name: "styles", message: format!("'{spec}': {what}") }
}

/// Index of an emotion name in [`EMOTIONS`] (case-insensitive).
pub fn emotion_index(name: &str) -> Option<usize> {
    takes::Emotion::from_name(name).map(takes::Emotion::index)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_six_emotions_in_the_peers_order_and_mapped_styles() {
        let map = StyleMap::parse(" Speech=neutral , Tired=Sad").unwrap();
        let got: Vec<Option<usize>> =
            ["Happy", "Sad", "Neutral", "Old", "Angry", "relaxed", "Speech", "tired", "Flirty"]
                .iter()
                .map(|s| map.emotion_of(s))
                .collect();
        assert_eq!(got, [Some(0), Some(1), Some(2), Some(3), Some(4), Some(5), Some(2), Some(1), None]);
        assert_eq!(StyleMap::default().emotion_of("Speech"), None);
    }

    #[test]
    fn bad_mappings_are_explained() {
        let err = StyleMap::parse("Speech=Calm").unwrap_err().to_string();
        assert!(err.contains("'Calm' is not an emotion (one of Happy, Sad, Neutral, Old, Angry, Relaxed)"));
        assert!(StyleMap::parse("Speech").unwrap_err().to_string().contains("not Style=Emotion"));
        assert!(StyleMap::parse("=Sad").is_err());
    }
}
