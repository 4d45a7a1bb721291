//! A bounded soak of the service on loopback: many concurrent clients, good and hostile (generations,
//! streams, bad JSON, broken multipart, bad WAV bytes, bodies over the limit, uploads that stall,
//! uploads that trickle, request heads that stall, streams that go silent, streams that leave), each
//! with a time limit of its own. Asserts that every request is answered (a success, or a 4xx/503 with
//! a JSON error; a stalled head, the connection closed: never a hang), that resident memory after warm-up stays within [`RSS_GROWTH_MIB`], and that a fast request
//! goes through while slow clients stall. Prints requests, answers by status, p50/p99 latency and RSS.
//!
//! The default is small (CI); `OHGESTURE_SOAK_REQUESTS=N` runs N requests, `OHGESTURE_SOAK_SECONDS=S`
//! keeps going for S seconds.
mod common;

use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use serve::Limits;
use std::collections::BTreeMap;
use std::net::SocketAddr;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio_tungstenite::tungstenite::{self, Message};

/// Requests in the default (CI) soak, warm-up included.
const DEFAULT_REQUESTS: usize = 66;
/// Clients in flight at once.
const CONCURRENCY: usize = 8;
/// No answer within this is a hang.
const ANSWER_WITHIN: Duration = Duration::from_secs(30);
/// Resident memory may grow by this much after warm-up (the allocator keeps freed pages; a leak of a
/// request's audio or motion would pass it within a few hundred requests).
const RSS_GROWTH_MIB: f64 = 96.0;
/// The fast request must be answered within this while slow clients stall.
const FAST_WITHIN: Duration = Duration::from_secs(10);
const CAPACITY: usize = 4;

fn limits() -> Limits {
    Limits {
        max_body_bytes: 512 << 10,
        max_seconds: 10.0,
        timeout: Duration::from_secs(20),
        body_timeout: Duration::from_secs(2),
        stream_idle: Duration::from_secs(2),
        stream_timeout: Duration::from_secs(20),
        head_timeout: Duration::from_secs(2),
        ..Limits::default()
    }
}

/// The kinds of client, in the order they are dealt out.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
enum Kind {
    Generate,
    Stream,
    BadJson,
    BrokenMultipart,
    BadWav,
    Oversized,
    StalledUpload,
    TrickledUpload,
    LeavingStream,
    SilentStream,
    StalledHead,
    Health,
}

const KINDS: [Kind; 12] = [
    Kind::Generate,
    Kind::Stream,
    Kind::BadJson,
    Kind::BrokenMultipart,
    Kind::BadWav,
    Kind::Oversized,
    Kind::StalledUpload,
    Kind::TrickledUpload,
    Kind::LeavingStream,
    Kind::SilentStream,
    Kind::StalledHead,
    Kind::Health,
];

impl Kind {
    /// Clients that take their time on purpose (stalls, trickles, silence).
    fn is_slow(self) -> bool {
        matches!(self, Kind::StalledUpload | Kind::TrickledUpload | Kind::SilentStream | Kind::StalledHead)
    }

    /// The answers this kind of client may get.
    fn allowed(self) -> &'static [&'static str] {
        match self {
            Kind::Generate | Kind::TrickledUpload => &["200", "503"],
            Kind::Stream => &["stream end", "503"],
            Kind::BadJson => &["400", "415"],
            Kind::BrokenMultipart => &["400"],
            // The file is read on the queue's workers, so a full queue refuses it first.
            Kind::BadWav => &["400", "503"],
            Kind::Oversized => &["413"],
            Kind::StalledUpload => &["408", "503"],
            Kind::LeavingStream => &["stream left", "503"],
            Kind::SilentStream => &["stream idle error", "503"],
            Kind::StalledHead => &["closed"],
            Kind::Health => &["200"],
        }
    }
}

