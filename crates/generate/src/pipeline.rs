//! Speech in, BVH out, over one loaded checkpoint: the one pipeline that `ohgesture generate`, the
//! service (`ohgesture serve`) and the demo share.
//!
//! A [`Generator`] holds the denoiser, the gesture statistics and the speech encoder the checkpoint was
//! trained with, loaded once. [`Generator::encode_speech`] turns 16 kHz mono samples into features at
//! the motion rate, [`Generator::generate`] samples normalised motion, [`Generator::to_bvh`] decodes it.
//! [`Stream`] does the same for speech that arrives in chunks, window by window.

use crate::feed::{SpeechEncoder, SpeechFeed, SPEECH_RATE_HZ};
use crate::{input_error, parse_emotion, Conditions, Error, Options, Progress, Session, Unconditional};
use audio::wavlm::WavLm;
use diffusion::Sampler;
use model::{Checkpoint, DeviceSpec, ModelConfig, Predictor, Variant};
use motion::features::layout::DIMS;
use motion::features::{decode, encode_bvh, DecodeOptions, FrameRate};
use motion::stats::Stats;
use motion::Bvh;
use std::path::{Path, PathBuf};

use std::time::Instant;

/// Speech features at the motion rate, `(frames, dim)` row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct Speech {
    pub frames: usize,
    pub dim: usize,
    pub data: Vec<f32>,
}

/// How the decoded motion is written.
#[derive(Debug, Clone, PartialEq)]
pub struct OutputOptions {
    /// Frames per second of the BVH (reached by slerp).
    pub fps: f64,
    /// The peers' frame repetition instead of interpolation.
    pub repeat_frames: bool,
    /// Savitzky-Golay smoothing before decoding.
    pub smooth: bool,
}

impl Default for OutputOptions {
    fn default() -> Self {
        Self { fps: 60.0, repeat_frames: false, smooth: true }
    }
}

/// Everything one generation is asked for besides the speech.
#[derive(Debug, Clone)]
pub struct Settings {
    /// A name (happy, sad, …) or a mix such as `happy=0.7,sad=0.3`.
    pub emotion: String,
    /// Scale of the emotion weights.
    pub intensity: f32,
    /// Emotion interpolation: the unconditional branch takes this emotion instead of c∅.
    pub interpolate_from: Option<String>,
    pub sampler: Sampler,
    /// Reverse steps per window.
    pub steps: usize,
    /// Classifier-free guidance γ.
    pub guidance: f32,
    /// Speech guidance γₛ ([`crate::Options::speech_guidance`]; 1: the paper's guidance).
    pub speech_guidance: f32,
    pub seed: u64,
    /// Start from the last frames of this motion (ZeroEGGS skeleton) instead of the mean pose.
    pub seed_motion: Option<Bvh>,
    /// Without `seed_motion`: give the first window the masked seed (zeros in normalised space, the
    /// input condition dropout trains on) instead of the mean pose, so that it takes its posture from
    /// the emotion rather than from a neutral seed. It equals the peers' first seed (PEERS.md G.8).
    pub masked_first_seed: bool,
    /// Give up with [`Error::Deadline`] when a window would start after this instant.
    pub deadline: Option<Instant>,
}

/// The defaults of `ohgesture generate`, the service and the demo: neutral, seed 0, and the sampler
/// the quality-versus-cost sweep chose (`ohgesture eval sweep`, README "Choosing the sampler"):
/// DDIM in 10 steps with η = 1 and guidance γ = 1.25. Over three trainings of the demo, each sampled
/// with four seeds, it kept the beat gap over shifted speech and the emotion accuracy above 0.08 and 0.8
/// on every training's average (0.122 and 0.854 over all twelve runs), at 0.03–0.04 s per 4 s of speech
/// on two cores of an AMD EPYC (Zen 3, AVX2): γ = 1 lets the accuracy fall below 0.8, γ = 1.5 and
/// above lower the gap, and 25 steps cost 2.5 times as much for the same gap and accuracy.
impl Default for Settings {
    fn default() -> Self {
        Self {
            emotion: "neutral".into(),
            intensity: 1.0,
            interpolate_from: None,
            sampler: Sampler::Ddim { eta: 1.0 },
            steps: 10,
            guidance: 1.25,
            speech_guidance: 1.0,
            seed: 0,
            seed_motion: None,
            masked_first_seed: false,
            deadline: None,
        }
    }
}

