//! `WS /v1/stream`: speech in, motion out, window by window.
//!
//! The client opens with a JSON text message: `{ "format": "f32le" | "i16le", "sample_rate": 16000,
//! "emotion": .., "steps": .., "sampler": .., "guidance": .., "speech_guidance": .., "seed": .. }`, then sends the speech as
//! binary messages of 16 kHz mono samples and ends with the text message `{ "end": true }`. The server
//! answers `{ "type": "ready", "fps", "window_frames" }`, then one `{ "type": "frames", "window",
//! "first_frame", "frames": [[channels]], "audio_s", "elapsed_s" }` per finished window (the first
//! also carries `"joints"`), at the model's frame rate without smoothing, and `{ "type": "end",
//! "frames" }`. Errors are `{ "type": "error", "error": ".." }`, then the socket closes. A client that
//! goes away mid-stream only costs the window being sampled.
//!
//! Limits (`Limits`): the speech may last `max_seconds`; a client that sends nothing for `stream_idle`
//! while it still owes speech (the opening included), or a stream still running `stream_timeout` after
//! it opened, gets an error frame and the socket closes. The worker samples on the blocking pool and
//! takes a running slot per chunk, never across a wait on the client, so a slow client stalls no one.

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
use std::time::{Duration, Instant};
use tokio::sync::mpsc;

/// How long the error frame and the close may take to leave.
const FAREWELL: Duration = Duration::from_secs(5);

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
    let deadline = Instant::now() + app.limits.stream_timeout;
    let (format, mut settings) = match opening(&mut socket, &app, deadline).await {
        Ok(start) => start,
        Err(message) => return fail(&mut socket, &message).await,
    };
    settings.deadline = Some(deadline);
    let (input_tx, input_rx) = mpsc::unbounded_channel::<Input>();
    let (event_tx, event_rx) = mpsc::unbounded_channel::<Value>();
    let worker = tokio::task::spawn_blocking({
        let app = app.clone();
        let handle = tokio::runtime::Handle::current();
        move || generate_windows(&app, settings, input_rx, event_tx, handle)
    });
    let mut exchange = Exchange {
        socket: &mut socket,
        format,
        limit: Limit {
            max_samples: (app.limits.max_seconds * f64::from(SPEECH_RATE_HZ)) as usize,
            received: 0,
        },
        input: Some(input_tx),
        events: event_rx,
    };
    let failure = exchange.run(&app.limits, deadline).await;
    // Dropping the channels stops the worker after its window; the place in the queue is held until it
    // has, so a stream's work never outlives its ticket.
    drop(exchange);
    if let Some(message) = failure {
        fail(&mut socket, &message).await;
    }
    let _ = worker.await;
}

/// The socket's side of a stream: speech from the client to the worker, events back.
struct Exchange<'s> {
    socket: &'s mut WebSocket,
    format: SampleFormat,
    limit: Limit,
    /// `None` once the client has sent the end (or is gone).
    input: Option<mpsc::UnboundedSender<Input>>,
    events: mpsc::UnboundedReceiver<Value>,
}

impl Exchange<'_> {
    /// Relays until the last event, the client leaving, or a limit; returns the error for the client.
    async fn run(&mut self, limits: &crate::Limits, deadline: Instant) -> Option<String> {
        let idle = tokio::time::sleep(limits.stream_idle);
        tokio::pin!(idle);
        let over = tokio::time::sleep_until(deadline.into());
        tokio::pin!(over);
        loop {
            tokio::select! {
                event = self.events.recv() => {
                    // The worker is done (its last event was sent): nothing to tell the client.
                    let event = event?;
                    let last = !matches!(event["type"].as_str(), Some("frames" | "ready"));
                    // A client that does not read makes the send wait: bounded by the stream's deadline.
                    let text = Message::Text(event.to_string().into());
                    match tokio::time::timeout_at(deadline.into(), self.socket.send(text)).await {
                        Ok(Ok(())) if !last => {}
                        Ok(_) => return None,
                        Err(_) => return Some(too_long(limits)),
                    }
                }
                message = self.socket.recv(), if self.input.is_some() => {
                    idle.as_mut().reset((Instant::now() + limits.stream_idle).into());
                    if let Err(stop) = self.relay(message) {
                        return match stop {
                            Stop::Fail(message) => Some(message),
                            Stop::Gone => None,
                        };
                    }
                }
                () = &mut idle, if self.input.is_some() => {
                    let seconds = limits.stream_idle.as_secs_f64();
                    tracing::info!("a stream client sent nothing for {seconds:.1} s");
                    return Some(format!("no message from the client in {seconds:.1} s; the stream is closed"));
                }
                () = &mut over => return Some(too_long(limits)),
            }
        }
    }

    /// Passes one client message on to the worker.
    fn relay(&mut self, message: Option<Result<Message, axum::Error>>) -> Result<(), Stop> {
        match read_input(message, self.format, &mut self.limit) {
            Ok(Some(Input::End)) => {
                self.input.take().map(|tx| tx.send(Input::End));
            }
            Ok(Some(samples)) => {
                self.input.as_ref().map(|tx| tx.send(samples));
            }
            Ok(None) => {}
            Err(Stop::Gone) => {
                let seconds = self.limit.received as f64 / f64::from(SPEECH_RATE_HZ);
                tracing::info!("a stream client disconnected after {seconds:.1} s of speech");
                return Err(Stop::Gone);
            }
            Err(fail) => return Err(fail),
        }
        Ok(())
    }
}

fn too_long(limits: &crate::Limits) -> String {
    let seconds = limits.stream_timeout.as_secs_f64();
    tracing::info!("a stream ran past its time limit of {seconds:.1} s");
    format!("the stream ran past this server's time limit of {seconds:.1} s")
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
    deadline: Instant,
) -> Result<(SampleFormat, generate::Settings), String> {
    let wait = app.limits.stream_idle.min(deadline.saturating_duration_since(Instant::now()));
    let text = match tokio::time::timeout(wait, socket.recv()).await {
        Ok(Some(Ok(Message::Text(text)))) => text,
        Ok(_) => return Err("the first message must be the JSON settings".into()),
        Err(_) => {
            return Err(format!("no opening message in {:.1} s; the stream is closed", wait.as_secs_f64()))
        }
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

/// Sends the error frame and closes; a client that reads nothing gets [`FAREWELL`] to take them.
async fn fail(socket: &mut WebSocket, message: &str) {
    let error = Message::Text(json!({ "type": "error", "error": message }).to_string().into());
    let farewell = async {
        socket.send(error).await?;
        socket.send(Message::Close(None)).await
    };
    let _ = tokio::time::timeout(FAREWELL, farewell).await;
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
