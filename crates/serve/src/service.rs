//! `ohgesture serve`: the gesture service over one loaded generator, its limits and its HTTP
//! handlers (the routes are in `routes.rs`).
//!
//! Generate fields: `audio` (WAV/FLAC file, required), `transcript` (a timed transcript file, for text
//! models on a server with `--vectors`; without one, a server with a Whisper model transcribes the
//! audio, and the answer's `x-ohgesture-text` header says which: `transcript`, `asr` or `none`), `emotion`, `intensity`, `sampler` (ddim|ddpm), `steps`, `eta`,
//! `guidance`, `speech_guidance`, `seed`, `format` (bvh|json), `fps` (of the answer, 60), `smooth` (true|false).
//!
//! Time limits ([`Limits`]): the body must arrive within `body_timeout` (408), and the whole request,
//! queueing included, within `timeout` (504); the body is read before the job takes a place in the
//! queue, so a slow upload stalls no generation.

use crate::queue::Queue;
use crate::request::{read_form, Form, Format};
use crate::{motion_json, ApiError};
use axum::extract::multipart::MultipartRejection;
use axum::extract::{Multipart, State};
use axum::http::{header, HeaderMap, StatusCode};
use axum::response::{IntoResponse, Response};
use axum::Json;
use generate::{Generator, OutputOptions};
use serde_json::json;
use std::io::Write;
use std::sync::Arc;
use std::time::{Duration, Instant};

/// What one request may ask for.
#[derive(Debug, Clone)]
pub struct Limits {
    /// Largest request body, in bytes (the audio file and the fields).
    pub max_body_bytes: usize,
    /// Longest speech, in seconds (also the longest stream).
    pub max_seconds: f64,
    /// Wall time per request, reading the body and queueing included (504 past it).
    pub timeout: Duration,
    /// Most reverse steps per window.
    pub max_steps: usize,
    /// Time a request body may take to arrive (408 past it), within `timeout`: a client that stalls
    /// mid-upload holds its connection no longer than this.
    pub body_timeout: Duration,
    /// Longest wait for a stream client's next message before the stream ends with an error (while it
    /// still owes speech: the wait for the last windows after `{"end": true}` is not idle).
    pub stream_idle: Duration,
    /// Wall time per stream, from its opening: past it the stream ends with an error.
    pub stream_timeout: Duration,
    /// Time a client has to send a request's head, from its connection opening or its previous response
    /// (the connection is closed past it); the listener serving [`Service::app`] enforces it.
    pub head_timeout: Duration,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_body_bytes: 16 << 20,
            max_seconds: 60.0,
            timeout: Duration::from_secs(120),
            max_steps: 1000,
            body_timeout: Duration::from_secs(30),
            stream_idle: Duration::from_secs(30),
            stream_timeout: Duration::from_secs(300),
            head_timeout: crate::HEAD_TIMEOUT,
        }
    }
}

/// The shared state of the service.
pub struct Service {
    pub generator: Arc<Generator>,
    pub vectors: Option<Arc<text::Vectors>>,
    /// Transcribes speech sent without a transcript (text-conditioned checkpoints, with `vectors`).
    pub asr: Option<Arc<asr::Asr>>,
    pub queue: Queue,
    pub limits: Limits,
}

/// 404 as JSON, for every path the routes do not know.
pub async fn not_found() -> ApiError {
    ApiError::new(StatusCode::NOT_FOUND, "no such resource")
}

pub(crate) async fn health(State(app): State<Arc<Service>>) -> Json<serde_json::Value> {
    let config = app.generator.config();
    let model = app.generator.source().file_name().map(|n| n.to_string_lossy().into_owned());
    Json(json!({
        "ok": true,
        "model": model,
        "variant": config.variant.name(),
        "encoder": config.audio.encoder,
        "fps": config.fps,
        "emotions": config.emotions,
        "text": app.vectors.is_some() && config.variant.has_text(),
        "asr": app.asr.as_ref().filter(|_| app.vectors.is_some() && config.variant.has_text())
            .map(|a| a.recogniser.path.file_name().map(|n| n.to_string_lossy().into_owned())),
        "queue": { "depth": app.queue.depth(), "capacity": app.queue.capacity() },
    }))
}

pub(crate) async fn generate(
    State(app): State<Arc<Service>>,
    headers: HeaderMap,
    multipart: Result<Multipart, MultipartRejection>,
) -> Result<Response, ApiError> {
    check_length(&headers, app.limits.max_body_bytes)?;
    let multipart = multipart
        .map_err(|e| ApiError::new(e.status(), format!("expected a multipart form: {}", e.body_text())))?;
    let started = Instant::now();
    let deadline = started + app.limits.timeout;
    let form = read_body(&app, multipart, deadline).await?;
    // A place in the queue only once the body is in: a slow upload holds no generation place.
    let ticket = app.queue.admit()?;
    let job_app = app.clone();
    let job = app.queue.run(ticket, move || run_job(&job_app, form, deadline));
    match tokio::time::timeout_at(deadline.into(), job).await {
        Ok(result) => result?,
        Err(_) => Err(ApiError::new(
            StatusCode::GATEWAY_TIMEOUT,
            "the generation ran past this server's time limit",
        )),
    }
}