/// Normalised motion from [`Generator::generate`].
#[derive(Debug, Clone)]
pub struct Generated {
    /// `(frames, 1141)` row-major, normalised.
    pub normalised: Vec<f32>,
    /// Frames at the model's rate.
    pub frames: usize,
    /// Reverse steps per window.
    pub steps: usize,
    /// Wall time of the sampling, in seconds.
    pub sampling_s: f64,
}

/// A checkpoint, its statistics and its speech encoder, ready to generate again and again.
pub struct Generator {
    net: Box<dyn Predictor>,
    stats: Stats,
    encoder: Option<SpeechEncoder>,
    source: PathBuf,
}

impl Generator {
    /// Loads `checkpoint` (a folder, `.pt` or `.safetensors`) with its statistics: `stats`, else the
    /// folder's `stats.safetensors`. The acoustic encoder is built in; WavLM checkpoints need
    /// [`Generator::with_wavlm`] before they can encode speech.
    pub fn load(checkpoint: &Path, variant: Option<Variant>, stats: Option<&Path>) -> Result<Self, Error> {
        Self::load_on(checkpoint, variant, stats, DeviceSpec::Cpu)
    }

    /// [`Generator::load`] with the network on `device` (`cpu`, or a burn device in a build with
    /// the `burn` feature: the reference network, e.g. on a GPU).
    pub fn load_on(
        checkpoint: &Path,
        variant: Option<Variant>,
        stats: Option<&Path>,
        device: DeviceSpec,
    ) -> Result<Self, Error> {
        let ckpt = Checkpoint::load(checkpoint, variant)?;
        let Some(stats_path) = stats.map(Path::to_path_buf).or(ckpt.stats.clone()) else {
            return Err(input_error(
                "stats",
                format!(
                    "{}: no stats.safetensors in the checkpoint; give the statistics",
                    checkpoint.display()
                ),
            ));
        };
        let stats = Stats::load(&stats_path)
            .map_err(|source| Error::StatsFile { path: stats_path.clone(), source })?;
        if stats.dims() != DIMS {
            return Err(input_error(
                "stats",
                format!("{}: {} dimensions, the gesture features {DIMS}", stats_path.display(), stats.dims()),
            ));
        }
        if let Some(audio) = stats.audio.as_ref().filter(|a| a.dims() != ckpt.config.audio.dim) {
            return Err(input_error(
                "stats",
                format!(
                    "{}: speech statistics of {} dimensions, the checkpoint's audio has {}",
                    stats_path.display(),
                    audio.dims(),
                    ckpt.config.audio.dim
                ),
            ));
        }
        let encoder = (ckpt.config.audio.encoder == "acoustic").then_some(SpeechEncoder::Acoustic);
        Ok(Self { net: ckpt.predictor(device)?, stats, encoder, source: checkpoint.to_path_buf() })
    }

    /// Gives a WavLM checkpoint its speech encoder.
    pub fn with_wavlm(mut self, wavlm: WavLm) -> Self {
        self.encoder = Some(SpeechEncoder::WavLm(Box::new(wavlm)));
        self
    }

    pub fn config(&self) -> &ModelConfig {
        self.net.config()
    }

    pub fn predictor(&self) -> &dyn Predictor {
        self.net.as_ref()
    }

    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Where the checkpoint was read from.
    pub fn source(&self) -> &Path {
        &self.source
    }

    /// Whether the checkpoint listens through WavLM (and so needs [`Generator::with_wavlm`]).
    pub fn needs_wavlm(&self) -> bool {
        self.config().audio.encoder.starts_with("wavlm")
    }

    /// Speech features at the motion rate from 16 kHz mono `samples`, with the checkpoint's encoder.
    pub fn encode_speech(&self, samples: &[f32]) -> Result<Speech, Error> {
        let config = self.config();
        let features = match self.speech_encoder()? {
            SpeechEncoder::Acoustic => audio::acoustic::encode(samples, SPEECH_RATE_HZ, config.fps)?,
            SpeechEncoder::WavLm(wavlm) => {
                wavlm.encode_motion_rate(samples, audio::wavlm::encode::Layer::Last, &mut |_, _| {})?
            }
        };
        if features.rows == 0 {
            return Err(too_short(samples.len()));
        }
        Ok(Speech { frames: features.rows, dim: features.cols, data: features.data })
    }

