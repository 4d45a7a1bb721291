//! Forward kinematics against `golden/fk_*.npz` (MANIFEST-2 §1): ZEGGS `quat.from_euler` + `quat.fk`
//! run in float64 on the first 300 (or 2) frames of five BVH files. Tolerances are the manifest's f64
//! ones: parsing exact, quaternions 1e-12 (same product, so same sign), positions 1e-9 file units.

use glam::{DQuat, DVec3};
use motion::{fk::end_site_positions, rotation, Bvh, ReadOptions};

struct Golden {
    npz: fileio::Npz,
}

impl Golden {
    fn get(&mut self, name: &str) -> fileio::Array<f64> {
        self.npz.array::<f64>(name).unwrap_or_else(|e| panic!("{e}"))
    }
}

fn max_diff(name: &str, got: impl IntoIterator<Item = f64>, want: &[f64]) -> f64 {
    let got: Vec<f64> = got.into_iter().collect();
    assert_eq!(got.len(), want.len(), "{name}: length");
    got.iter().zip(want).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max)
}

/// Asserts that `got` is within `tol` of `want` everywhere and reports the largest difference.
fn within(golden: &str, name: &str, got: impl IntoIterator<Item = f64>, want: &[f64], tol: f64) {
    let d = max_diff(name, got, want);
    eprintln!("{golden}: {name} max |diff| = {d:.3e} (tolerance {tol:e})");
    assert!(d < tol, "{golden}: {name} differs by {d}");
}

fn quats(qs: &[DQuat]) -> impl Iterator<Item = f64> + '_ {
    qs.iter().flat_map(|&q| rotation::to_wxyz(q))
}

fn vecs(vs: &[DVec3]) -> impl Iterator<Item = f64> + '_ {
    vs.iter().flat_map(|v| v.to_array())
}

fn check(golden: &str, bvh_file: &str) {
    let (Some(npz), Some(bvh_path)) = (fileio::fixture(golden), fileio::fixture(bvh_file)) else { return };
    let mut g = Golden { npz: fileio::Npz::open(&npz).unwrap() };
    let bvh = Bvh::read(&bvh_path, ReadOptions::default()).unwrap();

    // Parsing: exact.
    let parents: Vec<Option<usize>> =
        g.get("parents").data.iter().map(|&p| (p >= 0.0).then_some(p as usize)).collect();
    assert_eq!(bvh.skeleton.parents(), parents, "{golden}: parents");
    let offsets = g.get("offsets");
    assert_eq!(
        max_diff("offsets", bvh.skeleton.joints.iter().flat_map(|j| j.offset.to_array()), &offsets.data),
        0.0
    );
    assert_eq!(bvh.frame_time_s, g.get("frame_time").scalar());
    assert_eq!(bvh.frames() as f64, g.get("n_frames_in_file").scalar());
    let channel_values = g.get("channel_values");
    let frames = channel_values.shape[0];
    let head = Bvh { values: bvh.values[..channel_values.data.len()].to_vec(), ..bvh.clone() };
    assert_eq!(head.values, channel_values.data, "{golden}: channel_values");

    // Local pose.
    let pose = head.local_pose();
    assert_eq!((pose.frames, pose.joints), (frames, parents.len()));
    assert_eq!(max_diff("local_pos", vecs(&pose.pos), &g.get("local_pos").data), 0.0, "{golden}: local_pos");
    within(golden, "local_quat", quats(&pose.rot), &g.get("local_quat").data, 1e-12);
    let mut unrolled = pose.rot.clone();
    rotation::unroll(&mut unrolled, pose.joints);
    within(golden, "local_quat_unrolled", quats(&unrolled), &g.get("local_quat_unrolled").data, 1e-12);

    // Forward kinematics.
    let (grot, gpos) = motion::fk(&parents, &pose);
    within(golden, "global_pos", vecs(&gpos), &g.get("global_pos").data, 1e-9);
    within(golden, "global_quat", quats(&grot), &g.get("global_quat").data, 1e-12);

    // End Sites.
    let sites = bvh.skeleton.end_sites();
    let owners: Vec<f64> = sites.iter().map(|&(p, _)| p as f64).collect();
    assert_eq!(owners, g.get("end_site_parent").data, "{golden}: end_site_parent");
    assert_eq!(
        max_diff(
            "end_site_offset",
            sites.iter().flat_map(|s| s.1.to_array()),
            &g.get("end_site_offset").data
        ),
        0.0
    );
    let site_pos = end_site_positions(&sites, pose.joints, &grot, &gpos);
    within(golden, "end_site_global_pos", vecs(&site_pos), &g.get("end_site_global_pos").data, 1e-9);
    eprintln!("{golden}: {frames} frames × {} joints match", pose.joints);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fk_zeggs_067() {
    check("golden/fk_zeggs_067.npz", "zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fk_cmu_01_01() {
    check("golden/fk_cmu_01_01.npz", "bvh/cmu_01_01_assimp.bvh");
}

/// ZXY order; the file has one motion line more than `Frames: 3069` (assimp's), which is left.
#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fk_boxing_toes() {
    check("golden/fk_boxing_toes.npz", "bvh/Boxing_Toes_assimp.bvh");
}

/// XYZ order; the root OFFSET is replaced by its position channels.
#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fk_pymo_walk() {
    check("golden/fk_pymo_walk.npz", "bvh/pymo_AV_8Walk_Meredith_HVHA_Rep1.bvh");
}

/// Six channels on every joint, CRLF, exponent floats.
#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fk_geno_bind() {
    check("golden/fk_geno_bind.npz", "zeggs/Geno_bind.bvh");
}
