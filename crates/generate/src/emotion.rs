/// A bad emotion setting; the message starts with the setting's name ([`EmotionError::setting`]).
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum EmotionError {
    #[error("emotion '{given}': unknown emotion '{name}'; this checkpoint knows {known}")]
    Unknown { given: String, name: String, known: String },
    #[error("emotion '{given}': '{part}' is not NAME or NAME=WEIGHT with a finite number")]
    Syntax { given: String, part: String },
    #[error("emotion '{given}': '{name}' is given twice")]
    Repeated { given: String, name: String },
    #[error("intensity {0}: expected a finite number")]
    Intensity(f32),
}

impl EmotionError {
    /// The setting at fault, `emotion` or `intensity`, spelt as the command line's flags and the
    /// service's fields spell it.
    pub fn setting(&self) -> &'static str {
        match self {
            EmotionError::Intensity(_) => "intensity",
            _ => "emotion",
        }
    }
}

/// Emotion weights for `spec`, in the order of `names` (the checkpoint's emotions), times `intensity`.
///
/// `spec` is one name (`happy`, a one-hot vector) or a mix `happy=0.7,sad=0.3`. Names are matched
/// without regard to case; `elderly` (the paper's word) means `old`. Scaling the one-hot vector, as the
/// DiffuseStyleGesture authors recommend for stronger styles, is `intensity` > 1.
pub fn parse_emotion(spec: &str, names: &[String], intensity: f32) -> Result<Vec<f32>, EmotionError> {
    if !intensity.is_finite() {
        return Err(EmotionError::Intensity(intensity));
    }
    let mut weights = vec![0f32; names.len()];
    let mut seen = vec![false; names.len()];
    for part in spec.split(',').map(str::trim) {
        let syntax = || EmotionError::Syntax { given: spec.to_string(), part: part.to_string() };
        let (name, weight) = match part.split_once('=') {
            Some((n, w)) => {
                (n.trim(), w.trim().parse::<f32>().ok().filter(|w| w.is_finite()).ok_or_else(syntax)?)
            }
            None => (part, 1.0),
        };
        if name.is_empty() {
            return Err(syntax());
        }
        let wanted = if name.eq_ignore_ascii_case("elderly") { "old" } else { name };
        let index = names.iter().position(|n| n.eq_ignore_ascii_case(wanted)).ok_or_else(|| {
            EmotionError::Unknown {
                given: spec.to_string(),
                name: name.to_string(),
                known: names.join(", ").to_lowercase(),
            }
        })?;
        if std::mem::replace(&mut seen[index], true) {
            return Err(EmotionError::Repeated { given: spec.to_string(), name: name.to_string() });
        }
        weights[index] = weight * intensity;
    }
    Ok(weights)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names() -> Vec<String> {
        model::EMOTIONS.iter().map(|s| s.to_string()).collect()
    }

    #[test]
    fn names_mixes_and_intensity() {
        assert_eq!(parse_emotion("happy", &names(), 1.0).unwrap(), vec![1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        assert_eq!(parse_emotion("Angry", &names(), 3.0).unwrap(), vec![0.0, 0.0, 0.0, 0.0, 3.0, 0.0]);
        assert_eq!(parse_emotion("elderly", &names(), 1.0).unwrap()[3], 1.0);
        let mix = parse_emotion("happy=0.7, sad=0.3", &names(), 1.0).unwrap();
        assert_eq!(mix, vec![0.7, 0.3, 0.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn bad_specs_say_what_is_wrong() {
        let err = parse_emotion("joyful", &names(), 1.0).unwrap_err().to_string();
        assert!(
            err.contains("'joyful'") && err.contains("happy, sad, neutral, old, angry, relaxed"),
            "{err}"
        );
        let err = parse_emotion("happy=lots", &names(), 1.0).unwrap_err().to_string();
        assert!(err.contains("'happy=lots'"), "{err}");
        assert!(matches!(parse_emotion("sad,sad=2", &names(), 1.0), Err(EmotionError::Repeated { .. })));
        assert!(parse_emotion("happy,", &names(), 1.0).is_err());
        assert!(parse_emotion("happy", &names(), f32::NAN).is_err());
    }
}
