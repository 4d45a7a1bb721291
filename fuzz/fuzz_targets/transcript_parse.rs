//! Fuzzes the transcript readers: every format, forced and sniffed, on any bytes.
#![no_main]

use libfuzzer_sys::fuzz_target;
use text::Format;

const FORMATS: [Format; 7] =
    [Format::TextGrid, Format::Csv, Format::Tsv, Format::Json, Format::Srt, Format::Vtt, Format::Plain];

fuzz_target!(|data: &[u8]| {
    let Ok(text) = text::decode(data) else { return };
    for format in FORMATS.into_iter().chain([Format::sniff(&text)]) {
        let Ok(t) = text::parse_transcript(&text, format, None) else { continue };
        for w in &t.words {
            assert!(w.start_s <= w.end_s, "{format:?}: {w:?}");
        }
    }
});
