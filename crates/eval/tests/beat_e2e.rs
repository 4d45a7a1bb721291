//! Beat consistency end to end on ZeroEGGS 067 (first 30 s): positions by `motion` FK from the BVH and
//! onsets by the `audio` crate from the WAV, against `golden/beat_consistency.npz` (MANIFEST-2.md §5).

use eval::beat::{beat_consistency, BeatParams, ZEGGS_UPPER_BODY};
use eval::take::{onset_times_s, read_speech, Take};

const BVH: &str = "zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh";
const WAV: &str = "zeggs/067_Speech_2_x_1_0.wav";

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fk_positions_onsets_and_score_match_golden() {
    let (Some(golden), Some(bvh), Some(wav)) =
        (fileio::fixture("golden/beat_consistency.npz"), fileio::fixture(BVH), fileio::fixture(WAV))
    else {
        return;
    };
    let mut npz = fileio::Npz::open(&golden).unwrap();
    let take = Take::read_bvh(&bvh).unwrap();
    let upper = take.select(&ZEGGS_UPPER_BODY).unwrap().slice_frames(0, 900).unwrap();

    let joint_index: Vec<usize> =
        npz.array::<i64>("joint_index").unwrap().data.iter().map(|&j| j as usize).collect();
    let by_name = eval::positions::joint_indices(&take.names, &ZEGGS_UPPER_BODY).unwrap();
    assert_eq!(by_name, joint_index, "the 13 joints resolve to the golden ZEGGS indices");

    let positions = npz.array::<f64>("positions").unwrap().data;
    let pos_err = upper.xyz.iter().zip(&positions).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(pos_err < 1e-9, "FK positions differ from golden by {pos_err} cm");

    let samples = read_speech(&wav).unwrap();
    let onsets = onset_times_s(&samples, 0..480_000).unwrap();
    let golden_onsets = npz.array::<f64>("full_onset_times").unwrap().data;
    assert_eq!(onsets.len(), golden_onsets.len(), "onset count");
    let hop_s = 512.0 / 16000.0;
    let onset_err = onsets.iter().zip(&golden_onsets).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(onset_err <= hop_s, "onsets differ by {onset_err} s (> one hop)");

    let bc = beat_consistency(&upper, 0..900, &onsets, None, &BeatParams::default()).unwrap();
    let score = npz.array::<f64>("full_score").unwrap().scalar();
    assert!((bc.score - score).abs() <= 1e-3, "BC {} vs golden {score}", bc.score);
    println!("FK err {pos_err:.2e} cm, onset err {onset_err} s, BC {} (golden {score})", bc.score);
}
