//! Motion synthesis: beat gestures on the stressed syllables, emotion-dependent posture, idle sway and
//! breathing, as local rotations on the corpus skeleton at [`FPS`].
//!
//! One *beat phase* θ(t) drives every beat motion: it advances by 2π between consecutive stresses,
//! slowest exactly at each stress (`dθ/dt ∝ 1 − sharpness·cos 2πφ`). Hands, elbows, clavicles, spine, neck
//! and hips trace small loops in θ (a cosine on one axis, a sine on another), so each joint's speed is
//! lowest at the stroke's apex, on the beat, and never zero there (the eval's beat detector needs a
//! strict minimum above 10 % of the mean speed). Strokes grow with speech activity and shrink to a
//! small idle loop in pauses; before the first and after the last phrase the body only sways and
//! breathes.
//!
//! Conventions: the character faces +Z, +Y is up, its right arm points along −X in the rest T-pose.
//! Angles are defined for the right side; left joints get the mirror image (quaternion y, z negated).

use crate::rng::Rng;
use crate::skeleton::{joint, skeleton, HIPS_HEIGHT_CM};
use crate::style::{Emotion, GestureStyle, Style};
use glam::{DQuat, DVec3};
use motion::zeggs::JOINT_COUNT;
use motion::LocalPose;
use std::f64::consts::TAU;

/// Motion frame rate, frames per second (ZeroEGGS captures at 60 fps).
pub const FPS: f64 = 60.0;

/// Gap assumed before the first and after the last beat, seconds.
const EDGE_GAP_S: f64 = 1.0;
/// Stroke size kept in a pause, as a fraction of the speaking size.
const PAUSE_ACTIVITY: f64 = 0.3;
/// How long activity takes to rise before a phrase and fall after it, seconds.
const ACTIVITY_RAMP_S: f64 = 0.5;

/// What a take's motion follows: its beats and phrases, seconds.
#[derive(Debug, Clone, PartialEq)]
pub struct Cues {
    pub duration_s: f64,
    /// Stressed-syllable onsets, increasing.
    pub beats_s: Vec<f64>,
    /// (start, end) of each phrase.
    pub phrases_s: Vec<(f64, f64)>,
}

/// The per-take variation of a style: its parameters jittered, sway and breathing phases, the
/// dominant hand, and a size for every stroke.
struct Performer {
    style: GestureStyle,
    tremor_hz: f64,
    sway_phase: f64,
    breath_period_s: f64,
    right_weight: f64,
    left_weight: f64,
    stroke_sizes: Vec<f64>,
}

impl Performer {
    fn new(emotion: Emotion, beats: usize, rng: &mut Rng) -> Self {
        let mut style = emotion.gesture();
        let mut jitter = |v: &mut f64| *v *= 1.0 + 0.08 * rng.normal().clamp(-2.0, 2.0);
        for v in [
            &mut style.stroke_rad,
            &mut style.elbow_flex_rad,
            &mut style.arm_forward_rad,
            &mut style.sway_period_s,
            &mut style.sway_cm,
            &mut style.nod_rad,
        ] {
            jitter(v);
        }
        let dominant = rng.range(0.45, 0.7);
        let (right_weight, left_weight) = if rng.unit() < 0.7 { (1.0, dominant) } else { (dominant, 1.0) };
        Performer {
            style,
            tremor_hz: emotion.prosody().tremor_hz,
            sway_phase: rng.range(0.0, TAU),
            breath_period_s: rng.range(3.5, 4.5),
            right_weight,
            left_weight,
            stroke_sizes: (0..beats.max(1)).map(|_| rng.range(0.8, 1.2)).collect(),
        }
    }
}

/// The beat phase θ at `t_s` and the interpolated stroke size there.
fn beat_phase(cues: &Cues, sizes: &[f64], sharpness: f64, t_s: f64) -> (f64, f64) {
    let b = &cues.beats_s;
    if b.is_empty() {
        return (0.0, 1.0);
    }
    let i = b.partition_point(|&x| x <= t_s);
    let (from, to, index) = match i {
        0 => (b[0] - EDGE_GAP_S, b[0], -1.0),
        i if i == b.len() => (b[i - 1], b[i - 1] + EDGE_GAP_S, (i - 1) as f64),
        i => (b[i - 1], b[i], (i - 1) as f64),
    };
    let phi = ((t_s - from) / (to - from)).clamp(0.0, 1.0);
    let theta = TAU * (index + phi - sharpness * (TAU * phi).sin() / TAU);
    let size = |k: usize| sizes[k.min(sizes.len() - 1)];
    let (s0, s1) = (size(i.saturating_sub(1)), size(i));
    (theta, s0 + (s1 - s0) * smoothstep(phi))
}