    /// The checkpoint's speech encoder, or why it has none here.
    fn speech_encoder(&self) -> Result<&SpeechEncoder, Error> {
        let config = self.config();
        let encoder = config.audio.encoder.as_str();
        match &self.encoder {
            Some(SpeechEncoder::WavLm(_)) if config.fps != 20.0 => Err(input_error(
                "audio",
                format!(
                    "WavLM features follow the peers' 20 fps windows; the checkpoint runs at {} fps",
                    config.fps
                ),
            )),
            Some(encoder) => Ok(encoder),
            None if self.needs_wavlm() => Err(input_error(
                "audio",
                format!("the checkpoint listens through {encoder}, and no WavLM weights were given"),
            )),
            None => Err(input_error(
                "audio",
                format!("unknown audio encoder '{encoder}' (known: wavlm-large, acoustic)"),
            )),
        }
    }

    /// The speech features as the network was trained on them: normalised with the checkpoint's speech
    /// statistics where it has them (runs on datasets from `prepare`), else as they are (the peers').
    pub(crate) fn network_audio<'s>(&self, speech: &'s Speech) -> Result<std::borrow::Cow<'s, [f32]>, Error> {
        // A width that does not match is left for the condition checks to report with both numbers.
        let Some(audio) = self.stats.audio.as_ref().filter(|a| a.dims() == speech.dim) else {
            return Ok(std::borrow::Cow::Borrowed(&speech.data));
        };
        let raw: Vec<f64> = speech.data.iter().map(|&x| f64::from(x)).collect();
        let normalised = audio.normalise(&raw)?;
        Ok(std::borrow::Cow::Owned(normalised.into_iter().map(|x| x as f32).collect()))
    }

    /// The transcript's word vectors on `frames` motion frames (OHGesture's alignment; subword vectors
    /// for unknown words when the vectors have them).
    pub fn align_words(
        &self,
        transcript: &text::Transcript,
        vectors: &text::Vectors,
        frames: usize,
    ) -> Result<Vec<f32>, Error> {
        let config = self.config();
        if !transcript.timed {
            return Err(input_error(
                "transcript",
                "the transcript has no word times; align it first (e.g. Montreal Forced Aligner)".into(),
            ));
        }
        if vectors.dim() != config.text.dim {
            return Err(input_error(
                "vectors",
                format!("{} dimensions, the checkpoint expects {}", vectors.dim(), config.text.dim),
            ));
        }
        let oov = if vectors.subwords().is_some() { text::Oov::Subword } else { text::Oov::Zeros };
        let options =
            text::AlignOptions { fps: config.fps, n_frames: frames, oov, lookup: text::Lookup::Fallback };
        Ok(text::align(&transcript.words, vectors, &options)?.data)
    }

    /// The sampler options of `settings` for this checkpoint: emotion weights and the first seed.
    pub fn options(&self, settings: &Settings) -> Result<Options, Error> {
        let config = self.config();
        let emotion = parse_emotion(&settings.emotion, &config.emotions, settings.intensity)?;
        let unconditional = match &settings.interpolate_from {
            Some(e2) => Unconditional::Emotion(parse_emotion(e2, &config.emotions, settings.intensity)?),
            None => Unconditional::Null,
        };
        let first_seed = match &settings.seed_motion {
            Some(bvh) => self.seed_from_bvh(bvh)?,
            None if settings.masked_first_seed => {
                vec![0.0; config.network.seed_frames * config.network.features]
            }
            None => self.mean_pose_seed()?,
        };
        Ok(Options {
            sampler: settings.sampler,
            steps: settings.steps,
            guidance: settings.guidance,
            speech_guidance: settings.speech_guidance,
            unconditional,
            emotion,
            first_seed,
            seed: settings.seed,
        })
    }

    /// Normalised motion as long as `speech`; `text` is `(frames, text_dim)` word vectors or none.
    pub fn generate(
        &self,
        speech: &Speech,
        text: Option<&[f32]>,
        settings: &Settings,
        mut progress: impl FnMut(Progress),
    ) -> Result<Generated, Error> {
        if text.is_none() && self.config().variant.has_text() {
            tracing::warn!(
                "the {} checkpoint reads text; without a transcript it hears silence",
                self.config().variant
            );
        }
        let opts = self.options(settings)?;
        let audio = self.network_audio(speech)?;
        let cond = Conditions { frames: speech.frames, audio: &audio, audio_dim: speech.dim, text };
        let started = Instant::now();
        let normalised =
            crate::generate_before(self.net.as_ref(), &cond, &opts, settings.deadline, &mut progress)?;
        Ok(Generated {
            normalised,
            frames: speech.frames,
            steps: opts.steps,
            sampling_s: started.elapsed().as_secs_f64(),
        })
    }

    /// Denormalises and decodes to a BVH that lasts as long as the input: `frames / model fps` seconds
    /// at `output.fps` (the last pose held for the final fraction of a model frame).
    pub fn to_bvh(&self, normalised: &[f32], output: &OutputOptions) -> Result<Bvh, Error> {
        let values: Vec<f64> = normalised.iter().map(|&v| f64::from(v)).collect();
        let raw = self.stats.denormalise(&values)?;
        let fps = self.config().fps;
        let opts = DecodeOptions {
            input_fps: fps,
            output_fps: output.fps,
            smooth: output.smooth,
            repeat_frames: output.repeat_frames,
        };
        let mut bvh = decode(&raw, &opts)?;
        let want = ((normalised.len() / DIMS) as f64 * output.fps / fps).round() as usize;
        let per_frame = bvh.skeleton.channel_count();
        while bvh.frames() < want {
            let last = bvh.values[bvh.values.len() - per_frame..].to_vec();
            bvh.values.extend_from_slice(&last);
        }
        bvh.values.truncate(want.max(1) * per_frame);
        Ok(bvh)
    }

    /// A stream over speech that arrives in chunks.
    pub fn stream(&self, settings: &Settings) -> Result<Stream<'_>, Error> {
        let opts = self.options(settings)?;
        let feed = SpeechFeed::new(self.speech_encoder()?, self.config().fps, self.config().audio.dim)?;
        Ok(Stream {
            generator: self,
            session: Session::new(self.net.as_ref(), &opts)?,
            feed,
            emitted: 0,
            deadline: settings.deadline,
        })
    }

    /// The mean pose as a real, still pose: the statistics' mean with its 6-d rotations orthonormalised
    /// and every velocity zero, normalised and held for the seed frames (the peers seed with the
    /// per-dimension mean, which is not a pose, G.8).
    fn mean_pose_seed(&self) -> Result<Vec<f32>, Error> {
        let still = motion::features::still_pose(&self.stats.mean);
        let normalised = self.stats.normalise(&still)?;
        let n = self.config().network.seed_frames;
        Ok(normalised.iter().map(|&v| v as f32).cycle().take(n * DIMS).collect())
    }

    /// The last seed frames of a BVH at the model's rate, normalised (the first frame repeated if short).
    fn seed_from_bvh(&self, bvh: &Bvh) -> Result<Vec<f32>, Error> {
        let encoded = encode_bvh(bvh, FrameRate::Fps(self.config().fps))?;
        let n = self.config().network.seed_frames;
        let rows = (0..n).map(|k| (encoded.frames + k).saturating_sub(n).min(encoded.frames - 1));
        let picked: Vec<f64> =
            rows.flat_map(|r| encoded.values[r * DIMS..(r + 1) * DIMS].iter().copied()).collect();
        let normalised = self.stats.normalise(&picked)?;
        Ok(normalised.iter().map(|&v| v as f32).collect())
    }
}

