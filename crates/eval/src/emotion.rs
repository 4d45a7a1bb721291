//! Per-emotion error (the DSG/DeepGesture per-style MSE table; EVALUATION.md §1.6) and emotion labels.
//!
//! The papers print one MSE per ZeroEGGS style (Neutral, Sad, Happy, Relaxed, Old, Angry) without stating
//! the representation; here it is the mean over frames, joints and axes of the squared difference between
//! paired generated and reference joint positions (squared length units, cm² for ZeroEGGS), the takes
//! truncated to the shorter one, then averaged over the takes of each emotion.

use crate::positions::Positions;
use crate::{Error, Result};
use std::collections::BTreeMap;
use takes::Emotion;

/// The emotion of a ZeroEGGS-style file stem (`001_Neutral_0_x_1_0` → `Neutral`), by
/// [`Emotion::in_name`].
pub fn emotion_of_name(stem: &str) -> Option<&'static str> {
    Emotion::in_name(stem).map(Emotion::name)
}

/// Mean squared position difference over the common frames of two takes with the same joints.
pub fn position_mse(generated: &Positions, reference: &Positions) -> Result<f64> {
    if generated.joints != reference.joints {
        return Err(Error::input(
            "MSE",
            format!("joint counts differ: {} generated vs {} reference", generated.joints, reference.joints),
        ));
    }
    let frames = generated.frames.min(reference.frames);
    if frames == 0 {
        return Err(Error::input("MSE", "a take has no frames"));
    }
    let n = frames * generated.joints * 3;
    let sum: f64 = generated.xyz[..n].iter().zip(&reference.xyz[..n]).map(|(a, b)| (a - b) * (a - b)).sum();
    Ok(sum / n as f64)
}

/// Per-take values grouped by emotion, averaged per emotion.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PerEmotion {
    values: BTreeMap<String, Vec<f64>>,
}

impl PerEmotion {
    pub fn add(&mut self, emotion: &str, value: f64) {
        self.values.entry(emotion.to_string()).or_default().push(value);
    }

    /// `(emotion, mean, takes)`, the six in [`Emotion::TAKE_ORDER`] (the papers' tables) first, then
    /// any other label alphabetically.
    pub fn means(&self) -> Vec<(String, f64, usize)> {
        let rank = |e: &str| Emotion::from_name(e).map_or(Emotion::TAKE_ORDER.len(), Emotion::take_rank);
        let mut out: Vec<(String, f64, usize)> = self
            .values
            .iter()
            .map(|(e, v)| (e.clone(), v.iter().sum::<f64>() / v.len() as f64, v.len()))
            .collect();
        out.sort_by(|a, b| rank(&a.0).cmp(&rank(&b.0)).then_with(|| a.0.cmp(&b.0)));
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_give_emotions() {
        assert_eq!(emotion_of_name("001_Neutral_0_x_1_0"), Some("Neutral"));
        assert_eq!(emotion_of_name("026_angry_0_x_1_0"), Some("Angry"));
        assert_eq!(emotion_of_name("067_Speech_2_x_1_0"), None);
    }

    #[test]
    fn mse_over_common_frames() {
        let a = Positions::new(2, 1, 30.0, vec![0.0; 6]).unwrap();
        let b = Positions::new(3, 1, 30.0, vec![1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 9.0, 9.0, 9.0]).unwrap();
        assert!((position_mse(&a, &b).unwrap() - 14.0 / 6.0).abs() < 1e-15);
        let c = Positions::new(2, 2, 30.0, vec![0.0; 12]).unwrap();
        assert!(position_mse(&a, &c).is_err());
    }

    #[test]
    fn per_emotion_order() {
        let mut p = PerEmotion::default();
        p.add("Angry", 2.0);
        p.add("Neutral", 1.0);
        p.add("Angry", 4.0);
        p.add("Custom", 5.0);
        let m = p.means();
        assert_eq!(m[0], ("Neutral".to_string(), 1.0, 1));
        assert_eq!(m[1], ("Angry".to_string(), 3.0, 2));
        assert_eq!(m[2].0, "Custom");
    }
}
