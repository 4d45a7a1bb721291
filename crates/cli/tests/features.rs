//! End-to-end tests of `ohgesture features encode|decode`.

use std::path::Path;
use std::process::Command;

fn ohgesture(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn encode_matches_dsg_and_decode_round_trips() {
    let Some(take) = fileio::fixture("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh") else { return };
    let golden = fileio::fixture("golden/zeggs_features_067.npz").unwrap();
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("f.npy");
    let out = ohgesture(&["features", "encode", s(&take), "--fps", "native", "-o", s(&npy), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(summary["frames"], 2065);

    let ours: fileio::Array<f32> = fileio::read_npy(&npy).unwrap();
    let theirs = fileio::read_npz_member::<f64>(&golden, "features_fps60_passthrough").unwrap();
    assert_eq!(ours.shape, theirs.shape);
    // MANIFEST §4 per-block tolerances (velocities 5e-4, positions and gaze 5e-5, rotations 5e-6).
    let tolerance = |col: usize| match col {
        7..13 | 688..1138 => 5e-4,
        3..7 | 238..688 => 5e-6,
        _ => 5e-5,
    };
    for (i, (a, b)) in ours.data.iter().zip(&theirs.data).enumerate() {
        let col = i % 1141;
        assert!((*a as f64 - b).abs() <= tolerance(col), "frame {} col {col}: {a} vs {b}", i / 1141);
    }

    // Back to BVH at the file's rate without smoothing: every joint where it was.
    let bvh = dir.path().join("back.bvh");
    let out = ohgesture(&[
        "features",
        "decode",
        s(&npy),
        "-o",
        s(&bvh),
        "--input-fps",
        "30",
        "--fps",
        "30",
        "--no-smooth",
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let read = |p: &Path| motion::Bvh::read(p, motion::ReadOptions::default()).unwrap();
    let (a, b) = (read(&take), read(&bvh));
    let (_, pa) = motion::fk(&a.skeleton.parents(), &a.local_pose());
    let (_, pb) = motion::fk(&b.skeleton.parents(), &b.local_pose());
    let worst = pa.iter().zip(&pb).map(|(x, y)| (*x - *y).abs().max_element()).fold(0.0, f64::max);
    assert!(worst <= 0.01, "{worst} cm");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn normalised_decode_reproduces_dsg_with_repeat_frames() {
    let Some(io) = fileio::fixture("golden/dsg_pose2bvh_io.npz") else { return };
    let mean = fileio::fixture("zeggs/dsg_zeggs_mean_1141.npz").unwrap();
    let golden = std::fs::read_to_string(fileio::fixture("golden/dsg_pose2bvh_out.bvh").unwrap()).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("normalized.npy");
    let x = fileio::read_npz_member::<f32>(&io, "normalized_input").unwrap();
    fileio::write_npy(&npy, &x).unwrap();
    let bvh = dir.path().join("out.bvh");
    let out =
        ohgesture(&["features", "decode", s(&npy), "-o", s(&bvh), "--stats", s(&mean), "--repeat-frames"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let ours = std::fs::read_to_string(&bvh).unwrap();
    let header =
        |t: &str| t.lines().take_while(|l| !l.starts_with("Frame Time")).collect::<Vec<_>>().join("\n");
    assert_eq!(header(&ours), header(&golden));
    assert_eq!(ours.lines().count(), golden.lines().count());
    // Root positions (3 columns a line) within 1e-4 cm; the angles are checked in the library test.
    for (a, b) in ours.lines().zip(golden.lines()).skip(header(&golden).lines().count() + 1) {
        let nums =
            |l: &str| l.split_whitespace().take(3).map(|v| v.parse::<f64>().unwrap()).collect::<Vec<_>>();
        let (a, b) = (nums(a), nums(b));
        assert!(a.iter().zip(&b).all(|(x, y)| (x - y).abs() <= 1e-4), "{a:?} vs {b:?}");
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn errors_name_the_problem() {
    let Some(cmu) = fileio::fixture("bvh/cmu_01_01_assimp.bvh") else { return };
    let dir = tempfile::tempdir().unwrap();
    let npy = dir.path().join("f.npy");
    let out = ohgesture(&["features", "encode", s(&cmu), "-o", s(&npy)]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cmu_01_01_assimp.bvh") && err.contains("missing joints") && err.contains("LowerBack"),
        "{err}"
    );
    assert!(!npy.exists());

    let wrong = dir.path().join("wrong.npy");
    fileio::write_npy(&wrong, &fileio::Array::new(vec![2, 3], vec![0f32; 6])).unwrap();
    let out = ohgesture(&["features", "decode", s(&wrong), "-o", s(&dir.path().join("x.bvh"))]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("expected (frames, 1141)"));
}
