//! `WS /v1/stream`: windows arrive in order, match the offline generation, and a client that goes away
//! mid-stream costs the server nothing lasting.
mod common;

use futures_util::{SinkExt, StreamExt};
use serde_json::{json, Value};
use serve::Limits;
use std::net::SocketAddr;
use tokio_tungstenite::tungstenite::Message;

type Socket = tokio_tungstenite::WebSocketStream<tokio_tungstenite::MaybeTlsStream<tokio::net::TcpStream>>;

async fn connect(addr: SocketAddr, settings: Value) -> Socket {
    let (mut socket, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/v1/stream")).await.unwrap();
    socket.send(Message::text(settings.to_string())).await.unwrap();
    socket
}

/// Sends `samples` as i16le chunks of `chunk_s` seconds.
async fn send_speech(socket: &mut Socket, samples: &[f32], chunk_s: f64) {
    for chunk in samples.chunks((chunk_s * 16000.0) as usize) {
        let bytes: Vec<u8> = chunk.iter().flat_map(|&s| ((s * 32767.0) as i16).to_le_bytes()).collect();
        socket.send(Message::binary(bytes)).await.unwrap();
    }
}

async fn next_json(socket: &mut Socket) -> Value {
    loop {
        match socket.next().await.expect("the server closed early").unwrap() {
            Message::Text(text) => return serde_json::from_str(&text).unwrap(),
            Message::Close(_) => panic!("closed"),
            _ => {}
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn windows_arrive_in_order_and_equal_the_offline_motion() {
    let dir = tempfile::tempdir().unwrap();
    let Some(ckpt) = common::checkpoint(dir.path()) else { return };
    let addr = common::start_service(&ckpt, 2, Limits::default()).await;
    let speech = common::speech_samples(9.0);
    let mut socket = connect(
        addr,
        json!({ "format": "i16le", "sample_rate": 16000, "emotion": "sad", "steps": 4, "seed": 5 }),
    )
    .await;
    let ready = next_json(&mut socket).await;
    assert_eq!((ready["type"].as_str(), ready["fps"].as_f64()), (Some("ready"), Some(20.0)));
    send_speech(&mut socket, &speech, 0.25).await;
    socket.send(Message::text(r#"{"end": true}"#)).await.unwrap();
    let mut frames: Vec<Value> = vec![];
    let mut windows = 0;
    loop {
        let event = next_json(&mut socket).await;
        match event["type"].as_str().unwrap() {
            "frames" => {
                assert_eq!(event["window"], windows, "windows in order");
                assert_eq!(event["first_frame"], frames.len(), "no gap, no overlap");
                assert_eq!(
                    event.get("joints").is_some(),
                    windows == 0,
                    "the skeleton comes with the first window"
                );
                frames.extend(event["frames"].as_array().unwrap().iter().cloned());
                windows += 1;
            }
            "end" => {
                assert_eq!(event["frames"], frames.len());
                break;
            }
            other => panic!("{other}: {event}"),
        }
    }
    assert_eq!(frames.len(), 180, "9 s at 20 fps");
    assert!(windows >= 3, "one message per finished window: {windows}");
    // The same speech through the whole-file route, at 20 fps without smoothing: the same motion.
    let wav = reqwest::multipart::Part::bytes(common::wav(&speech)).file_name("s.wav");
    let form = reqwest::multipart::Form::new().part("audio", wav);
    let form = [
        ("emotion", "sad"),
        ("steps", "4"),
        ("seed", "5"),
        ("format", "json"),
        ("fps", "20"),
        ("smooth", "false"),
    ]
    .into_iter()
    .fold(form, |f, (k, v)| f.text(k, v));
    let offline: Value = reqwest::Client::new()
        .post(format!("http://{addr}/v1/generate"))
        .multipart(form)
        .send()
        .await
        .unwrap()
        .json()
        .await
        .unwrap();
    let offline = offline["motion"].as_array().unwrap();
    assert_eq!(offline.len(), frames.len());
    let worst = frames
        .iter()
        .zip(offline)
        .flat_map(|(a, b)| a.as_array().unwrap().iter().zip(b.as_array().unwrap()))
        .map(|(a, b)| (a.as_f64().unwrap() - b.as_f64().unwrap()).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-6, "streamed and offline motion differ by {worst}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn a_client_that_leaves_mid_stream_frees_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let Some(ckpt) = common::checkpoint(dir.path()) else { return };
    let addr = common::start_service(&ckpt, 1, Limits::default()).await;
    let mut socket = connect(addr, json!({ "format": "f32le", "sample_rate": 16000, "steps": 4 })).await;
    assert_eq!(next_json(&mut socket).await["type"], "ready");
    let speech: Vec<u8> = common::speech_samples(5.0).iter().flat_map(|s| s.to_le_bytes()).collect();
    socket.send(Message::binary(speech)).await.unwrap();
    drop(socket);
    // The only place in the queue comes back, and the server goes on generating.
    let client = reqwest::Client::new();
    let mut depth = 1;
    for _ in 0..100 {
        let health: Value =
            client.get(format!("http://{addr}/v1/health")).send().await.unwrap().json().await.unwrap();
        depth = health["queue"]["depth"].as_u64().unwrap();
        if depth == 0 {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    assert_eq!(depth, 0, "the stream's place is freed");
    let mut socket = connect(addr, json!({ "format": "f32le", "sample_rate": 16000, "steps": 2 })).await;
    assert_eq!(next_json(&mut socket).await["type"], "ready");
    let speech: Vec<u8> = common::speech_samples(1.0).iter().flat_map(|s| s.to_le_bytes()).collect();
    socket.send(Message::binary(speech)).await.unwrap();
    socket.send(Message::text(r#"{"end": true}"#)).await.unwrap();
    let frames = next_json(&mut socket).await;
    assert_eq!(frames["frames"].as_array().unwrap().len(), 20, "1 s at 20 fps");
    assert_eq!(next_json(&mut socket).await["type"], "end");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn bad_openings_are_errors() {
    let dir = tempfile::tempdir().unwrap();
    let Some(ckpt) = common::checkpoint(dir.path()) else { return };
    let addr = common::start_service(&ckpt, 2, Limits::default()).await;
    for (opening, needle) in [
        (json!({ "format": "f32le", "sample_rate": 44100 }), "44100"),
        (json!({ "format": "mp3", "sample_rate": 16000 }), "opening message"),
        (json!({ "format": "f32le", "sample_rate": 16000, "emotion": "joyful" }), "joyful"),
    ] {
        let mut socket = connect(addr, opening).await;
        let event = next_json(&mut socket).await;
        assert_eq!(event["type"], "error");
        assert!(event["error"].as_str().unwrap().contains(needle), "{event}");
    }
    let mut socket = connect(addr, json!({ "format": "f32le", "sample_rate": 16000 })).await;
    assert_eq!(next_json(&mut socket).await["type"], "ready");
    socket.send(Message::binary(vec![0u8; 7])).await.unwrap();
    let event = next_json(&mut socket).await;
    assert!(event["error"].as_str().unwrap().contains("7 bytes"), "{event}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn one_long_chunk_still_comes_back_window_by_window() {
    let dir = tempfile::tempdir().unwrap();
    let Some(ckpt) = common::checkpoint(dir.path()) else { return };
    let addr = common::start_service(&ckpt, 2, Limits::default()).await;
    let mut socket = connect(addr, json!({ "format": "f32le", "sample_rate": 16000, "steps": 2 })).await;
    assert_eq!(next_json(&mut socket).await["type"], "ready");
    let speech: Vec<u8> = common::speech_samples(9.0).iter().flat_map(|s| s.to_le_bytes()).collect();
    socket.send(Message::binary(speech)).await.unwrap();
    socket.send(Message::text(r#"{"end": true}"#)).await.unwrap();
    let mut sizes = vec![];
    loop {
        let event = next_json(&mut socket).await;
        if event["type"] != "frames" {
            assert_eq!(event["type"], "end", "{event}");
            break;
        }
        sizes.push(event["frames"].as_array().unwrap().len());
    }
    // 180 frames: the first window's 72 (its seed leads in), 80 for the next, the rest with the tail.
    assert_eq!(sizes, [72, 80, 28]);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn silent_clients_and_overlong_streams_end_with_an_error_frame() {
    let dir = tempfile::tempdir().unwrap();
    let Some(ckpt) = common::checkpoint(dir.path()) else { return };
    let idle = std::time::Duration::from_millis(600);
    let limits =
        Limits { stream_idle: idle, stream_timeout: std::time::Duration::from_secs(3), ..Limits::default() };
    let addr = common::start_service(&ckpt, 2, limits).await;
    // No opening message at all.
    let (mut silent, _) = tokio_tungstenite::connect_async(format!("ws://{addr}/v1/stream")).await.unwrap();
    let event =
        tokio::time::timeout(std::time::Duration::from_secs(5), next_json(&mut silent)).await.unwrap();
    assert!(event["error"].as_str().unwrap().contains("no opening message"), "{event}");
    // Some speech, then silence.
    let mut socket = connect(addr, json!({ "format": "f32le", "sample_rate": 16000, "steps": 2 })).await;
    assert_eq!(next_json(&mut socket).await["type"], "ready");
    let started = std::time::Instant::now();
    socket.send(Message::binary(vec![0u8; 4000])).await.unwrap();
    let event =
        tokio::time::timeout(std::time::Duration::from_secs(5), next_json(&mut socket)).await.unwrap();
    assert!(event["error"].as_str().unwrap().contains("no message from the client in 0.6 s"), "{event}");
    assert!(started.elapsed() >= idle, "not before the idle limit");
    // A client that keeps sending, a little at a time, runs into the stream's wall-clock limit.
    let mut socket = connect(addr, json!({ "format": "f32le", "sample_rate": 16000, "steps": 2 })).await;
    assert_eq!(next_json(&mut socket).await["type"], "ready");
    let started = std::time::Instant::now();
    let error = loop {
        let _ = socket.send(Message::binary(vec![0u8; 400])).await;
        let next = tokio::time::timeout(std::time::Duration::from_millis(200), next_json(&mut socket)).await;
        if let Ok(event) = next {
            break event;
        }
        assert!(started.elapsed().as_secs() < 10, "no error past the stream's limit");
    };
    assert!(error["error"].as_str().unwrap().contains("time limit of 3.0 s"), "{error}");
    let mut depth = 1;
    for _ in 0..50 {
        let health: Value =
            reqwest::get(format!("http://{addr}/v1/health")).await.unwrap().json().await.unwrap();
        depth = health["queue"]["depth"].as_u64().unwrap();
        if depth == 0 {
            break;
        }
        tokio::time::sleep(std::time::Duration::from_millis(50)).await;
    }
    assert_eq!(depth, 0, "the streams' places are freed");
}
