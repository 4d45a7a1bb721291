//! `ohgesture transcribe`, and `generate --asr-model`, on the tiny Whisper of the asr crate's tests
//! (it says " good morning." for its clip; both words are in the synthetic corpus's lexicon).

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

fn tiny() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../asr/tests/data/tiny")
}

fn ohgesture(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture"))
        .args(args)
        .env_remove("OHGESTURE_ASR_MODEL")
        .output()
        .expect("the binary runs")
}

fn ok(out: Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null)
}

fn failure(out: Output) -> String {
    assert!(!out.status.success(), "expected a failure");
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn every_output_format_reads_back_as_a_transcript() {
    let dir = tempfile::tempdir().unwrap();
    let clip = tiny().join("clip.wav");
    for name in ["words.json", "words.TextGrid", "words.tsv"] {
        let out = dir.path().join(name);
        let summary =
            ok(ohgesture(&["transcribe", s(&clip), "--model", s(&tiny()), "-o", s(&out), "--json"]));
        assert_eq!(summary["words"], 2, "{summary}");
        assert_eq!(summary["language"], "en");
        assert!(summary["real_time_factor"].as_f64().unwrap() > 0.0);
        let t = text::read_transcript(&out, &text::ReadOptions::default()).unwrap();
        let words: Vec<(&str, f64, f64)> =
            t.words.iter().map(|w| (w.label.as_str(), w.start_s, w.end_s)).collect();
        assert_eq!(words, vec![("good", 0.0, 2.2), ("morning.", 2.2, 2.22)], "{name}");
    }
}

#[test]
fn bad_models_and_audio_are_named_errors() {
    let dir = tempfile::tempdir().unwrap();
    let clip = tiny().join("clip.wav");
    let out = dir.path().join("words.json");
    let copy = |name: &str, skip: &str| {
        let folder = dir.path().join(name);
        std::fs::create_dir(&folder).unwrap();
        for f in ["config.json", "generation_config.json", "tokenizer.json", "model.safetensors"] {
            if f != skip {
                std::fs::copy(tiny().join(f), folder.join(f)).unwrap();
            }
        }
        folder
    };
    let transcribe = |model: &Path| ohgesture(&["transcribe", s(&clip), "--model", s(model), "-o", s(&out)]);

    let err = failure(transcribe(&copy("no-tokenizer", "tokenizer.json")));
    assert!(err.contains("tokenizer.json"), "{err}");

    // A tokenizer of a larger vocabulary than the model's.
    let mismatched = copy("mismatched", "");
    let config = std::fs::read_to_string(tiny().join("config.json")).unwrap();
    let vocab: serde_json::Value = serde_json::from_str(&config).unwrap();
    let smaller = config.replace(&format!("\"vocab_size\": {}", vocab["vocab_size"]), "\"vocab_size\": 300");
    std::fs::write(mismatched.join("config.json"), smaller).unwrap();
    let err = failure(transcribe(&mismatched));
    assert!(err.contains("tokenizer.json") && err.contains("not this model's"), "{err}");

    let other = copy("other", "");
    std::fs::write(
        other.join("config.json"),
        config.replace("\"model_type\": \"whisper\"", "\"model_type\": \"wav2vec2\""),
    )
    .unwrap();
    let err = failure(transcribe(&other));
    assert!(err.contains("config.json") && err.contains("wav2vec2"), "{err}");

    let empty = dir.path().join("empty.wav");
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: 16000,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    hound::WavWriter::create(&empty, spec).unwrap().finalize().unwrap();
    let err = failure(ohgesture(&["transcribe", s(&empty), "--model", s(&tiny()), "-o", s(&out)]));
    assert!(err.contains("empty.wav") && err.contains("no audio samples"), "{err}");

    let err = failure(ohgesture(&[
        "transcribe",
        s(&clip),
        "--model",
        s(&tiny()),
        "-o",
        s(&dir.path().join("w.mp3")),
    ]));
    assert!(err.contains("w.mp3") && err.contains(".TextGrid"), "{err}");
    let err = failure(ohgesture(&[
        "transcribe",
        s(&clip),
        "--model",
        s(&tiny()),
        "--language",
        "fr",
        "-o",
        s(&out),
    ]));
    assert!(err.contains("language fr") && err.contains("en, zh") && err.contains("--language"), "{err}");
    assert!(!out.exists(), "no output after a failure");
}

/// A tiny text-conditioned run trained on the synthetic corpus (acoustic speech features, so that
/// `generate --audio` needs no WavLM): the corpus folder and the run folder. One take's transcript is
/// removed, so that `prepare --asr-model` makes it.
fn trained_run(dir: &Path) -> (PathBuf, PathBuf) {
    let corpus = dir.join("corpus");
    let data = dir.join("data");
    ok(ohgesture(&["corpus", "-o", s(&corpus), "--takes-per-emotion", "1", "--seconds", "5", "--json"]));
    let vectors = corpus.join("vectors.vec");
    let stem = "001_Neutral_0_x_1_0";
    std::fs::remove_file(corpus.join(format!("{stem}.TextGrid"))).unwrap();
    let prepare = || {
        let args = ["prepare", "--zeggs", s(&corpus), "-o", s(&data), "--vectors", s(&vectors), "--json"];
        ok(ohgesture(&[&args[..], &["--asr-model", s(&tiny())]].concat()))
    };
    let first = prepare();
    assert_eq!(
        (first["transcribed"].as_u64(), first["without_transcript"].as_u64()),
        (Some(1), Some(0)),
        "{first}"
    );
    let made = data.join("transcripts").join(format!("{stem}.json"));
    assert!(text::read_transcript(&made, &text::ReadOptions::default()).is_ok(), "{}", made.display());
    assert_eq!(prepare()["transcribed"], 0, "a transcript made before is reused");
    let config = dir.join("tiny.toml");
    std::fs::write(
        &config,
        "lr = 1e-3\nbatch = 4\nsteps = 2\ncheckpoint_every = 2\nvalid_every = 2\nvalid_windows = 2\n\
         [model.network]\nlatent = 16\nlayers = 1\nheads = 2\nff = 32\nlocal_heads = 2\nstyle_latent = 4\naudio_latent = 4\n",
    )
    .unwrap();
    let run = dir.join("run");
    ok(ohgesture(&["train", "--data", s(&data), "--config", s(&config), "-o", s(&run), "--json"]));
    (corpus, run)
}

#[test]
fn prepare_and_generate_transcribe_speech_without_a_transcript() {
    let dir = tempfile::tempdir().unwrap();
    let (corpus, run) = trained_run(dir.path());
    let vectors = corpus.join("vectors.vec");
    let clip = tiny().join("clip.wav");
    let generate = |name: &str, extra: &[&str]| {
        let out = dir.path().join(name);
        let mut args = vec![
            "generate",
            "--checkpoint",
            s(&run),
            "--audio",
            s(&clip),
            "--steps",
            "2",
            "-o",
            s(&out),
            "--json",
        ];
        args.extend_from_slice(extra);
        let summary = ok(ohgesture(&args));
        (summary, std::fs::read_to_string(&out).unwrap())
    };
    let (silent, silent_bvh) = generate("silent.bvh", &[]);
    assert_eq!(silent["text"]["source"], "silence", "{silent}");
    let (heard, heard_bvh) = generate("heard.bvh", &["--asr-model", s(&tiny()), "--vectors", s(&vectors)]);
    assert_eq!(heard["text"]["source"], "asr", "{heard}");
    assert_eq!(heard["text"]["words"], 2);
    assert_eq!(heard["text"]["text"], " good morning.");
    assert_ne!(silent_bvh, heard_bvh, "the transcribed words must reach the network");

    // The same words from a file give the same motion.
    let words = dir.path().join("words.TextGrid");
    ok(ohgesture(&["transcribe", s(&clip), "--model", s(&tiny()), "-o", s(&words)]));
    let (_, from_file) = generate("file.bvh", &["--transcript", s(&words), "--vectors", s(&vectors)]);
    assert_eq!(from_file, heard_bvh);

    let err = failure(ohgesture(&[
        "generate",
        "--checkpoint",
        s(&run),
        "--audio",
        s(&clip),
        "--asr-model",
        s(&tiny()),
        "-o",
        s(&dir.path().join("x.bvh")),
    ]));
    assert!(err.contains("--vectors"), "{err}");

    // The service transcribes audio sent without a transcript.
    let server =
        Server::start(&["--checkpoint", s(&run), "--vectors", s(&vectors), "--asr-model", s(&tiny())]);
    let (head, body) = server.request("GET /v1/health HTTP/1.0\r\n\r\n".as_bytes());
    assert!(head.starts_with("HTTP/1.0 200") || head.starts_with("HTTP/1.1 200"), "{head}");
    assert!(body.contains("\"asr\":\"tiny\""), "{body}");
    let (head, body) = server.request(&multipart(&std::fs::read(&clip).unwrap()));
    assert!(
        head.contains(" 200 ") && head.to_lowercase().contains("x-ohgesture-text: asr"),
        "{head}\n{body}"
    );
    assert!(body.starts_with("HIERARCHY"), "{body}");
}

/// A `POST /v1/generate` of `wav` with two steps, as a multipart form.
fn multipart(wav: &[u8]) -> Vec<u8> {
    let boundary = "ohgesture-test-boundary";
    let mut body = Vec::new();
    let field = |body: &mut Vec<u8>, name: &str, value: &[u8], file: bool| {
        let filename = if file { "; filename=\"speech.wav\"" } else { "" };
        write!(body, "--{boundary}\r\nContent-Disposition: form-data; name=\"{name}\"{filename}\r\n\r\n")
            .unwrap();
        body.extend_from_slice(value);
        body.extend_from_slice(b"\r\n");
    };
    field(&mut body, "audio", wav, true);
    field(&mut body, "steps", b"2", false);
    write!(body, "--{boundary}--\r\n").unwrap();
    let mut request = format!(
        "POST /v1/generate HTTP/1.0\r\nContent-Type: multipart/form-data; boundary={boundary}\r\nContent-Length: {}\r\n\r\n",
        body.len()
    )
    .into_bytes();
    request.extend(body);
    request
}

/// `ohgesture serve` on a free port, killed when the test ends.
struct Server {
    child: Child,
    host: String,
}

impl Server {
    fn start(args: &[&str]) -> Self {
        let mut child = Command::new(env!("CARGO_BIN_EXE_ohgesture"))
            .arg("serve")
            .args(args)
            .args(["--addr", "127.0.0.1:0", "--json"])
            .env_remove("OHGESTURE_ASR_MODEL")
            .stdout(Stdio::piped())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap()).read_line(&mut line).unwrap();
        let url: serde_json::Value = serde_json::from_str(&line).unwrap_or_else(|_| panic!("{line}"));
        let host =
            url["url"].as_str().unwrap().trim_start_matches("http://").trim_end_matches('/').to_string();
        Self { child, host }
    }

    /// The answer's head and body to a raw HTTP/1.0 request.
    fn request(&self, request: &[u8]) -> (String, String) {
        let mut stream = TcpStream::connect(&self.host).unwrap();
        stream.write_all(request).unwrap();
        let mut answer = String::new();
        stream.read_to_string(&mut answer).unwrap();
        let (head, body) = answer.split_once("\r\n\r\n").unwrap_or((&answer, ""));
        (head.to_string(), body.to_string())
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}
