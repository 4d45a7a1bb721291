//! `WS /v1/stream`: speech in, motion out, window by window.
//!
//! The client opens with a JSON text message: `{ "format": "f32le" | "i16le", "sample_rate": 16000,
//! "emotion": .., "steps": .., "sampler": .., "guidance": .., "seed": .. }`, then sends the speech as
//! binary messages of 16 kHz mono samples and ends with the text message `{ "end": true }`. The server
//! answers `{ "type": "ready", "fps", "window_frames" }`, then one `{ "type": "frames", "window",
//! "first_frame", "frames": [[channels]], "audio_s", "elapsed_s" }` per finished window (the first
//! also carries `"joints"`), at the model's frame rate without smoothing, and `{ "type": "end",
//! "frames" }`. Errors are `{ "type": "error", "error": ".." }`, then the socket closes. A client that
//! goes away mid-stream only costs the window being sampled.

use crate::request::Sampling;
use crate::service::Service;
use crate::{motion_json, ApiError};
use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::State;
use axum::response::Response;
use generate::{OutputOptions, SPEECH_RATE_HZ};
use serde::Deserialize;
use serde_json::{json, Value};
use std::sync::Arc;
use std::time::Instant;
use tokio::sync::mpsc;

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Start {
    format: SampleFormat,
    sample_rate: u32,
    #[serde(flatten)]
    sampling: Sampling,
}

#[derive(Debug, Clone, Copy, Deserialize)]
#[serde(rename_all = "lowercase")]
enum SampleFormat {
    F32le,
    I16le,
}

