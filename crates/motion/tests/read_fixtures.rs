//! Every BVH in `fixtures/bvh/` and `fixtures/zeggs/` (and the DSG writer's output in `golden/`) reads
//! with the skeleton and frame count its manifest gives, and survives a canonical write:
//! `parse(write(parse(f))) == parse(f)` to print precision (six decimals).

use motion::{Bvh, ReadOptions, SyntaxError};
use std::path::Path;

/// (file, joints, frames); `None` frames: not stated by the manifest.
const EXPECTED: &[(&str, usize, Option<usize>)] = &[
    ("bvh/Boxing_Toes_assimp.bvh", 21, Some(3069)),
    ("bvh/bvhpy_mixamo_freebvh.bvh", 55, Some(69)),
    ("bvh/bvhpy_mocapbank_crlf.bvh", 19, Some(455)),
    ("bvh/cmu_01_01_assimp.bvh", 31, Some(2752)),
    ("bvh/dme_example_mixed_eol.bvh", 31, Some(278)),
    ("bvh/dme_xia_angry_13_000.bvh", 31, Some(140)),
    ("bvh/dme_xia_rest_1frame.bvh", 31, Some(1)),
    ("bvh/pymo_AV_8Walk_Meredith_HVHA_Rep1.bvh", 23, Some(1064)),
    ("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh", 75, Some(2065)),
    ("zeggs/Geno_bind.bvh", 75, Some(2)),
    ("zeggs/Geno_stance.bvh", 75, None),
    ("golden/dsg_pose2bvh_out.bvh", 75, Some(600)),
];

fn assert_same_to_print_precision(a: &Bvh, b: &Bvh, file: &str) {
    assert_eq!(a.frame_time_s, b.frame_time_s, "{file}");
    assert_eq!(a.skeleton.joints.len(), b.skeleton.joints.len(), "{file}");
    for (x, y) in a.skeleton.joints.iter().zip(&b.skeleton.joints) {
        assert_eq!((&x.name, x.parent, &x.channels), (&y.name, y.parent, &y.channels), "{file}");
        assert!((x.offset - y.offset).abs().max_element() <= 5e-7, "{file}: {}", x.name);
        match (x.end_site, y.end_site) {
            (Some(p), Some(q)) => assert!((p - q).abs().max_element() <= 5e-7, "{file}"),
            (p, q) => assert_eq!(p.is_some(), q.is_some(), "{file}: End Site of {}", x.name),
        }
    }
    assert_eq!(a.values.len(), b.values.len(), "{file}");
    let worst = a.values.iter().zip(&b.values).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max);
    assert!(worst <= 5e-7 + 1e-12, "{file}: values differ by {worst}");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn every_fixture_reads_and_round_trips() {
    let Some(dir) = fileio::fixtures_dir() else { return };
    let mut seen = 0;
    for sub in ["bvh", "zeggs"] {
        for entry in std::fs::read_dir(dir.join(sub)).unwrap() {
            let path = entry.unwrap().path();
            if path.extension().is_some_and(|e| e == "bvh") {
                let rel = format!("{sub}/{}", path.file_name().unwrap().to_string_lossy());
                assert!(EXPECTED.iter().any(|e| e.0 == rel), "{rel} is not in the expected list");
                seen += 1;
            }
        }
    }
    assert_eq!(seen, EXPECTED.len() - 1, "every fixture BVH is checked");
    let tmp = tempfile::tempdir().unwrap();
    for &(file, joints, frames) in EXPECTED {
        let path = dir.join(file);
        let bvh = Bvh::read(&path, ReadOptions::default()).unwrap();
        assert_eq!(bvh.skeleton.joints.len(), joints, "{file}");
        if let Some(frames) = frames {
            assert_eq!(bvh.frames(), frames, "{file}");
        }
        let out = tmp.path().join(Path::new(file).file_name().unwrap());
        bvh.write(&out).unwrap();
        let back = Bvh::read(&out, ReadOptions::default()).unwrap();
        assert_same_to_print_precision(&back, &bvh, file);
    }
}

/// assimp writes one motion line more than its `Frames:`; the declared count is read.
#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn boxing_toes_reads_its_declared_frames() {
    let Some(path) = fileio::fixture("bvh/Boxing_Toes_assimp.bvh") else { return };
    assert_eq!(Bvh::read(&path, ReadOptions::default()).unwrap().frames(), 3069);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn fewer_motion_lines_than_declared_is_an_error_naming_both() {
    let Some(path) = fileio::fixture("bvh/Boxing_Toes_assimp.bvh") else { return };
    let text = std::fs::read_to_string(&path).unwrap();
    let text: Vec<&str> =
        text.lines().map(|l| if l.starts_with("Frames:") { "Frames: 4000" } else { l }).collect();
    let Err(err) = Bvh::parse(&text.join("\n"), "boxing.bvh", ReadOptions::default()) else {
        panic!("4000 frames declared over 3070 lines read without an error")
    };
    let (_, kind) = err.syntax().expect("a syntax error");
    assert_eq!(kind, &SyntaxError::MissingFrames { declared: 4000, found: 3070 });
    let msg = err.to_string();
    assert!(msg.contains("boxing.bvh:") && msg.contains("'Frames: 4000'") && msg.contains("3070"), "{msg}");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn mixed_line_endings_count_lines_like_an_editor() {
    let Some(path) = fileio::fixture("bvh/dme_example_mixed_eol.bvh") else { return };
    let text = std::fs::read_to_string(&path).unwrap();
    let bvh = Bvh::parse(&text, &path, ReadOptions::default()).unwrap();
    // Break the value count on the last motion line; the error must name that line.
    let last = text.trim_end().rfind(['\n']).unwrap();
    let broken = format!("{} 1.0\n", text.trim_end());
    let err = Bvh::parse(&broken, &path, ReadOptions::default()).unwrap_err();
    let line = text[..last].matches('\n').count() + 2;
    let (got, _) = err.syntax().unwrap();
    assert_eq!(got, line, "{err}");
    assert!(err.to_string().contains(&format!("has {} values", bvh.skeleton.channel_count() + 1)), "{err}");
}
