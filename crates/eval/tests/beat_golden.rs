//! Parity with `golden/beat_consistency.npz` (EMAGE `BC` on ZeroEGGS 067, first 30 s; MANIFEST-2.md §5),
//! from its stored positions and onsets.

use eval::beat::{beat_consistency, BeatParams};
use eval::positions::Positions;

fn stored_positions(npz: &mut fileio::Npz) -> Positions {
    let a = npz.array::<f64>("positions").unwrap();
    Positions::new(a.shape[0], a.shape[1], 30.0, a.data).unwrap()
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn full_and_crop_variants_match_golden() {
    let Some(path) = fileio::fixture("golden/beat_consistency.npz") else { return };
    let mut npz = fileio::Npz::open(&path).unwrap();
    let p = stored_positions(&mut npz);
    let params = BeatParams::default();
    for variant in ["full", "crop"] {
        let range = npz.array::<i64>(&format!("{variant}_range")).unwrap().data;
        let onsets = npz.array::<f64>(&format!("{variant}_onset_times")).unwrap().data;
        let bc = beat_consistency(&p, range[0] as usize..range[1] as usize, &onsets, None, &params).unwrap();
        let beats = npz.array::<i64>(&format!("{variant}_beats")).unwrap();
        let counts = npz.array::<i64>(&format!("{variant}_beat_count")).unwrap().data;
        for (j, &count) in counts.iter().enumerate() {
            let expected: Vec<usize> = beats.row(j)[..count as usize].iter().map(|&b| b as usize).collect();
            assert_eq!(bc.beats[j], expected, "{variant}: beats of joint {j}");
        }
        let per_joint = npz.array::<f64>(&format!("{variant}_per_joint_score")).unwrap().data;
        for (a, b) in bc.per_joint.iter().zip(&per_joint) {
            assert!((a - b).abs() <= 1e-12, "{variant}: per joint {a} vs {b}");
        }
        let score = npz.array::<f64>(&format!("{variant}_score")).unwrap().scalar();
        assert!((bc.score - score).abs() <= 1e-12, "{variant}: {} vs {score}", bc.score);
        println!("{variant}: BC {} (golden {score})", bc.score);
    }
}
