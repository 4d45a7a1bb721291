//! Resampling real takes: at an integer ratio the kept frames reproduce the original pose (world
//! positions by forward kinematics), and the written Euler tracks stay continuous.

use motion::{Bvh, ReadOptions};

fn world_positions(bvh: &Bvh) -> Vec<glam::DVec3> {
    motion::fk(&bvh.skeleton.parents(), &bvh.local_pose()).1
}

fn check_ratio(file: &str, fps_factor: f64, lenient: bool) {
    let Some(path) = fileio::fixture(file) else { return };
    let bvh = Bvh::read(&path, ReadOptions { lenient }).unwrap();
    // The first 400 frames are plenty and keep the test fast.
    let n = 400 * bvh.skeleton.channel_count();
    let bvh = Bvh { values: bvh.values[..n].to_vec(), ..bvh };
    let out = bvh.resample(bvh.fps() * fps_factor).unwrap();
    let joints = bvh.skeleton.joints.len();
    let (a, b) = (world_positions(&bvh), world_positions(&out));
    // Output frame k is input frame k / factor when that is a whole number.
    let (step_in, step_out) =
        if fps_factor >= 1.0 { (1, fps_factor as usize) } else { ((1.0 / fps_factor) as usize, 1) };
    let mut compared = 0;
    for (fi, fo) in (0..bvh.frames()).step_by(step_in).zip((0..out.frames()).step_by(step_out)) {
        for j in 0..joints {
            let d = (a[fi * joints + j] - b[fo * joints + j]).length();
            assert!(d < 1e-6, "{file}: input frame {fi} joint {j} moved by {d}");
        }
        compared += 1;
    }
    assert!(compared >= 100, "{file}: compared {compared} frames");
    // Continuity: no written angle jumps by more than 180° between neighbouring frames.
    let c = out.skeleton.channel_count();
    for f in 1..out.frames() {
        for k in 0..c {
            let jump = (out.values[f * c + k] - out.values[(f - 1) * c + k]).abs();
            assert!(jump < 180.0, "{file}: column {k} jumps {jump} at frame {f}");
        }
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn zeggs_down_to_15_fps_keeps_every_other_pose() {
    check_ratio("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh", 0.5, false);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn cmu_up_to_240_fps_keeps_every_pose() {
    check_ratio("bvh/cmu_01_01_assimp.bvh", 2.0, false);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn boxing_zxy_down_by_four_keeps_every_fourth_pose() {
    check_ratio("bvh/Boxing_Toes_assimp.bvh", 0.25, true);
}
