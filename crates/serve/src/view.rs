//! `ohgesture view`: the viewer on files read once at start. The router only knows their fixed URLs
//! (`/files/motion.bvh`, `/files/compare.bvh`, `/files/speech`), so no request path reaches the disk.

use crate::{assets, App};
use axum::routing::get;
use axum::Json;
use motion::{Bvh, ReadOptions};
use serde_json::json;
use std::path::Path;

/// What the page shows, in memory.
#[derive(Debug, Clone)]
pub struct ViewFiles {
    /// The motion (BVH text).
    pub motion: String,
    /// A reference motion shown beside it (BVH text).
    pub compare: Option<String>,
    /// The speech, with its content type.
    pub audio: Option<(Vec<u8>, &'static str)>,
    /// The emotion label shown.
    pub emotion: Option<String>,
    /// The motion retargeted onto a user's character (a `.glb`, see [`ViewFiles::with_character`]),
    /// shown in place of the mannequin (the compared motion keeps the mannequin).
    pub character: Option<Vec<u8>>,
}

#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    #[error("{path}: {source}")]
    Read { path: String, source: std::io::Error },
    #[error(transparent)]
    Bvh(#[from] motion::BvhError),
    #[error("{path}: {source}")]
    Character { path: String, source: rig::Error },
}

impl ViewFiles {
    /// Reads the files, checking that the motions are BVH files the viewer can play.
    pub fn read(
        motion: &Path,
        compare: Option<&Path>,
        audio: Option<&Path>,
        emotion: Option<String>,
    ) -> Result<Self, ViewError> {
        let read_bvh = |path: &Path| -> Result<String, ViewError> {
            Bvh::read(path, ReadOptions::default())?;
            std::fs::read_to_string(path)
                .map_err(|source| ViewError::Read { path: path.display().to_string(), source })
        };
        let audio = match audio {
            Some(path) => {
                let bytes = std::fs::read(path)
                    .map_err(|source| ViewError::Read { path: path.display().to_string(), source })?;
                Some((bytes, audio_type(path)))
            }
            None => None,
        };
        let (motion, compare) = (read_bvh(motion)?, compare.map(read_bvh).transpose()?);
        Ok(Self { motion, compare, audio, emotion, character: None })
    }

    /// Plays the motion on the character in the `.glb` at `path` (a skinned humanoid), retargeted now.
    pub fn with_character(self, path: &Path) -> Result<Self, ViewError> {
        let at = || path.display().to_string();
        let bytes = std::fs::read(path).map_err(|source| ViewError::Read { path: at(), source })?;
        let animated = || -> Result<Vec<u8>, rig::Error> {
            let motion = Bvh::parse(&self.motion, "motion.bvh", ReadOptions::default())?;
            let character = rig::Character::parse(&bytes, &at())?;
            let (source_map, map) =
                (rig::RigMap::detect(&motion.skeleton)?, rig::RigMap::detect(character.skeleton())?);
            Ok(character.animate(&motion, &source_map, &map)?.0)
        };
        let character = Some(animated().map_err(|source| ViewError::Character { path: at(), source })?);
        Ok(Self { character, ..self })
    }

    /// The viewer page, its configuration and the files, with the default head timeout.
    pub fn app(self) -> App {
        let config = json!({
            "motion": "/files/motion.bvh",
            "compare": self.compare.as_ref().map(|_| "/files/compare.bvh"),
            "characters": self.compare.as_ref().map_or(vec!["/files/motion.glb"], |_| vec!["/files/motion.glb", "/files/compare.glb"]),
            "own_materials": [self.character.is_some(), false],
            "unit_m": rig::GlbOptions::default().unit_m,
            "audio": self.audio.as_ref().map(|_| "/files/speech"),
            "emotion": self.emotion,
            "upload": false,
        });
        let [motion_glb, compare_glb] = self.characters();
        let mut router = assets::router()
            .route("/config.json", get(move || async move { Json(config) }))
            .route("/files/motion.bvh", get(text_file(self.motion)))
            .route("/files/motion.glb", get(glb_file(motion_glb)));
        if let Some(compare) = self.compare {
            router = router
                .route("/files/compare.bvh", get(text_file(compare)))
                .route("/files/compare.glb", get(glb_file(compare_glb)));
        }
        if let Some((bytes, content_type)) = self.audio {
            router =
                router.route("/files/speech", get(move || async move { assets::file(content_type, bytes) }));
        }
        App { router: router.fallback(crate::service::not_found), head_timeout: crate::HEAD_TIMEOUT }
    }
}

impl ViewFiles {
    /// The motion (on the user's character, or the mannequin) and the compared motion (on the
    /// mannequin) as binary glTF, for the skinned figures; empty for a motion that does not export
    /// (the page then draws its skeleton).
    pub fn characters(&self) -> [Vec<u8>; 2] {
        let glb = |text: Option<&String>| -> Vec<u8> {
            let Some(text) = text else { return Vec::new() };
            let exported = Bvh::parse(text, "motion.bvh", ReadOptions::default())
                .map_err(|e| e.to_string())
                .and_then(|bvh| rig::to_glb(&bvh, &rig::GlbOptions::default()).map_err(|e| e.to_string()));
            exported.unwrap_or_else(|e| {
                tracing::warn!("no character for the viewer: {e}");
                Vec::new()
            })
        };
        let motion = self.character.clone().unwrap_or_else(|| glb(Some(&self.motion)));
        [motion, glb(self.compare.as_ref())]
    }
}

fn text_file(
    text: String,
) -> impl Fn() -> std::future::Ready<axum::response::Response> + Clone + Send + 'static {
    move || std::future::ready(assets::file("text/plain; charset=utf-8", text.clone().into_bytes()))
}

fn glb_file(
    bytes: Vec<u8>,
) -> impl Fn() -> std::future::Ready<axum::response::Response> + Clone + Send + 'static {
    move || std::future::ready(assets::file("model/gltf-binary", bytes.clone()))
}

/// The content type of a speech file, by its extension.
fn audio_type(path: &Path) -> &'static str {
    match path.extension().and_then(|e| e.to_str()).map(str::to_ascii_lowercase).as_deref() {
        Some("wav") => "audio/wav",
        Some("flac") => "audio/flac",
        Some("mp3") => "audio/mpeg",
        Some("ogg") => "audio/ogg",
        _ => "application/octet-stream",
    }
}