struct Client {
    addr: SocketAddr,
    http: reqwest::Client,
    wav: Vec<u8>,
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn the_service_answers_every_client_in_bounded_memory() {
    let dir = tempfile::tempdir().unwrap();
    let Some(ckpt) = common::checkpoint(dir.path()) else { return };
    let addr = common::start_service(&ckpt, CAPACITY, limits()).await;
    // A pooled connection must go idle for less than the server's head timeout, or the server may close
    // it while a request is on its way (seen once in a 3-minute soak as a failed health check).
    let idle = limits().head_timeout / 2;
    let http = reqwest::Client::builder().timeout(ANSWER_WITHIN).pool_idle_timeout(idle).build().unwrap();
    let client = Arc::new(Client { addr, http, wav: common::wav(&common::speech_samples(1.5)) });
    let (requests, seconds) = soak_size();
    let rss_start = rss_mib();
    let warm_up = run_batch(&client, 0..KINDS.len() * 2).await;
    let rss_warm = rss_mib();
    let started = Instant::now();
    let mut results = warm_up;
    let mut next = KINDS.len() * 2;
    while next < requests || started.elapsed().as_secs_f64() < seconds {
        let batch = next..next + CONCURRENCY * 4;
        next = batch.end;
        results.extend(run_batch(&client, batch).await);
    }
    let fast = fast_request_while_slow_clients_stall(&client).await;
    let rss_end = rss_mib();
    summary(&results, rss_start, rss_warm, rss_end, fast, started.elapsed());
    for (kind, answer, _) in &results {
        assert!(kind.allowed().contains(&answer.as_str()), "{kind:?} got '{answer}'");
    }
    if let (Some(warm), Some(end)) = (rss_warm, rss_end) {
        assert!(end - warm < RSS_GROWTH_MIB, "RSS grew from {warm:.1} to {end:.1} MiB after warm-up");
    }
    assert!(fast < FAST_WITHIN, "a fast request took {fast:?} while slow clients stalled");
}

/// (requests, seconds) from the environment, the default otherwise.
fn soak_size() -> (usize, f64) {
    let var = |name: &str| std::env::var(name).ok().and_then(|v| v.parse::<f64>().ok());
    let requests = var("OHGESTURE_SOAK_REQUESTS").map_or(DEFAULT_REQUESTS, |n| n as usize);
    (requests, var("OHGESTURE_SOAK_SECONDS").unwrap_or(0.0))
}

/// Runs clients `range` (the kind by index), at most [`CONCURRENCY`] at once; each answer is
/// (kind, answer, latency).
async fn run_batch(client: &Arc<Client>, range: std::ops::Range<usize>) -> Vec<(Kind, String, Duration)> {
    let gate = Arc::new(tokio::sync::Semaphore::new(CONCURRENCY));
    let tasks: Vec<_> = range
        .map(|i| {
            let (client, gate) = (client.clone(), gate.clone());
            tokio::spawn(async move {
                let _turn = gate.acquire().await.unwrap();
                let kind = KINDS[i % KINDS.len()];
                let started = Instant::now();
                let answer = tokio::time::timeout(ANSWER_WITHIN, one(&client, kind, i as u64)).await;
                let answer =
                    answer.unwrap_or_else(|_| panic!("{kind:?} #{i}: no answer in {ANSWER_WITHIN:?}"));
                (kind, answer, started.elapsed())
            })
        })
        .collect();
    let mut out = vec![];
    for task in tasks {
        out.push(task.await.expect("a client panicked"));
    }
    out
}

/// One client of `kind`; its answer as a label ("200", "stream end", ...).
async fn one(client: &Client, kind: Kind, seed: u64) -> String {
    let addr = client.addr;
    match kind {
        Kind::Generate => generate(client, seed).await,
        Kind::Stream => stream(addr, Ending::End).await,
        Kind::LeavingStream => stream(addr, Ending::Leave).await,
        Kind::SilentStream => stream(addr, Ending::Silence).await,
        Kind::BadJson => {
            let head = post_head(addr, "application/json", 9, "");
            raw(addr, &head, b"{not json", Pace::AtOnce).await
        }
        Kind::BrokenMultipart => {
            let body = b"--xyz\r\nthis is not a part";
            let head = post_head(addr, "multipart/form-data; boundary=xyz", body.len(), "");
            raw(addr, &head, body, Pace::AtOnce).await
        }
        Kind::BadWav => {
            let body = multipart(b"RIFF\x10\x00\x00\x00WAVEfmt garbage that is not a wave", &[]);
            raw(addr, &post_head(addr, FORM_TYPE, body.len(), ""), &body, Pace::AtOnce).await
        }
        Kind::Oversized => {
            let head = post_head(addr, FORM_TYPE, 2 << 20, "Expect: 100-continue\r\n");
            raw(addr, &head, b"", Pace::AtOnce).await
        }
        Kind::StalledUpload => {
            let body = multipart(&client.wav, &[("steps", "2")]);
            let head = post_head(addr, FORM_TYPE, body.len(), "");
            raw(addr, &head, &body, Pace::StallAfter(body.len() / 3)).await
        }
        Kind::TrickledUpload => {
            let body = multipart(&client.wav, &[("steps", "2")]);
            let head = post_head(addr, FORM_TYPE, body.len(), "");
            raw(addr, &head, &body, Pace::Trickle(8, Duration::from_millis(60))).await
        }
        Kind::StalledHead => stalled_head(addr).await,
        Kind::Health => {
            let url = format!("http://{addr}/v1/health");
            client.http.get(url).send().await.expect("health").status().as_u16().to_string()
        }
    }
}

async fn generate(client: &Client, seed: u64) -> String {
    let audio = reqwest::multipart::Part::bytes(client.wav.clone()).file_name("speech.wav");
    let form = reqwest::multipart::Form::new()
        .part("audio", audio)
        .text("steps", "2")
        .text("seed", seed.to_string())
        .text("format", "json");
    let url = format!("http://{}/v1/generate", client.addr);
    let answer = client.http.post(url).multipart(form).send().await.expect("an answer");
    let status = answer.status().as_u16();
    let body: Value = answer.json().await.expect("a JSON answer");
    if status == 200 {
        assert_eq!(body["frames"], 90, "1.5 s at 60 fps");
    } else {
        assert!(body["error"].is_string(), "{status}: {body}");
    }
    status.to_string()
}

const FORM_TYPE: &str = "multipart/form-data; boundary=soakboundary";

/// A multipart body with the audio file and text fields.
fn multipart(audio: &[u8], fields: &[(&str, &str)]) -> Vec<u8> {
    let mut body =
        b"--soakboundary\r\nContent-Disposition: form-data; name=\"audio\"; filename=\"s.wav\"\r\n\
        Content-Type: audio/wav\r\n\r\n"
            .to_vec();
    body.extend_from_slice(audio);
    for (name, value) in fields {
        let part =
            format!("\r\n--soakboundary\r\nContent-Disposition: form-data; name=\"{name}\"\r\n\r\n{value}");
        body.extend_from_slice(part.as_bytes());
    }
    body.extend_from_slice(b"\r\n--soakboundary--\r\n");
    body
}

fn post_head(addr: SocketAddr, content_type: &str, length: usize, extra: &str) -> String {
    format!(
        "POST /v1/generate HTTP/1.1\r\nHost: {addr}\r\nContent-Type: {content_type}\r\n\
         Content-Length: {length}\r\n{extra}Connection: close\r\n\r\n"
    )
}

/// How a raw client sends its body.
enum Pace {
    AtOnce,
    /// Sends this many bytes, then nothing (the connection stays open).
    StallAfter(usize),
    /// In this many pieces, this long apart.
    Trickle(usize, Duration),
}

/// One request over a plain socket; the status of the answer, which must carry a JSON error unless
/// it is 200.
async fn raw(addr: SocketAddr, head: &str, body: &[u8], pace: Pace) -> String {
    let mut socket = tokio::net::TcpStream::connect(addr).await.unwrap();
    socket.write_all(head.as_bytes()).await.unwrap();
    // The server may answer (and close) before the body is all sent: write errors are expected then.
    let _ = match pace {
        Pace::AtOnce => socket.write_all(body).await,
        Pace::StallAfter(n) => socket.write_all(&body[..n]).await,
        Pace::Trickle(pieces, gap) => trickle(&mut socket, body, pieces, gap).await,
    };
    let mut answer = vec![];
    let _ = socket.read_to_end(&mut answer).await;
    let answer = String::from_utf8_lossy(&answer);
    let status: u16 = answer.split(' ').nth(1).and_then(|s| s.parse().ok()).expect("an HTTP answer");
    if status != 200 {
        let body = answer.split_once("\r\n\r\n").map_or("", |(_, b)| b);
        let error: Value =
            serde_json::from_str(body).unwrap_or_else(|_| panic!("{status}: not JSON: {body}"));
        assert!(error["error"].is_string(), "{status}: {error}");
    }
    status.to_string()
}

/// Sends half a request head and nothing more: "closed" when the server closes the connection without
/// an answer (its head timeout), else what it answered.
async fn stalled_head(addr: SocketAddr) -> String {
    let mut socket = tokio::net::TcpStream::connect(addr).await.unwrap();
    socket.write_all(b"GET /v1/health HTTP/1.1\r\nHost: soak\r\nX-Half-A-Hea").await.unwrap();
    let mut answer = vec![];
    let _ = socket.read_to_end(&mut answer).await;
    match answer.is_empty() {
        true => "closed".into(),
        false => String::from_utf8_lossy(&answer).into_owned(),
    }
}

async fn trickle(
    socket: &mut tokio::net::TcpStream,
    body: &[u8],
    pieces: usize,
    gap: Duration,
) -> std::io::Result<()> {
    for piece in body.chunks(body.len().div_ceil(pieces)) {
        socket.write_all(piece).await?;
        tokio::time::sleep(gap).await;
    }
    Ok(())
}

/// How a stream client ends.
#[derive(Clone, Copy)]
enum Ending {
    /// Sends 2 s of speech and the end, reads every window.
    End,
    /// Sends 1 s and goes away.
    Leave,
    /// Sends 0.2 s and then nothing: the server's idle limit ends it.
    Silence,
}

async fn stream(addr: SocketAddr, ending: Ending) -> String {
    let (mut socket, _) = match tokio_tungstenite::connect_async(format!("ws://{addr}/v1/stream")).await {
        Ok(connected) => connected,
        Err(tungstenite::Error::Http(answer)) => return answer.status().as_u16().to_string(),
        Err(e) => panic!("stream connect: {e}"),
    };
    let opening = json!({ "format": "f32le", "sample_rate": 16000, "steps": 2 });
    socket.send(Message::text(opening.to_string())).await.unwrap();
    assert_eq!(next_event(&mut socket).await["type"], "ready");
    let seconds = match ending {
        Ending::End => 2.0,
        Ending::Leave => 1.0,
        Ending::Silence => 0.2,
    };
    for chunk in common::speech_samples(seconds).chunks(4000) {
        let bytes: Vec<u8> = chunk.iter().flat_map(|s| s.to_le_bytes()).collect();
        socket.send(Message::binary(bytes)).await.unwrap();
    }
    match ending {
        Ending::Leave => return "stream left".into(),
        Ending::End => socket.send(Message::text(r#"{"end": true}"#)).await.unwrap(),
        Ending::Silence => {}
    }
    loop {
        let event = next_event(&mut socket).await;
        match (event["type"].as_str(), ending) {
            (Some("frames"), _) => {}
            (Some("end"), Ending::End) => return "stream end".into(),
            (Some("error"), Ending::Silence) if event["error"].as_str().unwrap().contains("no message") => {
                return "stream idle error".into()
            }
            _ => return format!("stream {event}"),
        }
    }
}

type Socket = tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn next_event(socket: &mut Socket) -> Value {
    loop {
        match socket.next().await.expect("the server closed without an event").expect("a frame") {
            Message::Text(text) => return serde_json::from_str(&text).unwrap(),
            Message::Close(_) => panic!("closed without an event"),
            _ => {}
        }
    }
}

/// Stalls more uploads than the queue has places and a silent stream, then times a generation.
async fn fast_request_while_slow_clients_stall(client: &Arc<Client>) -> Duration {
    let stalled: Vec<_> = (0..CAPACITY + 1)
        .map(|i| {
            let client = client.clone();
            tokio::spawn(async move { one(&client, Kind::StalledUpload, i as u64).await })
        })
        .chain(std::iter::once(tokio::spawn(stream(client.addr, Ending::Silence))))
        .collect();
    tokio::time::sleep(Duration::from_millis(300)).await;
    let started = Instant::now();
    let answer = tokio::time::timeout(FAST_WITHIN, generate(client, 1)).await;
    let took = started.elapsed();
    assert_eq!(answer.as_deref(), Ok("200"), "the fast request while slow clients stall");
    for task in stalled {
        let answer = task.await.unwrap();
        assert!(["408", "stream idle error"].contains(&answer.as_str()), "a stalled client got {answer}");
    }
    took
}

/// Sorted latencies in milliseconds.
fn latencies<'a>(results: impl Iterator<Item = &'a (Kind, String, Duration)>) -> Vec<f64> {
    let mut ms: Vec<f64> = results.map(|r| r.2.as_secs_f64() * 1000.0).collect();
    ms.sort_by(f64::total_cmp);
    ms
}

/// Resident memory of this process (the server runs in it), in MiB; `None` off Linux.
fn rss_mib() -> Option<f64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kib: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib / 1024.0)
}

