//! The viewer end to end in headless Chromium (Debian's `chromium`; skipped with a message without it):
//! the page loads three.js from the binary, draws both skeletons, counts the joints and plays.
mod common;

use generate::{Generator, OutputOptions, Settings};
use serve::ViewFiles;
use std::path::{Path, PathBuf};
use std::process::Command;

const CHROMIUM: &str = "/usr/bin/chromium";

/// A generated motion as BVH text: `seconds` of the test speech, `seed` for the sampler.
fn generated(generator: &Generator, seconds: f64, seed: u64) -> String {
    let speech = generator.encode_speech(&common::speech_samples(seconds)).unwrap();
    let settings = Settings { emotion: "happy".into(), steps: 3, seed, ..Settings::default() };
    let motion = generator.generate(&speech, None, &settings, |_| {}).unwrap();
    generator.to_bvh(&motion.normalised, &OutputOptions::default()).unwrap().to_string()
}

/// Headless Chromium on `url` with a fresh profile, after `budget_ms` of virtual time.
fn chromium(url: &str, budget_ms: u32, extra: &[String]) -> std::process::Output {
    let profile = tempfile::tempdir().unwrap();
    Command::new(CHROMIUM)
        .args(["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run"])
        .args(["--disable-background-networking", "--disable-component-update", "--disable-sync"])
        .args(["--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--window-size=1000,600"])
        .arg(format!("--user-data-dir={}", profile.path().display()))
        .arg(format!("--virtual-time-budget={budget_ms}"))
        .args(extra)
        .arg(url)
        .output()
        .expect("running chromium")
}

/// The page's `<body data-*>` state after `budget_ms`: (joints, frame, time in seconds, frames
/// rendered, mannequins dressed).
fn page_state(url: &str, budget_ms: u32) -> (usize, usize, f64, usize, usize) {
    let run = chromium(url, budget_ms, &["--dump-dom".to_string()]);
    let dom = String::from_utf8_lossy(&run.stdout);
    let attr = |name: &str| -> String {
        let key = format!("data-{name}=\"");
        let start = dom.find(&key).unwrap_or_else(|| {
            panic!("no {key} in the page: {dom}\n{}", String::from_utf8_lossy(&run.stderr))
        }) + key.len();
        dom[start..].split('"').next().unwrap().to_string()
    };
    let number = |name: &str| attr(name).parse::<f64>().unwrap();
    let count = |name: &str| number(name) as usize;
    (count("joints"), count("frame"), number("time"), count("rendered"), count("mannequins"))
}

/// Luminance variance and the counts of the generated (blue), reference (orange) and light grey
/// (a character's own material) pixels.
fn inspect(png_path: &Path) -> (f64, usize, usize, usize) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(png_path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size().unwrap()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    // The stage only: the bars at the top (36 px) and bottom (40 px) hold the controls, whose
    // slider is blue.
    let row = info.width as usize * channels;
    let stage = &buf[36 * row..info.buffer_size() - 40 * row];
    let pixels: Vec<&[u8]> = stage.chunks(channels).collect();
    let luma: Vec<f64> =
        pixels.iter().map(|p| 0.299 * p[0] as f64 + 0.587 * p[1] as f64 + 0.114 * p[2] as f64).collect();
    let mean = luma.iter().sum::<f64>() / luma.len() as f64;
    let variance = luma.iter().map(|l| (l - mean).powi(2)).sum::<f64>() / luma.len() as f64;
    let blue = pixels.iter().filter(|p| p[2] > 150 && p[2] as i32 - p[0] as i32 > 60).count();
    let orange = pixels.iter().filter(|p| p[0] > 150 && p[0] as i32 - p[2] as i32 > 60).count();
    let grey = pixels
        .iter()
        .filter(|p| {
            p[..3].iter().all(|&c| c > 120)
                && p[..3].iter().max().unwrap() - p[..3].iter().min().unwrap() < 30
        })
        .count();
    (variance, blue, orange, grey)
}

/// Two generated motions of `seconds` to show side by side, or `None` (with the reason printed) where
/// Chromium or the fixtures are missing.
fn two_motions(dir: &Path, seconds: f64, emotion: &str) -> Option<ViewFiles> {
    if !Path::new(CHROMIUM).exists() {
        println!("skipped: {CHROMIUM} is missing (apt-get install -y chromium)");
        return None;
    }
    let generator = Generator::load(&common::checkpoint(dir)?, None, None).unwrap();
    Some(ViewFiles {
        motion: generated(&generator, seconds, 1),
        compare: Some(generated(&generator, seconds, 2)),
        audio: None,
        emotion: Some(emotion.into()),
        character: None,
    })
}

