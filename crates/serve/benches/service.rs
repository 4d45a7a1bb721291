//! The service under load on 2 cores: requests per second and latency percentiles at batch 1 (one
//! request at a time, a 4 s clip, DDIM 10 steps) and the time to first frames over the stream, on the
//! published DSG network size (latent 256, 8 layers; seeded random weights) with the acoustic encoder.
//! Needs OHGESTURE_FIXTURES (the ZeroEGGS statistics); prints a skip message otherwise.
//!
//! `cargo bench -p serve --bench service`; OHGESTURE_BENCH_REQUESTS sets the number of requests (20).
#[path = "../tests/common/mod.rs"]
mod common;

use futures_util::{SinkExt, StreamExt};
use serve::Limits;
use std::net::SocketAddr;
use std::time::{Duration, Instant};
use tokio_tungstenite::tungstenite::Message;

fn main() {
    let dir = tempfile::tempdir().unwrap();
    let Some(ckpt) = common::published_size_checkpoint(dir.path()) else {
        println!("skipped: the benchmark needs OHGESTURE_FIXTURES for the ZeroEGGS statistics");
        return;
    };
    let requests = std::env::var("OHGESTURE_BENCH_REQUESTS").ok().and_then(|n| n.parse().ok()).unwrap_or(20);
    let runtime = tokio::runtime::Runtime::new().unwrap();
    runtime.block_on(async {
        let addr = common::start_service(&ckpt, 4, Limits::default()).await;
        http(addr, requests).await;
        for _ in 0..3 {
            stream(addr).await;
        }
    });
}

/// Sequential requests: throughput and latency percentiles.
async fn http(addr: SocketAddr, requests: usize) {
    let client = reqwest::Client::new();
    let wav = common::wav(&common::speech_samples(4.0));
    let post = || {
        let audio = reqwest::multipart::Part::bytes(wav.clone()).file_name("speech.wav");
        let form =
            reqwest::multipart::Form::new().part("audio", audio).text("steps", "10").text("emotion", "happy");
        client.post(format!("http://{addr}/v1/generate")).multipart(form).send()
    };
    assert!(post().await.unwrap().status().is_success(), "warm-up");
    let started = Instant::now();
    let mut latencies: Vec<Duration> = Vec::with_capacity(requests);
    for _ in 0..requests {
        let t0 = Instant::now();
        let answer = post().await.unwrap();
        assert!(answer.status().is_success());
        answer.bytes().await.unwrap();
        latencies.push(t0.elapsed());
    }
    let total = started.elapsed().as_secs_f64();
    latencies.sort();
    let pct = |p: f64| {
        latencies[((p * requests as f64).ceil() as usize).clamp(1, requests) - 1].as_secs_f64() * 1e3
    };
    println!(
        "http: {requests} requests (4 s clip, DDIM 10 steps, batch 1): {:.2} requests/s, \
         p50 {:.0} ms, p95 {:.0} ms, max {:.0} ms",
        requests as f64 / total,
        pct(0.50),
        pct(0.95),
        pct(1.0)
    );
}

/// 8 s of speech sent as fast as the socket takes it in 100 ms chunks: the time from the chunk that
/// completes the first window's speech (4 s) to its frames, and from the first chunk.
async fn stream(addr: SocketAddr) {
    let (mut socket, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/v1/stream")).await.unwrap();
    let opening =
        serde_json::json!({ "format": "f32le", "sample_rate": 16000, "steps": 10, "emotion": "happy" });
    socket.send(Message::text(opening.to_string())).await.unwrap();
    socket.next().await.unwrap().unwrap(); // ready
    let speech = common::speech_samples(8.0);
    let (first_sent, mut window_complete) = (Instant::now(), None);
    for (i, chunk) in speech.chunks(1600).enumerate() {
        let bytes: Vec<u8> = chunk.iter().flat_map(|s| s.to_le_bytes()).collect();
        socket.send(Message::binary(bytes)).await.unwrap();
        if (i + 1) * 1600 == 4 * 16000 {
            window_complete = Some(Instant::now());
        }
    }
    socket.send(Message::text(r#"{"end": true}"#)).await.unwrap();
    while let Some(Ok(message)) = socket.next().await {
        if let Message::Text(text) = message {
            let event: serde_json::Value = serde_json::from_str(&text).unwrap();
            if event["type"] == "frames" {
                let window = window_complete.unwrap();
                println!(
                    "stream: first {} frames {:.0} ms after the first window's 4 s of speech arrived \
                     ({:.0} ms after the first chunk, speech sent at {:.0}× real time)",
                    event["frames"].as_array().unwrap().len(),
                    window.elapsed().as_secs_f64() * 1e3,
                    first_sent.elapsed().as_secs_f64() * 1e3,
                    4.0 / (window - first_sent).as_secs_f64().max(1e-9),
                );
                break;
            }
        }
    }
}
