//! The six emotions and how each one shapes speech (prosody) and motion (gesture style).
//!
//! Every parameter is a plain number with its unit in the field name; the tables are the "known
//! relation" the corpus documents: a model trained on it should reproduce them.

use serde::Serialize;

pub use takes::Emotion;

/// What the corpus makes of an emotion: how it speaks and how it moves.
pub trait Style {
    fn prosody(self) -> Prosody;
    fn gesture(self) -> GestureStyle;
}

impl Style for Emotion {
    /// How this emotion speaks.
    fn prosody(self) -> Prosody {
        use Emotion::*;
        let (f0_hz, accent_rise, tempo, gain, stress_gain, attack_s, pause) = match self {
            Neutral => (180.0, 0.25, 1.0, 0.45, 2.2, 0.008, (0.55, 0.85)),
            Sad => (150.0, 0.10, 1.30, 0.25, 1.8, 0.015, (0.75, 1.20)),
            Happy => (235.0, 0.45, 0.85, 0.60, 2.4, 0.005, (0.40, 0.65)),
            Relaxed => (165.0, 0.15, 1.20, 0.30, 1.9, 0.015, (0.75, 1.20)),
            Old => (140.0, 0.20, 1.30, 0.35, 2.0, 0.010, (0.70, 1.10)),
            Angry => (210.0, 0.35, 0.85, 0.85, 2.8, 0.003, (0.35, 0.55)),
        };
        let (vibrato_depth, tremolo_depth) = if self == Old { (0.04, 0.10) } else { (0.0, 0.0) };
        Prosody {
            f0_hz,
            accent_rise,
            tempo,
            gain,
            stress_gain,
            attack_s,
            pause_s: pause,
            vibrato_depth,
            tremolo_depth,
            tremor_hz: 5.5,
        }
    }

    /// How this emotion moves.
    fn gesture(self) -> GestureStyle {
        use Emotion::*;
        // Columns: stroke size, sharpness, spine pitch, head pitch, head roll, shoulder raise,
        // elbow flex, arm abduction, arm forward, nod, sway period, sway size, bounce, finger curl.
        let p = match self {
            Neutral => [0.32, 0.65, 0.05, 0.00, 0.00, 0.00, 0.90, 0.15, 0.30, 0.06, 5.0, 1.0, 0.5, 0.35],
            Sad => [0.14, 0.55, 0.28, 0.38, -0.06, -0.14, 0.45, 0.04, 0.15, 0.03, 7.0, 0.7, 0.2, 0.45],
            Happy => [0.48, 0.70, -0.04, -0.12, 0.08, 0.08, 1.25, 0.38, 0.35, 0.09, 4.0, 1.0, 1.6, 0.25],
            Relaxed => [0.22, 0.50, -0.14, -0.06, 0.12, -0.08, 0.40, 0.10, 0.10, 0.03, 8.0, 1.6, 0.3, 0.20],
            Old => [0.20, 0.60, 0.38, 0.12, 0.03, -0.05, 0.70, 0.08, 0.25, 0.04, 6.0, 0.8, 0.2, 0.50],
            Angry => [0.56, 0.80, 0.16, 0.06, 0.00, 0.12, 1.10, 0.25, 0.45, 0.11, 3.0, 0.9, 0.8, 0.90],
        };
        GestureStyle {
            stroke_rad: p[0],
            sharpness: p[1],
            spine_pitch_rad: p[2],
            head_pitch_rad: p[3],
            head_roll_rad: p[4],
            shoulder_raise_rad: p[5],
            elbow_flex_rad: p[6],
            arm_abduction_rad: p[7],
            arm_forward_rad: p[8],
            nod_rad: p[9],
            sway_period_s: p[10],
            sway_cm: p[11],
            bounce_cm: p[12],
            finger_curl_rad: p[13],
            tremor_rad: if self == Old { 0.03 } else { 0.0 },
            knee_bend_rad: if self == Old { 0.15 } else { 0.03 },
        }
    }
}

/// Speech parameters of an emotion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Prosody {
    /// Mean fundamental frequency at a phrase start, Hz (it declines 15 % over a phrase).
    pub f0_hz: f64,
    /// Pitch rise on a stressed syllable, as a fraction of f0.
    pub accent_rise: f64,
    /// Syllable and pause duration multiplier (< 1 is faster).
    pub tempo: f64,
    /// Linear amplitude of an unstressed vowel (full scale 1).
    pub gain: f64,
    /// Amplitude ratio of a stressed to an unstressed vowel.
    pub stress_gain: f64,
    /// Attack time of a stressed vowel, seconds (sharper onsets when smaller).
    pub attack_s: f64,
    /// Range of the silences between phrases, seconds (before the tempo multiplier).
    pub pause_s: (f64, f64),
    /// Pitch vibrato depth (fraction of f0) at `tremor_hz`.
    pub vibrato_depth: f64,
    /// Amplitude tremolo depth (fraction) at `tremor_hz`.
    pub tremolo_depth: f64,
    pub tremor_hz: f64,
}

/// Motion parameters of an emotion. Angles in radians; positive pitch bends forward/down.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GestureStyle {
    /// Radius of the beat loop in joint-angle space (shoulder and elbow), radians.
    pub stroke_rad: f64,
    /// How much strokes slow down at the beat: phase speed there is `1 − sharpness` of its mean.
    pub sharpness: f64,
    /// Whole-spine forward bend (slump, stoop; negative leans back).
    pub spine_pitch_rad: f64,
    /// Head pitch (positive looks down).
    pub head_pitch_rad: f64,
    /// Head roll (tilt to the side).
    pub head_roll_rad: f64,
    /// Clavicle raise (positive shrugs, negative drops the shoulders).
    pub shoulder_raise_rad: f64,
    /// Elbow flexion of the arm carriage (higher carries the hands higher).
    pub elbow_flex_rad: f64,
    /// Upper arm raised sideways from hanging (wider gestures).
    pub arm_abduction_rad: f64,
    /// Upper arm swung forward from hanging.
    pub arm_forward_rad: f64,
    /// Head nod on each beat.
    pub nod_rad: f64,
    /// Period of the idle weight-shift sway, seconds.
    pub sway_period_s: f64,
    /// Size of the sway at the hips, cm.
    pub sway_cm: f64,
    /// Vertical hip bounce on each beat, cm.
    pub bounce_cm: f64,
    /// Finger curl (0 open, ~1 a fist).
    pub finger_curl_rad: f64,
    /// Hand and head tremor at `Prosody::tremor_hz`.
    pub tremor_rad: f64,
    /// Knee bend.
    pub knee_bend_rad: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn emotions_differ_in_prosody_and_posture() {
        let (sad, happy, angry) = (Emotion::Sad, Emotion::Happy, Emotion::Angry);
        assert!(sad.prosody().f0_hz < happy.prosody().f0_hz);
        assert!(sad.prosody().tempo > happy.prosody().tempo);
        assert!(angry.prosody().gain > sad.prosody().gain);
        assert!(sad.gesture().spine_pitch_rad > happy.gesture().spine_pitch_rad);
        assert!(angry.gesture().stroke_rad > sad.gesture().stroke_rad);
        assert!(Emotion::Relaxed.gesture().spine_pitch_rad < 0.0);
    }
}