/// Reads the form within the body time limit (408 past it), as one of a bounded number of uploads.
async fn read_body(app: &Service, multipart: Multipart, deadline: Instant) -> Result<Form, ApiError> {
    let _upload = app.queue.upload()?;
    let limit = app.limits.body_timeout.min(deadline.saturating_duration_since(Instant::now()));
    match tokio::time::timeout(limit, read_form(multipart)).await {
        Ok(form) => form,
        Err(_) => {
            tracing::info!("a request body did not arrive within {:.1} s", limit.as_secs_f64());
            Err(ApiError::new(
                StatusCode::REQUEST_TIMEOUT,
                format!("the request body did not arrive within {:.1} s", limit.as_secs_f64()),
            ))
        }
    }
}

/// Refuses a body announced larger than the limit before reading any of it (a body without a length is
/// cut at the limit while the form is read).
fn check_length(headers: &HeaderMap, max_bytes: usize) -> Result<(), ApiError> {
    let announced = headers.get(header::CONTENT_LENGTH).and_then(|v| v.to_str().ok()?.parse::<u64>().ok());
    match announced {
        Some(bytes) if bytes > max_bytes as u64 => Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!(
                "the request body of {bytes} bytes is larger than this server's limit of {max_bytes} bytes"
            ),
        )),
        _ => Ok(()),
    }
}

/// Decode, encode, generate and write one request, on the blocking pool.
fn run_job(app: &Service, form: Form, deadline: Instant) -> Result<Response, ApiError> {
    let samples = decode_speech(&form.audio, app.limits.max_seconds)?;
    let generator = &app.generator;
    let speech = generator.encode_speech(&samples).map_err(ApiError::from_generate)?;
    let (text, source) = match (&form.transcript, &app.asr, &app.vectors) {
        (Some(bytes), _, _) => (Some(align_transcript(app, bytes, speech.frames)?), "transcript"),
        (None, Some(asr), Some(vectors)) if generator.config().variant.has_text() => {
            (Some(transcribe(app, asr, vectors, &samples, speech.frames)?), "asr")
        }
        _ => (None, "none"),
    };
    let mut settings = form.sampling.settings(app.limits.max_steps)?;
    settings.deadline = Some(deadline);
    let generated =
        generator.generate(&speech, text.as_deref(), &settings, |_| {}).map_err(ApiError::from_generate)?;
    let output = OutputOptions { fps: form.fps, smooth: form.smooth, ..OutputOptions::default() };
    let bvh = generator.to_bvh(&generated.normalised, &output).map_err(ApiError::from_generate)?;
    tracing::info!("generated {} frames in {:.2} s (text: {source})", bvh.frames(), generated.sampling_s);
    let mut response = match form.format {
        Format::Bvh => {
            ([(header::CONTENT_TYPE, "text/plain; charset=utf-8")], bvh.to_string()).into_response()
        }
        Format::Json => Json(motion_json::motion(&bvh)).into_response(),
    };
    response.headers_mut().insert("x-ohgesture-text", header::HeaderValue::from_static(source));
    Ok(response)
}

/// The words of the speech itself, as word vectors on `frames` frames.
fn transcribe(
    app: &Service,
    asr: &asr::Asr,
    vectors: &text::Vectors,
    samples: &[f32],
    frames: usize,
) -> Result<Vec<f32>, ApiError> {
    let t = asr
        .transcribe(samples, &mut |_| {})
        .map_err(|e| ApiError::internal(format!("transcribing the audio: {e}")))?;
    tracing::info!("no transcript sent: {} words transcribed ({})", t.words().len(), t.language);
    app.generator.align_words(&t.transcript(), vectors, frames).map_err(ApiError::from_generate)
}

/// 16 kHz mono samples of an uploaded file (through a private temporary file: the audio crate reads
/// files), refusing speech longer than `max_seconds`.
pub fn decode_speech(bytes: &[u8], max_seconds: f64) -> Result<Vec<f32>, ApiError> {
    let mut file =
        tempfile::NamedTempFile::new().map_err(|e| ApiError::internal(format!("temporary file: {e}")))?;
    file.write_all(bytes).map_err(|e| ApiError::internal(format!("temporary file: {e}")))?;
    let options = audio::LoadOptions { max_duration_s: max_seconds, ..audio::LoadOptions::default() };
    match audio::load(file.path(), &options) {
        Ok(wave) => Ok(wave.samples),
        Err(audio::Error::TooLong { duration_s, max_s, .. }) => Err(ApiError::new(
            StatusCode::PAYLOAD_TOO_LARGE,
            format!("audio: {duration_s:.1} s of speech is longer than this server's limit of {max_s:.1} s"),
        )),
        Err(audio::Error::Unsupported { what, .. } | audio::Error::Corrupt { what, .. }) => {
            Err(ApiError::bad_request(format!("audio: not a WAV or FLAC file this server can read ({what})")))
        }
        Err(audio::Error::Empty { .. }) => Err(ApiError::bad_request("audio: the file has no samples")),
        Err(other) => Err(ApiError::bad_request(format!("audio: {other}"))),
    }
}

fn align_transcript(app: &Service, bytes: &[u8], frames: usize) -> Result<Vec<f32>, ApiError> {
    if !app.generator.config().variant.has_text() {
        return Err(ApiError::bad_request("transcript: this model has no text input"));
    }
    let Some(vectors) = &app.vectors else {
        return Err(ApiError::bad_request("transcript: this server was started without word vectors"));
    };
    let text = text::decode(bytes)
        .map_err(|e| ApiError::bad_request(e.at(std::path::Path::new("transcript")).to_string()))?;
    let format = text::Format::sniff(&text);
    let transcript = text::parse_transcript(&text, format, None)
        .map_err(|e| ApiError::bad_request(e.at(std::path::Path::new("transcript")).to_string()))?;
    app.generator.align_words(&transcript, vectors, frames).map_err(ApiError::from_generate)
}
