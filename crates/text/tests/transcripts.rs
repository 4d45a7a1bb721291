//! Every transcript fixture parses; the TextGrid, TSV and CSV of the same ZeroEGGS take agree.

use text::{read_transcript, Format, ReadOptions, Transcript};

fn read(rel: &str, tier: Option<&str>) -> Option<Transcript> {
    let path = fileio::fixture(rel)?;
    let options = ReadOptions { format: None, tier: tier.map(str::to_string) };
    Some(read_transcript(&path, &options).unwrap_or_else(|e| panic!("{rel}: {e}")))
}

fn labels(t: &Transcript) -> Vec<&str> {
    t.words.iter().map(|w| w.label.as_str()).collect()
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn speech_fixtures_parse() {
    let Some(t) = read("speech/mfa_acoustic_corpus.short.TextGrid", None) else { return };
    assert_eq!((t.format, t.tiers.as_slice()), (Format::TextGrid, ["words".to_string()].as_slice()));
    assert_eq!(&labels(&t)[..4], ["this", "is", "the", "acoustic"]);
    assert_eq!((t.words[0].start_s, t.words[0].end_s), (1.05, 1.2));
    let lab = read("speech/mfa_acoustic_corpus.lab", None).unwrap();
    assert!(!lab.timed);
    // The .lab is the transcript MFA aligned; the aligner dropped an "uh" and heard one "word".
    assert_eq!(lab.words.len(), 59);
    assert_eq!(labels(&lab)[..38], labels(&t)[..38]);

    let t = read("speech/mfa_michael.TextGrid", None).unwrap();
    assert_eq!(labels(&t), ["montreal", "forced", "aligner"]);

    let t = read("speech/praatio_bobby_words.TextGrid", None).unwrap();
    assert_eq!((labels(&t), t.tiers[0].as_str()), (vec!["BOBBY", "RIPPED", "THE", "LEDGER"], "word"));
    assert_eq!(t.words[0].start_s, 0.06469123242311078);
    let t = read("speech/praatio_bobby_phones.TextGrid", Some("phone")).unwrap();
    assert!(t.words.len() > 10);

    let t = read("speech/praatio_mary_crlf.TextGrid", None).unwrap();
    assert_eq!(t.tiers, ["word"]);
    assert!(!t.words.is_empty() && t.words.iter().all(|w| !w.label.contains('\r')));

    let gentle = read("speech/dsg_tts_align.gentle.json", None).unwrap();
    let list = read("speech/dsg_tts_align_process.tsv", None).unwrap();
    assert_eq!((gentle.format, list.format), (Format::Json, Format::Tsv));
    assert_eq!(labels(&gentle)[..3], ["Nice", "to", "meet"]);
    assert_eq!(
        (list.words[0].start_s, list.words[0].end_s, list.words[0].label.as_str()),
        (0.13, 0.43, "Nice")
    );
    let plain = read("speech/dsg_tts.txt", None).unwrap();
    assert_eq!((plain.format, plain.words.len()), (Format::Plain, 22));
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn speaker_tiers_need_a_choice() {
    let Some(path) = fileio::fixture("speech/mfa_michaelandsickmichael.TextGrid") else { return };
    let err = read_transcript(&path, &ReadOptions::default()).unwrap_err();
    assert_eq!(err.setting(), Some("tier"), "the error names the setting that resolves it");
    let err = err.to_string();
    assert!(err.contains("\"michael\" (7 intervals)") && err.contains("\"sickmichael\""), "{err}");
    assert!(!err.contains("--"), "a library speaks no flags: {err}");
    let t = read("speech/mfa_michaelandsickmichael.TextGrid", Some("michael")).unwrap();
    // Utterance intervals are split into words sharing the interval by character length.
    assert_eq!(&labels(&t)[..3], ["this", "is", "the"]);
    assert_eq!(t.words[0].start_s, 1.059222833923831);
    assert_eq!(t.words.last().unwrap().label, "thanks");
    assert_eq!(t.words.last().unwrap().end_s, 25.251655700977985);
}

/// The `.words.tsv` files are the TextGrids' word tiers without silences: same words, same times.
#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn zeggs_textgrid_and_tsv_agree() {
    for take in ["001_Neutral_0", "002_Neutral_1", "003_Neutral_2", "004_Neutral_3", "005_Neutral_4"] {
        let Some(grid) = read(&format!("zeggs/{take}_x_1_0.TextGrid"), None) else { return };
        let tsv = read(&format!("zeggs/{take}_x_1_0.words.tsv"), None).unwrap();
        assert_eq!(grid.words.len(), tsv.words.len(), "{take}");
        for (a, b) in grid.words.iter().zip(&tsv.words) {
            assert_eq!(
                (a.label.as_str(), a.start_s, a.end_s),
                (b.label.as_str(), b.start_s, b.end_s),
                "{take}"
            );
        }
        assert_eq!((grid.reordered, tsv.reordered), (0, 0));
    }
}

/// The `.words.csv` comes from another aligner: where its span matches a TextGrid word's within
/// 30 ms at both ends, the words must be the same (its first column keeps the transcript's case).
#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn zeggs_csv_agrees_with_textgrid_where_timings_agree() {
    let Some(grid) = read("zeggs/001_Neutral_0_x_1_0.TextGrid", None) else { return };
    let csv = read("zeggs/001_Neutral_0_x_1_0.words.csv", None).unwrap();
    assert_eq!(csv.format, Format::Csv);
    assert_eq!((labels(&csv)[0], csv.words[0].start_s, csv.words[0].end_s), ("I", 5.94, 6.08));
    let mut matched = 0;
    for w in &csv.words {
        let twin = grid
            .words
            .iter()
            .find(|g| (g.start_s - w.start_s).abs() <= 0.03 && (g.end_s - w.end_s).abs() <= 0.03);
        if let Some(g) = twin {
            assert_eq!(g.label, w.label.to_lowercase(), "at {} s", w.start_s);
            matched += 1;
        }
    }
    assert!(matched * 2 > csv.words.len(), "only {matched} of {} CSV words line up", csv.words.len());
}