impl SampleFormat {
    fn samples(self, bytes: &[u8]) -> Result<Vec<f32>, String> {
        let width = match self {
            SampleFormat::F32le => 4,
            SampleFormat::I16le => 2,
        };
        if !bytes.len().is_multiple_of(width) {
            return Err(format!(
                "a binary message of {} bytes is not whole {width}-byte samples",
                bytes.len()
            ));
        }
        Ok(match self {
            SampleFormat::F32le => {
                bytes.chunks_exact(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()
            }
            SampleFormat::I16le => {
                bytes.chunks_exact(2).map(|b| f32::from(i16::from_le_bytes([b[0], b[1]])) / 32768.0).collect()
            }
        })
    }
}

/// What the socket task hands the generating thread.
enum Input {
    Samples(Vec<f32>),
    End,
}

pub async fn upgrade(State(app): State<Arc<Service>>, ws: WebSocketUpgrade) -> Result<Response, ApiError> {
    let ticket = app.queue.admit()?;
    Ok(ws.on_upgrade(move |socket| async move {
        let _ticket = ticket;
        run(socket, app).await;
    }))
}

async fn run(mut socket: WebSocket, app: Arc<Service>) {
    let start = match opening(&mut socket, &app).await {
        Ok(start) => start,
        Err(message) => return fail(&mut socket, &message).await,
    };
    let (input_tx, input_rx) = mpsc::unbounded_channel::<Input>();
    let (event_tx, mut event_rx) = mpsc::unbounded_channel::<Value>();
    let worker = tokio::task::spawn_blocking({
        let app = app.clone();
        let handle = tokio::runtime::Handle::current();
        move || generate_windows(&app, start.1, input_rx, event_tx, handle)
    });
    let limit =
        Limit { max_samples: (app.limits.max_seconds * f64::from(SPEECH_RATE_HZ)) as usize, received: 0 };
    let (mut limit, mut input_tx) = (limit, Some(input_tx));
    loop {
        tokio::select! {
            event = event_rx.recv() => {
                let Some(event) = event else { break };
                let last = !matches!(event["type"].as_str(), Some("frames" | "ready"));
                if socket.send(Message::Text(event.to_string().into())).await.is_err() || last {
                    break;
                }
            }
            message = socket.recv(), if input_tx.is_some() => match read_input(message, start.0, &mut limit) {
                Ok(Some(Input::End)) => {
                    input_tx.take().map(|tx| tx.send(Input::End));
                }
                Ok(Some(samples)) => {
                    input_tx.as_ref().map(|tx| tx.send(samples));
                }
                Ok(None) => {}
                Err(Stop::Fail(message)) => return fail(&mut socket, &message).await,
                // The client went away: dropping the sender stops the worker after its window.
                Err(Stop::Gone) => {
                    let seconds = limit.received as f64 / f64::from(SPEECH_RATE_HZ);
                    tracing::info!("a stream client disconnected after {seconds:.1} s of speech");
                    break;
                }
            },
        }
    }
    drop(input_tx);
    drop(event_rx);
    let _ = worker.await;
}

/// The speech received so far against the server's limit.
struct Limit {
    max_samples: usize,
    received: usize,
}

/// Why the socket loop stops early.
enum Stop {
    /// A bad message: tell the client and close.
    Fail(String),
    /// The client closed or the connection broke.
    Gone,
}

/// One client message: samples, the end, nothing to act on (pings), or a reason to stop.
fn read_input(
    message: Option<Result<Message, axum::Error>>,
    format: SampleFormat,
    limit: &mut Limit,
) -> Result<Option<Input>, Stop> {
    match message {
        Some(Ok(Message::Binary(bytes))) => {
            let samples = format.samples(&bytes).map_err(Stop::Fail)?;
            limit.received += samples.len();
            if limit.received > limit.max_samples {
                let max_s = limit.max_samples as f64 / f64::from(SPEECH_RATE_HZ);
                return Err(Stop::Fail(format!(
                    "the stream is longer than this server's limit of {max_s:.1} s"
                )));
            }
            Ok(Some(Input::Samples(samples)))
        }
        Some(Ok(Message::Text(text))) if is_end(&text) => Ok(Some(Input::End)),
        Some(Ok(Message::Text(_))) => Err(Stop::Fail("expected binary audio or {\"end\": true}".into())),
        Some(Ok(_)) => Ok(None),
        Some(Err(_)) | None => Err(Stop::Gone),
    }
}

/// Reads the opening message.
async fn opening(
    socket: &mut WebSocket,
    app: &Service,
) -> Result<(SampleFormat, generate::Settings), String> {
    let text = match socket.recv().await {
        Some(Ok(Message::Text(text))) => text,
        _ => return Err("the first message must be the JSON settings".into()),
    };
    let start: Start = serde_json::from_str(&text).map_err(|e| format!("the opening message: {e}"))?;
    if start.sample_rate != SPEECH_RATE_HZ {
        return Err(format!(
            "sample_rate: {} Hz, the stream takes {SPEECH_RATE_HZ} Hz mono",
            start.sample_rate
        ));
    }
    let settings = start.sampling.settings(app.limits.max_steps).map_err(|e| e.message)?;
    Ok((start.format, settings))
}

fn is_end(text: &str) -> bool {
    serde_json::from_str::<Value>(text).is_ok_and(|v| v["end"] == true)
}

async fn fail(socket: &mut WebSocket, message: &str) {
    let _ = socket.send(Message::Text(json!({ "type": "error", "error": message }).to_string().into())).await;
    let _ = socket.send(Message::Close(None)).await;
}

/// The generating thread: feeds the speech to a [`generate::Stream`] and sends each window's frames.
/// Returns when the speech ends (after the last frames), on an error, or when the client is gone.
fn generate_windows(
    app: &Service,
    settings: generate::Settings,
    mut input: mpsc::UnboundedReceiver<Input>,
    events: mpsc::UnboundedSender<Value>,
    handle: tokio::runtime::Handle,
) {
    let generator = &app.generator;
    let fps = generator.config().fps;
    let mut stream = match generator.stream(&settings) {
        Ok(stream) => stream,
        Err(e) => {
            let _ = events.send(json!({ "type": "error", "error": ApiError::from_generate(e).message }));
            return;
        }
    };
    let window_frames = generator.config().network.frames - generator.config().network.seed_frames;
    let _ = events.send(json!({ "type": "ready", "fps": fps, "window_frames": window_frames }));
    let (mut first_audio, mut window, mut first_frame) = (None::<Instant>, 0usize, 0usize);
    let mut send = |normalised: Vec<f32>, audio_s: f64, first_audio: Instant| -> Result<(), String> {
        if normalised.is_empty() {
            return Ok(());
        }
        let output = OutputOptions { fps, smooth: false, repeat_frames: false };
        let bvh = generator.to_bvh(&normalised, &output).map_err(|e| e.to_string())?;
        let mut event = json!({
            "type": "frames",
            "window": window,
            "first_frame": first_frame,
            "frames": motion_json::frames(&bvh),
            "audio_s": audio_s,
            "elapsed_s": first_audio.elapsed().as_secs_f64(),
        });
        if window == 0 {
            event["joints"] = motion_json::joints(&bvh.skeleton);
        }
        (window, first_frame) = (window + 1, first_frame + bvh.frames());
        events.send(event).map_err(|_| "the client is gone".to_string())
    };
    let mut deliver = |windows: Result<Vec<Vec<f32>>, generate::Error>, audio_s: f64, started: Instant| {
        let windows = windows.map_err(|e| ApiError::from_generate(e).message)?;
        windows.into_iter().try_for_each(|frames| send(frames, audio_s, started))
    };
    let result = loop {
        let Some(message) = input.blocking_recv() else { return };
        let Ok(_worker) = handle.block_on(app.queue.worker()) else { return };
        let started = *first_audio.get_or_insert_with(Instant::now);
        let audio_s = stream.duration_s();
        let windows = match message {
            Input::Samples(samples) => stream.push(&samples),
            Input::End => break deliver(stream.finish(), audio_s, started),
        };
        if let Err(e) = deliver(windows, audio_s, started) {
            break Err(e);
        }
    };
    let _ = events.send(match result {
        Ok(()) => json!({ "type": "end", "frames": first_frame }),
        Err(e) => json!({ "type": "error", "error": e }),
    });
}
