//! The fields of `POST /v1/generate` (multipart/form-data) and of a stream's opening message.

use crate::ApiError;
use axum::extract::multipart::{Multipart, MultipartError};
use diffusion::Sampler;
use generate::Settings;
use serde::Deserialize;

/// What comes back: a BVH file or the motion as JSON frames.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    Bvh,
    Json,
}

/// Sampling fields, shared by the form and the stream.
#[derive(Debug, Clone, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Sampling {
    pub emotion: String,
    pub intensity: f32,
    /// `ddim` or `ddpm`.
    pub sampler: String,
    pub steps: usize,
    pub eta: f64,
    pub guidance: f32,
    pub speech_guidance: f32,
    pub seed: u64,
}

/// [`Settings::default`], `generate`'s.
impl Default for Sampling {
    fn default() -> Self {
        let s = Settings::default();
        Self {
            emotion: s.emotion,
            intensity: s.intensity,
            sampler: s.sampler.name().into(),
            steps: s.steps,
            eta: s.sampler.eta(),
            guidance: s.guidance,
            speech_guidance: s.speech_guidance,
            seed: s.seed,
        }
    }
}

impl Sampling {
    /// The generator's settings, with the steps checked against the server's limit.
    pub fn settings(&self, max_steps: usize) -> Result<Settings, ApiError> {
        let sampler = match self.sampler.as_str() {
            "ddim" => Sampler::ddim(self.eta).map_err(|e| ApiError::bad_field(e.setting(), e.to_string()))?,
            "ddpm" => Sampler::Ddpm,
            other => return Err(bad("sampler", &format!("'{other}' is not ddim or ddpm"))),
        };
        if self.steps == 0 || self.steps > max_steps {
            return Err(bad(
                "steps",
                &format!("{}: expected 1 to {max_steps}, this server's limit", self.steps),
            ));
        }
        Ok(Settings {
            emotion: self.emotion.clone(),
            intensity: self.intensity,
            sampler,
            steps: self.steps,
            guidance: self.guidance,
            speech_guidance: self.speech_guidance,
            seed: self.seed,
            ..Settings::default()
        })
    }
}

/// A parsed generate form.
#[derive(Debug)]
pub struct Form {
    pub audio: Vec<u8>,
    pub transcript: Option<Vec<u8>>,
    pub sampling: Sampling,
    pub format: Format,
    /// Frames per second of the motion returned.
    pub fps: f64,
    pub smooth: bool,
}

/// Reads every field; unknown fields, bad numbers and a missing audio file are 400, a body past the
/// limit 413 (axum's multipart error carries the status).
pub async fn read_form(mut multipart: Multipart) -> Result<Form, ApiError> {
    let mut form = Form {
        audio: vec![],
        transcript: None,
        sampling: Sampling::default(),
        format: Format::Bvh,
        fps: 60.0,
        smooth: true,
    };
    let mut has_audio = false;
    while let Some(field) = multipart.next_field().await.map_err(multipart_error)? {
        let name = field.name().unwrap_or("").to_string();
        let bytes = field.bytes().await.map_err(multipart_error)?;
        let text = || std::str::from_utf8(&bytes).map(str::trim).map_err(|_| bad(&name, "is not UTF-8 text"));
        let s = &mut form.sampling;
        match name.as_str() {
            "audio" => (form.audio, has_audio) = (bytes.to_vec(), true),
            "transcript" => form.transcript = (!bytes.is_empty()).then(|| bytes.to_vec()),
            "emotion" => s.emotion = text()?.to_string(),
            "sampler" => s.sampler = text()?.to_string(),
            "intensity" => s.intensity = number(&name, text()?)?,
            "steps" => s.steps = number(&name, text()?)?,
            "eta" => s.eta = number(&name, text()?)?,
            "guidance" => s.guidance = number(&name, text()?)?,
            "speech_guidance" => s.speech_guidance = number(&name, text()?)?,
            "seed" => s.seed = number(&name, text()?)?,
            "fps" => form.fps = number(&name, text()?)?,
            "smooth" => form.smooth = number(&name, text()?)?,
            "format" => {
                form.format = match text()? {
                    "bvh" => Format::Bvh,
                    "json" => Format::Json,
                    other => return Err(bad(&name, &format!("'{other}' is not bvh or json"))),
                }
            }
            other => return Err(ApiError::bad_request(format!("unknown field '{other}'"))),
        }
    }
    if !has_audio || form.audio.is_empty() {
        return Err(bad("audio", "the form has no audio file (field 'audio')"));
    }
    if !(form.fps > 0.0 && form.fps <= 240.0) {
        return Err(bad("fps", &format!("{} is outside (0, 240]", form.fps)));
    }
    Ok(form)
}

fn bad(name: &str, what: &str) -> ApiError {
    ApiError::bad_field(name, format!("{name}: {what}"))
}

fn number<T: std::str::FromStr>(name: &str, text: &str) -> Result<T, ApiError> {
    text.parse().map_err(|_| bad(name, &format!("'{text}' is not a valid value")))
}

/// The status of a form that could not be read. multer reports a body stream that failed (a client
/// that sent less than its Content-Length and closed) as a server error; it is the request's fault.
fn multipart_error(err: MultipartError) -> ApiError {
    let status = match err.status() {
        s if s.is_server_error() => axum::http::StatusCode::BAD_REQUEST,
        s => s,
    };
    ApiError::new(status, format!("reading the form: {}", err.body_text()))
}