fn smoothstep(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

/// Speech activity in [0, 1]: 1 while speaking, [`PAUSE_ACTIVITY`] in pauses between phrases, 0 before
/// the first and after the last phrase, with smooth ramps.
fn activity(cues: &Cues, t_s: f64) -> f64 {
    let (Some(first), Some(last)) = (cues.phrases_s.first(), cues.phrases_s.last()) else { return 0.0 };
    let inside = |start: f64, end: f64| {
        smoothstep((t_s - (start - ACTIVITY_RAMP_S - 0.1)) / ACTIVITY_RAMP_S)
            * smoothstep((end + ACTIVITY_RAMP_S + 0.1 - t_s) / ACTIVITY_RAMP_S)
    };
    let speaking = cues.phrases_s.iter().map(|&(s, e)| inside(s, e)).fold(0.0, f64::max);
    let conversation = inside(first.0, last.1);
    speaking.max(PAUSE_ACTIVITY * conversation)
}

fn rx(a: f64) -> DQuat {
    DQuat::from_rotation_x(a)
}
fn ry(a: f64) -> DQuat {
    DQuat::from_rotation_y(a)
}
fn rz(a: f64) -> DQuat {
    DQuat::from_rotation_z(a)
}

/// The mirror image of a right-side rotation for the left side (reflection x → −x).
fn mirror(q: DQuat) -> DQuat {
    DQuat::from_xyzw(q.x, -q.y, -q.z, q.w)
}

fn lerp(a: f64, b: f64, t: f64) -> f64 {
    a + (b - a) * t
}

/// Joint indices used every frame, looked up once.
struct Joints {
    spine: [usize; 4],
    neck: [usize; 2],
    head: usize,
    /// (clavicle, arm, forearm, hand, fingers [thumb, index, middle, ring, pinky] × 3 joints) per side.
    arms: [ArmJoints; 2],
    /// (up leg, leg, foot) per side.
    legs: [[usize; 3]; 2],
}

struct ArmJoints {
    clavicle: usize,
    arm: usize,
    forearm: usize,
    hand: usize,
    fingers: [[usize; 3]; 5],
}

impl Joints {
    fn new() -> Self {
        let arm = |side: &str| ArmJoints {
            clavicle: joint(&format!("{side}Shoulder")),
            arm: joint(&format!("{side}Arm")),
            forearm: joint(&format!("{side}ForeArm")),
            hand: joint(&format!("{side}Hand")),
            fingers: ["Thumb", "Index", "Middle", "Ring", "Pinky"]
                .map(|f| [1, 2, 3].map(|k| joint(&format!("{side}Hand{f}{k}")))),
        };
        let leg = |side: &str| ["UpLeg", "Leg", "Foot"].map(|j| joint(&format!("{side}{j}")));
        Joints {
            spine: ["Spine", "Spine1", "Spine2", "Spine3"].map(joint),
            neck: ["Neck", "Neck1"].map(joint),
            head: joint("Head"),
            arms: [arm("Right"), arm("Left")],
            legs: [leg("Right"), leg("Left")],
        }
    }
}

/// The motion of one take: `round(duration · FPS)` frames on [`skeleton()`] (local rotations; positions
/// are the rest offsets, the root's the hips trajectory in cm).
pub fn perform(emotion: Emotion, cues: &Cues, rng: &mut Rng) -> LocalPose {
    let performer = Performer::new(emotion, cues.beats_s.len(), rng);
    let joints = Joints::new();
    let offsets: Vec<DVec3> = skeleton().joints.iter().map(|j| j.offset).collect();
    let frames = (cues.duration_s * FPS).round() as usize;
    let mut pose = LocalPose {
        joints: JOINT_COUNT,
        frames,
        rot: vec![DQuat::IDENTITY; frames * JOINT_COUNT],
        pos: Vec::with_capacity(frames * JOINT_COUNT),
    };
    for f in 0..frames {
        let (rot, root) = frame(&performer, &joints, cues, f as f64 / FPS);
        pose.rot[f * JOINT_COUNT..(f + 1) * JOINT_COUNT].copy_from_slice(&rot);
        pose.pos.push(root);
        pose.pos.extend_from_slice(&offsets[1..]);
    }
    pose
}

/// The time-varying quantities of one frame.
struct Moment {
    /// Speech activity in [0, 1].
    activity: f64,
    /// cos θ and sin θ of the beat phase (cos θ = 1 on a beat).
    c: f64,
    s: f64,
    /// Stroke loop radius in joint-angle space, radians.
    r: f64,
    /// Stroke size factor at this time (per-beat variation).
    size: f64,
    /// Idle oscillations in [−1, 1]: weight-shift sway, a slower sway, breathing; tremor in radians.
    sway: f64,
    sway_slow: f64,
    breath: f64,
    tremor_rad: f64,
}

impl Moment {
    fn at(p: &Performer, cues: &Cues, t_s: f64) -> Self {
        let st = &p.style;
        let activity = activity(cues, t_s);
        let (theta, size) = beat_phase(cues, &p.stroke_sizes, st.sharpness, t_s);
        Moment {
            activity,
            c: theta.cos(),
            s: theta.sin(),
            r: st.stroke_rad * activity * size,
            size,
            sway: (TAU * t_s / st.sway_period_s + p.sway_phase).sin(),
            sway_slow: (TAU * t_s / (1.7 * st.sway_period_s) + 2.0 * p.sway_phase).sin(),
            breath: (TAU * t_s / p.breath_period_s).sin(),
            tremor_rad: st.tremor_rad * (TAU * p.tremor_hz * t_s).sin(),
        }
    }
}

/// Local rotations of every joint and the root position at `t_s`.
fn frame(p: &Performer, j: &Joints, cues: &Cues, t_s: f64) -> ([DQuat; JOINT_COUNT], DVec3) {
    let m = Moment::at(p, cues, t_s);
    let mut rot = [DQuat::IDENTITY; JOINT_COUNT];
    torso(&p.style, &m, j, &mut rot);
    for (side, arm) in j.arms.iter().enumerate() {
        let weight = if side == 0 { p.right_weight } else { p.left_weight };
        for (joint, q) in arm_rotations(&p.style, &m, arm, weight) {
            rot[joint] = if side == 0 { q } else { mirror(q) };
        }
    }
    let root = legs_and_root(&p.style, &m, j, &mut rot);
    (rot, root)
}

/// Spine posture with its beat loop (lean on the beat, roll across it) and breathing; neck and head
/// posture with nods on the beats and, for `Old`, tremor.
fn torso(st: &GestureStyle, m: &Moment, j: &Joints, rot: &mut [DQuat; JOINT_COUNT]) {
    let lean = st.spine_pitch_rad / 4.0 + 0.12 * m.r * m.c;
    let roll = 0.12 * m.r * m.s - 0.004 * m.sway;
    for (k, &joint) in j.spine.iter().enumerate() {
        let breathe = if k == 3 { -0.012 * m.breath } else { 0.0 };
        rot[joint] = rz(roll) * rx(lean + breathe) * ry(0.01 * m.sway_slow);
    }
    let nod = st.nod_rad * m.activity;
    let (pitch, tilt) = (st.head_pitch_rad / 3.0, st.head_roll_rad / 3.0);
    for &joint in &j.neck {
        rot[joint] = rz(tilt + 0.6 * nod * m.s) * rx(pitch + 0.5 * nod * m.c);
    }
    rot[j.head] = rz(tilt + 0.5 * m.tremor_rad) * rx(pitch + 0.3 * nod * m.c);
}

/// Right-side rotations of one arm (the caller mirrors them for the left): the carriage of the style
/// plus the beat loop (elbow flexion and shoulder swing on cos θ, abduction on sin θ), a clavicle
/// shrug loop, a wrist flick and the finger curl, all scaled by the arm's `weight`.
fn arm_rotations(st: &GestureStyle, m: &Moment, arm: &ArmJoints, weight: f64) -> Vec<(usize, DQuat)> {
    let (a, rw, c, s) = (m.activity, m.r * weight, m.c, m.s);
    let abduction = lerp(0.05, st.arm_abduction_rad, a) + 0.8 * rw * s;
    let forward = lerp(0.05, st.arm_forward_rad, a) - 0.4 * rw * c;
    let elbow = lerp(0.25, st.elbow_flex_rad, a) + 0.7 * rw * (0.6 - c);
    let raise = st.shoulder_raise_rad + 0.01 * m.breath - 0.15 * rw * c;
    let curl = st.finger_curl_rad * (1.0 + 0.2 * rw * c);
    let mut out = vec![
        (arm.clavicle, ry(0.2 * rw * s) * rz(-raise)),
        (arm.arm, rx(-forward) * rz(1.40 - abduction)),
        (arm.forearm, ry(elbow) * rx(-0.3 * a)),
        (arm.hand, rz(-0.15 * rw * c + m.tremor_rad) * rx(0.5 * m.tremor_rad)),
    ];
    for (finger, chain) in arm.fingers.iter().enumerate() {
        let scale = if finger == 0 { 0.4 } else { 1.0 };
        out.extend(chain.iter().zip([0.6, 0.9, 0.6]).map(|(&joint, k)| (joint, rz(curl * scale * k))));
    }
    out
}

/// Knee bend (hips lowered to keep the feet on the ground), the hips' sway and their beat bob; returns
/// the root position, cm.
fn legs_and_root(st: &GestureStyle, m: &Moment, j: &Joints, rot: &mut [DQuat; JOINT_COUNT]) -> DVec3 {
    let knee = st.knee_bend_rad;
    for (side, leg) in j.legs.iter().enumerate() {
        let parts = [rx(-knee / 2.0), rx(knee), rx(-knee / 2.0)];
        for (&joint, q) in leg.iter().zip(parts) {
            rot[joint] = if side == 0 { q } else { mirror(q) };
        }
    }
    rot[0] = ry(0.03 * m.sway_slow) * rz(-0.01 * m.sway);
    let drop_cm = (HIPS_HEIGHT_CM - 10.0) * (1.0 - (knee / 2.0).cos());
    let bob_cm = st.bounce_cm * m.activity * m.size;
    DVec3::new(
        st.sway_cm * m.sway + bob_cm * m.s,
        HIPS_HEIGHT_CM - drop_cm - 0.5 * bob_cm * m.c,
        0.3 * st.sway_cm * m.sway_slow,
    )
}