/// The page at `url` shows the 75-joint skeleton dressed as two mannequins, and its clock moves on.
fn assert_plays(url: &str) {
    // Virtual time pauses while the page loads, and software WebGL on a busy machine sometimes draws
    // only the first frame within a budget: a longer budget then shows the later frames.
    let mut state = (0, 0, 0.0, 0, 0);
    for budget_ms in [3000, 6000, 12000] {
        state = page_state(url, budget_ms);
        let (_, frame, time, rendered, _) = state;
        if rendered >= 2 && time > 0.0 && frame > 0 {
            break;
        }
        println!("after {budget_ms} ms of virtual time: frame {frame} at {time} s, {rendered} rendered");
    }
    let (joints, frame, time, rendered, mannequins) = state;
    assert_eq!(joints, motion::zeggs::JOINT_COUNT, "the ZeroEGGS skeleton has 75 joints");
    assert_eq!(mannequins, 2, "both motions are shown on the skinned mannequin");
    assert!(
        rendered >= 2 && time > 0.0 && frame > 0,
        "time advances: frame {frame} at {time} s, {rendered} rendered"
    );
}

/// Serves `files`, checks that the page plays, and inspects a screenshot saved as `name` in the
/// temporary folder (see [`inspect`]).
fn serve_and_screenshot(files: ViewFiles, name: &str) -> (f64, usize, usize, usize) {
    let runtime = tokio::runtime::Runtime::new().unwrap();
    let addr = runtime.block_on(common::start(files.app()));
    let url = format!("http://{addr}/");
    assert_plays(&url);
    let shot: PathBuf = std::env::temp_dir().join(name);
    let run = chromium(&url, 2000, &[format!("--screenshot={}", shot.display())]);
    assert!(shot.is_file(), "no screenshot: {}", String::from_utf8_lossy(&run.stderr));
    let found = inspect(&shot);
    let (variance, blue, orange, grey) = found;
    println!("screenshot: {} (luminance variance {variance:.1}; pixels: {blue} blue, {orange} orange, {grey} grey)", shot.display());
    found
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn the_viewer_draws_both_skeletons_and_plays() {
    let dir = tempfile::tempdir().unwrap();
    let Some(files) = two_motions(dir.path(), 4.0, "happy") else { return };
    let (variance, blue, orange, _) = serve_and_screenshot(files, "ohgesture-viewer-test.png");
    assert!(variance > 20.0, "the canvas is blank (variance {variance})");
    // Stick figures alone cover a few hundred pixels each; the mannequins about ten thousand.
    assert!(blue > 3000 && orange > 3000, "both mannequins are drawn: {blue} blue, {orange} orange pixels");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn the_standalone_page_plays_from_disk() {
    let dir = tempfile::tempdir().unwrap();
    let Some(files) = two_motions(dir.path(), 2.0, "sad") else { return };
    let page = dir.path().join("viewer.html");
    std::fs::write(&page, files.standalone_html()).unwrap();
    // No server: the modules and motions come from the page itself over file://.
    assert_plays(&format!("file://{}", page.display()));
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn a_users_character_plays_the_motion() {
    let dir = tempfile::tempdir().unwrap();
    let Some(mut files) = two_motions(dir.path(), 2.0, "happy") else { return };
    // A character of another rig: the Mixamo skeleton, skinned, in its own grey material.
    let mixamo =
        motion::Bvh::read(fileio::fixture("bvh/bvhpy_mixamo_freebvh.bvh").unwrap(), Default::default())
            .unwrap();
    let path = dir.path().join("character.glb");
    rig::write_glb(&mixamo, &rig::GlbOptions::default(), &path).unwrap();
    files = files.with_character(&path).unwrap();
    let (_, blue, orange, grey) = serve_and_screenshot(files, "ohgesture-viewer-character.png");
    assert!(
        grey > 3000 && orange > 3000,
        "the character (grey) and the reference mannequin (orange) are drawn"
    );
    assert!(
        blue < 300,
        "the generated motion is on the character, not the blue mannequin: {blue} blue pixels"
    );
    let err = ViewFiles { character: None, ..two_motions(dir.path(), 1.0, "sad").unwrap() }
        .with_character(&dir.path().join("missing.glb"))
        .unwrap_err();
    assert!(err.to_string().contains("missing.glb"), "{err}");
}