/// Generation over speech that arrives in chunks: each window is sampled as soon as the speech covers
/// it, so the first frames come one window of speech (4 s published) plus one window's sampling after
/// the speech starts. The speech features are computed incrementally ([`crate::feed`]): each frame once,
/// from a bounded span of samples, and the same as on the whole speech, so the frames are exactly those
/// of [`Generator::generate`] on the whole speech (acoustic and WavLM alike), and each window costs the
/// same however long the stream has run. Speech is 16 kHz mono; text-conditioned models hear silence.
pub struct Stream<'g> {
    generator: &'g Generator,
    session: Session<'g>,
    feed: SpeechFeed<'g>,
    /// Normalised frames handed out so far.
    emitted: usize,
    deadline: Option<Instant>,
}

impl Stream<'_> {
    /// Seconds of speech received.
    pub fn duration_s(&self) -> f64 {
        self.feed.received() as f64 / f64::from(SPEECH_RATE_HZ)
    }

    /// Samples handed to the speech encoder so far (context included): grows by a bounded amount per
    /// window, however long the stream.
    pub fn encoded_samples(&self) -> u64 {
        self.feed.encoded_samples()
    }

    /// Adds 16 kHz mono `samples` and samples every window the speech now covers; returns the
    /// normalised `(frames, 1141)` frames each of them finished, in order (often no window).
    pub fn push(&mut self, samples: &[f32]) -> Result<Vec<Vec<f32>>, Error> {
        self.feed.push(samples)?;
        let stride = self.stride();
        let mut windows = vec![];
        while self.feed.frames() >= (self.session.window_index() + 1) * stride {
            let frames = self.next_window(self.feed.frames())?;
            self.emitted += frames.len() / DIMS;
            windows.push(frames);
        }
        Ok(windows)
    }

    /// The speech has ended: samples the remaining windows and returns their frames (the last window's
    /// tail included), so that all frames handed out last exactly as long as the speech.
    pub fn finish(mut self) -> Result<Vec<Vec<f32>>, Error> {
        self.feed.finish()?;
        let total = self.feed.frames();
        if total == 0 {
            return Err(too_short(self.feed.received()));
        }
        let windows_in_all = total.div_ceil(self.stride());
        let mut windows = vec![];
        while self.session.window_index() < windows_in_all {
            windows.push(self.next_window(total)?);
        }
        let tail = self.session.finish();
        match windows.last_mut() {
            Some(last) => last.extend(tail),
            None => windows.push(tail),
        }
        let mut allowed = total.saturating_sub(self.emitted) * DIMS;
        for frames in &mut windows {
            frames.truncate(allowed.min(frames.len()));
            allowed -= frames.len();
        }
        windows.retain(|frames| !frames.is_empty());
        Ok(windows)
    }

    fn stride(&self) -> usize {
        let n = &self.generator.config().network;
        n.frames - n.seed_frames
    }

    /// Samples the next window over the `known` frames of speech so far: its frames outside them repeat
    /// the nearest known frame, as [`crate::WindowPlan::slice_frames`] does on the whole speech.
    fn next_window(&mut self, known: usize) -> Result<Vec<f32>, Error> {
        crate::check_deadline(self.deadline)?;
        let config = self.generator.config();
        let n = &config.network;
        let w = self.session.window_index();
        let start = (w * self.stride()) as isize - n.seed_frames as isize;
        let clamp = |f: isize| f.clamp(0, known as isize - 1) as usize;
        let (first, end) = (clamp(start), clamp(start + n.frames as isize - 1) + 1);
        let dim = config.audio.dim;
        let rows = self.feed.rows(first, end);
        let audio: Vec<f32> = (0..n.frames as isize)
            .flat_map(|k| {
                let f = clamp(start + k) - first;
                rows[f * dim..(f + 1) * dim].iter().copied()
            })
            .collect();
        let speech = Speech { frames: n.frames, dim, data: audio };
        let audio = self.generator.network_audio(&speech)?;
        let cond = Conditions { frames: n.frames, audio: &audio, audio_dim: dim, text: None };
        crate::check_conditions(config, &cond)?;
        // Streams carry no transcript: text models hear silence (zeros), as offline without one.
        let text = config.variant.has_text().then(|| vec![0f32; n.frames * config.text.dim]);
        let frames = self.session.window(&audio, &text, |_| {})?;
        // The next window starts `stride` frames on, `seed` before its own first new frame.
        self.feed.forget_before(((w + 1) * self.stride()).saturating_sub(n.seed_frames));
        Ok(frames)
    }
}

/// The error for speech too short to make one motion frame.
fn too_short(samples: usize) -> Error {
    let seconds = samples as f64 / f64::from(SPEECH_RATE_HZ);
    input_error("audio", format!("{seconds:.3} s of speech is too short for one motion frame"))
}