fn summary(
    results: &[(Kind, String, Duration)],
    rss_start: Option<f64>,
    rss_warm: Option<f64>,
    rss_end: Option<f64>,
    fast: Duration,
    soak: Duration,
) {
    let mut by_answer: BTreeMap<&str, usize> = BTreeMap::new();
    let mut by_kind: BTreeMap<String, BTreeMap<&str, usize>> = BTreeMap::new();
    for (kind, answer, _) in results {
        *by_answer.entry(answer).or_default() += 1;
        *by_kind.entry(format!("{kind:?}")).or_default().entry(answer).or_default() += 1;
    }
    let all = latencies(results.iter());
    let quick = latencies(results.iter().filter(|r| !r.0.is_slow()));
    let mib = |m: Option<f64>| m.map_or("n/a".to_string(), |m| format!("{m:.1} MiB"));
    println!(
        "soak: {} requests in {:.1} s (after warm-up), {CONCURRENCY} at once",
        results.len(),
        soak.as_secs_f64()
    );
    println!("soak: answers {by_answer:?}");
    println!("soak: by kind {by_kind:?}");
    for (name, ms) in [("all", &all), ("without the deliberately slow clients", &quick)] {
        let q = |q: f64| ms[((ms.len() - 1) as f64 * q).round() as usize];
        println!("soak: latency ({name}) p50 {:.0} ms, p99 {:.0} ms, max {:.0} ms", q(0.5), q(0.99), q(1.0));
    }
    println!("soak: RSS start {}, after warm-up {}, end {}", mib(rss_start), mib(rss_warm), mib(rss_end));
    println!(
        "soak: a fast generation took {:.0} ms while {} slow clients stalled",
        fast.as_secs_f64() * 1000.0,
        CAPACITY + 2
    );
}
