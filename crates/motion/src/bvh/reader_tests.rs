//! Reader tests: every quirk the reader must accept, and every error class with the line it names.

use crate::bvh::{Bvh, BvhError, ReadOptions, SyntaxError};
use crate::skeleton::Channel::*;
use glam::DVec3;

/// A two-joint file; line numbers: ROOT 2, Spine JOINT 6, Spine CHANNELS 9, MOTION 16, Frames 17,
/// Frame Time 18, motion lines 19 and 20.
const SMALL: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 1 2 3
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
\tJOINT Spine
\t{
\t\tOFFSET 0 10 0
\t\tCHANNELS 3 Zrotation Yrotation Xrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 5 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: .0083333
1 2 3 0 0 0 0 0 0
-0 2.3e-05 3 10 20 30 40 50 60
";

fn parse(text: &str) -> Result<Bvh, BvhError> {
    Bvh::parse(text, "test.bvh", ReadOptions::default())
}

fn lenient(text: &str) -> Result<Bvh, BvhError> {
    Bvh::parse(text, "test.bvh", ReadOptions { lenient: true })
}

/// `SMALL` with line `line` (1-based) replaced by `with` (or removed when `with` is `None`).
fn edit(line: usize, with: Option<&str>) -> String {
    let mut lines: Vec<&str> = SMALL.lines().collect();
    match with {
        Some(w) => lines[line - 1] = w,
        None => {
            lines.remove(line - 1);
        }
    }
    lines.join("\n") + "\n"
}

/// Parses `text`, expects a syntax error, checks its line and that the message (with path and line)
/// contains every one of `parts`; returns the error kind.
fn fails_at(text: &str, line: usize, parts: &[&str]) -> SyntaxError {
    let err = parse(text).expect_err("should fail");
    let message = err.to_string();
    let (got_line, kind) = err.syntax().unwrap_or_else(|| panic!("not a syntax error: {message}"));
    assert_eq!(got_line, line, "{message}");
    assert!(message.starts_with(&format!("test.bvh:{line}: ")), "{message}");
    for part in parts {
        assert!(message.contains(part), "'{message}' lacks '{part}'");
    }
    kind.clone()
}

#[test]
fn reads_the_small_file() {
    let bvh = parse(SMALL).unwrap();
    let joints = &bvh.skeleton.joints;
    assert_eq!(joints.len(), 2);
    assert_eq!((joints[0].name.as_str(), joints[0].parent), ("Hips", None));
    assert_eq!((joints[1].name.as_str(), joints[1].parent), ("Spine", Some(0)));
    assert_eq!(joints[0].offset, DVec3::new(1.0, 2.0, 3.0));
    assert_eq!(joints[0].channels, vec![Xposition, Yposition, Zposition, Zrotation, Yrotation, Xrotation]);
    assert_eq!(joints[1].channels, vec![Zrotation, Yrotation, Xrotation]);
    assert_eq!((joints[0].end_site, joints[1].end_site), (None, Some(DVec3::new(0.0, 5.0, 0.0))));
    assert_eq!(bvh.frame_time_s, 0.0083333);
    assert_eq!(bvh.frames(), 2);
    assert_eq!(bvh.frame(1), &[-0.0, 2.3e-05, 3.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0]);
    assert!(bvh.frame(1)[0].is_sign_negative());
}

#[test]
fn line_endings_and_whitespace_do_not_matter() {
    let want = parse(SMALL).unwrap();
    let crlf = SMALL.replace('\n', "\r\n");
    let cr = SMALL.replace('\n', "\r");
    let mixed: String =
        SMALL.lines().enumerate().map(|(i, l)| l.to_string() + ["\n", "\r\n"][i % 2]).collect();
    let spaces = SMALL.replace('\t', "    ").replace('\n', "  \t\n");
    let squashed = SMALL.replace("\t", "").replace(" ", "  \t ");
    for text in [crlf, cr, mixed, spaces, squashed] {
        assert_eq!(parse(&text).unwrap(), want, "{text:?}");
    }
    // Lines still count right with CRLF: the bad channel is on line 9.
    let bad = edit(9, Some("CHANNELS 3 Zrotation Yrotation Qrotation")).replace('\n', "\r\n");
    fails_at(&bad, 9, &["Qrotation"]);
}

#[test]
fn names_with_colons_spaces_and_braces_on_the_same_line() {
    let text = edit(2, Some("ROOT mixamorig:Hips {")).replace("\tJOINT Spine", "\tJOINT Left Arm:1");
    let text = edit_text(&text, 3, None);
    let bvh = parse(&text).unwrap();
    assert_eq!(bvh.skeleton.joints[0].name, "mixamorig:Hips");
    assert_eq!(bvh.skeleton.joints[1].name, "Left Arm:1");
}

fn edit_text(text: &str, line: usize, with: Option<&str>) -> String {
    let mut lines: Vec<&str> = text.lines().collect();
    match with {
        Some(w) => lines[line - 1] = w,
        None => {
            lines.remove(line - 1);
        }
    }
    lines.join("\n") + "\n"
}

#[test]
fn keywords_are_case_insensitive_and_channels_may_be_any_subset() {
    let text =
        "hierarchy\nroot A\n{\noffset 0 0 0\nchannels 2 Yposition xrotation\njoint B\n{\noffset 1 0 0\n}\n\
                JOINT C\n{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\nend site\n{\nOFFSET 0 0 1\n}\n}\n}\n\
                motion\nframes: 1\nframe time: 0.5\n7 8 9 \n\n\n";
    let bvh = parse(text).unwrap();
    let j = &bvh.skeleton.joints;
    assert_eq!(j.iter().map(|j| j.name.as_str()).collect::<Vec<_>>(), ["A", "B", "C"]);
    assert_eq!(bvh.skeleton.parents(), vec![None, Some(0), Some(0)]);
    assert_eq!((j[0].channels.clone(), j[1].channels.clone()), (vec![Yposition, Xrotation], vec![]));
    assert_eq!(bvh.values, vec![7.0, 8.0, 9.0]);
}

#[test]
fn one_frame_zero_frames_and_several_roots() {
    let one = edit(17, Some("Frames: 1"));
    let one = edit_text(&one, 20, None);
    assert_eq!(parse(&one).unwrap().frames(), 1);
    let zero = SMALL.split("Frames").next().unwrap().to_string() + "Frames: 0\nFrame Time: 0.1\n";
    assert_eq!(parse(&zero).unwrap().frames(), 0);
    let roots = "HIERARCHY\nROOT A\n{\nOFFSET 0 0 0\nCHANNELS 1 Xrotation\n}\nROOT B\n{\nOFFSET 1 0 0\n\
                 CHANNELS 1 Yrotation\n}\nMOTION\nFrames: 1\nFrame Time: 1\n1 2\n";
    assert_eq!(parse(roots).unwrap().skeleton.parents(), vec![None, None]);
}

#[test]
fn any_depth_without_recursion() {
    // The reader and writer keep explicit stacks, so depth is limited only by memory. (The written file
    // indents every level, so its size grows with the square of the depth: keep the test small.)
    let depth = 3_000;
    let mut text = String::from("HIERARCHY\nROOT J0\n{\nOFFSET 0 0 0\nCHANNELS 1 Zrotation\n");
    for i in 1..depth {
        text += &format!("JOINT J{i}\n{{\nOFFSET 0 1 0\nCHANNELS 1 Zrotation\n");
    }
    text += &"}\n".repeat(depth);
    text += &format!("MOTION\nFrames: 1\nFrame Time: 0.1\n{}\n", vec!["1.5"; depth].join(" "));
    let bvh = parse(&text).unwrap();
    assert_eq!(bvh.skeleton.joints[depth - 1].parent, Some(depth - 2));
    assert_eq!(parse(&bvh.to_string()).unwrap(), bvh);
}

#[test]
fn empty_file() {
    fails_at("", 1, &["empty"]);
    fails_at("  \r\n\t\n", 3, &["empty"]);
}

#[test]
fn missing_hierarchy_or_motion() {
    fails_at(&edit(1, Some("HIERARCHIE")), 1, &["expected HIERARCHY, found 'HIERARCHIE'"]);
    let cut: String = SMALL.lines().take(15).map(|l| l.to_string() + "\n").collect();
    fails_at(&cut, 16, &["expected MOTION, found the end of the file"]);
    fails_at(&edit(16, Some("MOTON")), 16, &["expected ROOT or MOTION, found 'MOTON'"]);
    fails_at("HIERARCHY\nMOTION\n", 2, &["expected ROOT, found 'MOTION'"]);
    let no_frames = SMALL.split("Frames").next().unwrap();
    fails_at(no_frames, 17, &["expected Frames:, found the end of the file"]);
    fails_at(&edit(18, Some("Frame Rate: 3")), 18, &["expected Time:, found 'Rate:'"]);
}

#[test]
fn unbalanced_braces() {
    let kind =
        fails_at(&edit(13, None), 15, &["unbalanced braces", "inside joint 'Hips' (opened on line 2)"]);
    assert!(matches!(kind, SyntaxError::Unbalanced { .. }));
    fails_at(&edit(16, Some("}")), 16, &["unbalanced braces: '}' with no open '{'"]);
    let cut: String = SMALL.lines().take(13).map(|l| l.to_string() + "\n").collect();
    fails_at(
        &cut,
        14,
        &["unbalanced braces: the end of the file comes inside joint 'Spine' (opened on line 6)"],
    );
    fails_at(&edit(7, Some("\t(")), 7, &["expected {, found '('"]);
}

#[test]
fn unknown_and_repeated_channels() {
    let kind = fails_at(
        &edit(9, Some("CHANNELS 3 Zrotation Wrotation Xrotation")),
        9,
        &["unknown channel 'Wrotation'"],
    );
    assert_eq!(kind, SyntaxError::UnknownChannel { name: "Wrotation".into() });
    fails_at(
        &edit(9, Some("CHANNELS 3 Zrotation Zrotation Xrotation")),
        9,
        &["channel Zrotation is listed twice for joint 'Spine'"],
    );
    fails_at(&edit(9, Some("CHANNELS 7 Zrotation")), 9, &["CHANNELS count of joint 'Spine'", "'7'"]);
    fails_at(&edit(9, Some("CHANNELS three Zrotation")), 9, &["CHANNELS count", "'three'"]);
}

#[test]
fn wrong_number_of_values_names_line_expected_and_found() {
    let kind = fails_at(&edit(20, Some("1 2 3 4 5 6 7 8")), 20, &["frame 1 has 8 values, expected 9"]);
    assert_eq!(kind, SyntaxError::ValueCount { frame: 1, expected: 9, found: 8 });
    fails_at(&edit(19, Some("1 2 3 4 5 6 7 8 9 10")), 19, &["frame 0 has 10 values, expected 9"]);
}

#[test]
fn non_numeric_values_name_the_field() {
    fails_at(
        &edit(19, Some("1 abc 3 0 0 0 0 0 0")),
        19,
        &["frame 0, value 2 (Hips Yposition): 'abc' is not a number"],
    );
    fails_at(
        &edit(20, Some("1 2 3 0 0 0 0 0 1,5")),
        20,
        &["value 9 (Spine Xrotation): '1,5' is not a number"],
    );
    fails_at(&edit(8, Some("OFFSET 0 x 0")), 8, &["OFFSET y of joint 'Spine': 'x' is not a number"]);
    fails_at(&edit(12, Some("OFFSET 0 0 zz")), 12, &["OFFSET z of the End Site of 'Spine': 'zz'"]);
    fails_at(
        &edit(17, Some("Frames: many")),
        17,
        &["Frames: expected a whole number of frames, found 'many'"],
    );
    fails_at(&edit(18, Some("Frame Time: fast")), 18, &["Frame Time: 'fast' is not a number"]);
    fails_at(&edit(18, Some("Frame Time: 0")), 18, &["Frame Time: must be a positive number of seconds"]);
}

#[test]
fn nan_and_infinity_are_rejected() {
    for bad in ["nan", "NaN", "inf", "-infinity", "1e999"] {
        let line = format!("1 2 3 0 {bad} 0 0 0 0");
        fails_at(
            &edit(19, Some(&line)),
            19,
            &[&format!("value 5 (Hips Yrotation): '{bad}' is not a finite number")],
        );
    }
    fails_at(
        &edit(4, Some("OFFSET 1 inf 3")),
        4,
        &["OFFSET y of joint 'Hips': 'inf' is not a finite number"],
    );
}

#[test]
fn duplicate_joint_names() {
    let kind =
        fails_at(&edit(6, Some("JOINT Hips")), 6, &["duplicate joint name 'Hips' (first defined on line 2)"]);
    assert_eq!(kind, SyntaxError::DuplicateJoint { name: "Hips".into(), first_line: 2 });
}

#[test]
fn repeated_or_missing_parts_of_a_joint() {
    fails_at(&edit(5, Some("OFFSET 0 0 0")), 5, &["OFFSET of joint 'Hips' is given twice"]);
    fails_at(&edit(8, None), 6, &["joint 'Spine' has no OFFSET"]);
    fails_at(&edit(12, None), 10, &["the End Site of 'Spine' has no OFFSET"]);
    fails_at(&edit(10, Some("End Zone")), 10, &["expected End Site, found 'End Zone'"]);
}

#[test]
fn extra_motion_lines_are_left_and_missing_ones_are_an_error_unless_lenient() {
    let more = edit(17, Some("Frames: 1"));
    assert_eq!(parse(&more).unwrap().frames(), 1);
    assert_eq!(lenient(&more).unwrap().frames(), 1);
    let fewer = edit(17, Some("Frames: 5"));
    fails_at(&fewer, 17, &["'Frames: 5' but only 2 motion lines are present", "lenient read takes those 2"]);
    assert_eq!(lenient(&fewer).unwrap(), parse(SMALL).unwrap());
}

#[test]
fn io_errors_name_the_file() {
    let err = Bvh::read("/nonexistent/dir/x.bvh", ReadOptions::default()).unwrap_err();
    assert!(matches!(err, BvhError::Io { .. }));
    assert!(err.to_string().starts_with("/nonexistent/dir/x.bvh: "), "{err}");
}
