//! The reduced demo through the library: the stages arrive in order, each draws what it says, and
//! the figures it returns are the ones it wrote. (The binary's artefacts: `crates/cli/tests/demo.rs`.)

/// Records what the demo tells its observer.
#[derive(Default)]
struct Record {
    stages: Vec<(usize, String)>,
    bars: Vec<String>,
}

impl demo::Observer for Record {
    fn stage(&mut self, n: usize, name: &str) {
        self.stages.push((n, name.to_string()));
    }

    fn bar(&mut self, unit: &str) -> indicatif::ProgressBar {
        self.bars.push(format!("{} {unit}", self.stages.len()));
        indicatif::ProgressBar::hidden()
    }
}

#[test]
fn the_quick_demo_reports_its_stages_and_writes_what_it_returns() {
    let dir = tempfile::tempdir().unwrap();
    let options = demo::Options { quick: true, ..demo::Options::new(dir.path().join("demo")) };
    let mut record = Record::default();
    let outcome = demo::run(&options, &mut record).unwrap();
    let expected: Vec<_> = demo::STAGES.iter().enumerate().map(|(i, s)| (i + 1, s.to_string())).collect();
    assert_eq!(record.stages, expected);
    assert_eq!(record.bars, ["1 takes", "3 training", "5 autoencoder epochs"], "one bar per long step");
    assert!(outcome.trained.step > 0 && !outcome.trained.stopped, "{:?}", outcome.trained);
    assert!((0.0..=1.0).contains(&outcome.figures.accuracy));
    let own = outcome.figures.own_emotion_accuracy().expect("the report has the own-emotion accuracy");
    assert!((0.0..=1.0).contains(&own));
    assert!(outcome.figures.report.latent_extractor.as_deref().unwrap_or("").contains("autoencoder"));
    let written: serde_json::Value =
        serde_json::from_slice(&std::fs::read(outcome.layout.dir("report").join("report.json")).unwrap())
            .unwrap();
    // Compared as parsed back, as the file's numbers are (serde_json's parser may round the last digit).
    let returned: serde_json::Value = serde_json::from_str(&outcome.summary_json().to_string()).unwrap();
    assert_eq!(written["demo"], returned);
    let pairs = &outcome.figures.report.pairs;
    assert!(pairs.iter().any(|p| p.name == outcome.shown.0), "the viewer shows a held-out take");
    assert!(outcome.layout.viewer_page().is_file());
    let glb = std::fs::read(outcome.layout.take("generated", &outcome.shown.0, "glb")).unwrap();
    assert_eq!(&glb[..4], b"glTF", "a character file beside the generated BVH");
}
