//! The extractor checkpoint: one safetensors file. Metadata `ohgesture.extractor` holds a JSON [`Header`]
//! (format, kind, joints, fps, window, latent, layer lists, classifier labels, training losses); tensors hold
//! the numbers: `normaliser.{mean,std}` (f64), `pca.{window_mean,components,explained_variance}` (f64) or
//! `autoencoder.{layer}.{weight,bias}` (f32, PyTorch layouts), and `classifier.*`.

use super::{Embedding, Extractor, ExtractorKind, Pca};
use crate::autoencoder::Autoencoder;
use crate::checkpoint::{TensorReader, TensorWriter};
use crate::classifier::{ClassifierKind, ClassifierModel, EmotionClassifier};
use crate::nn::Layer;
use crate::windows::{Normaliser, WindowSpec};
use crate::{Error, Result};
use std::collections::HashMap;
use std::path::Path;

const FORMAT: &str = "ohgesture-eval-extractor-v2";
const HEADER_KEY: &str = "ohgesture.extractor";

#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct Header {
    format: String,
    kind: ExtractorKind,
    joints: Vec<String>,
    fps: f64,
    window: WindowSpec,
    latent: usize,
    /// Autoencoder layers (encoder then decoder) and the encoder's length.
    layers: Option<Vec<Layer>>,
    encoder_layers: Option<usize>,
    training_loss: Vec<f64>,
    classifier: Option<ClassifierHeader>,
}

#[derive(Debug, serde::Serialize, serde::Deserialize)]
struct ClassifierHeader {
    kind: ClassifierKind,
    labels: Vec<String>,
    layers: Option<Vec<Layer>>,
}

pub(super) fn save(ex: &Extractor, path: &Path) -> Result<()> {
    let mut t = TensorWriter::default();
    let width = ex.normaliser.mean.len();
    t.f64("normaliser.mean", vec![width], &ex.normaliser.mean);
    t.f64("normaliser.std", vec![width], &ex.normaliser.std);
    let (layers, encoder_layers) = match &ex.embedding {
        Embedding::Pca(p) => {
            let (k, dims) = (p.explained_variance.len(), p.window_mean.len());
            t.f64("pca.window_mean", vec![dims], &p.window_mean);
            t.f64("pca.components", vec![k, dims], &p.components);
            t.f64("pca.explained_variance", vec![k], &p.explained_variance);
            (None, None)
        }
        Embedding::Autoencoder(ae) => {
            t.net("autoencoder", &ae.net);
            (Some(ae.net.layers().to_vec()), Some(ae.encoder_layers))
        }
    };
    let classifier = ex.classifier.as_ref().map(|c| {
        let k = ex.latent();
        let n = c.labels.len();
        let layers = match &c.model {
            ClassifierModel::Softmax { mean, std, net } => {
                t.f64("classifier.mean", vec![k], mean);
                t.f64("classifier.std", vec![k], std);
                t.net("classifier", net);
                Some(net.layers().to_vec())
            }
            ClassifierModel::NaiveBayes { centroids, variances } => {
                t.f64("classifier.centroids", vec![n, k], centroids);
                t.f64("classifier.variances", vec![n, k], variances);
                None
            }
        };
        ClassifierHeader { kind: c.kind(), labels: c.labels.clone(), layers }
    });
    let header = Header {
        format: FORMAT.into(),
        kind: ex.kind(),
        joints: ex.joints.clone(),
        fps: ex.fps,
        window: ex.window,
        latent: ex.latent(),
        layers,
        encoder_layers,
        training_loss: ex.training_loss.clone(),
        classifier,
    };
    let json =
        serde_json::to_string(&header).map_err(|e| Error::Numeric(format!("extractor header: {e}")))?;
    t.write(path, HashMap::from([(HEADER_KEY.to_string(), json)]))
}

pub(super) fn load(path: &Path) -> Result<Extractor> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    let r = TensorReader::parse(path, &bytes)?;
    let h: Header = serde_json::from_str(r.metadata(HEADER_KEY)?)
        .map_err(|e| r.error(HEADER_KEY, format!("not an extractor header: {e}")))?;
    if h.format != FORMAT {
        return Err(r.error("format", format!("is '{}', expected '{FORMAT}'", h.format)));
    }
    if !(h.fps.is_finite() && h.fps > 0.0)
        || h.window.frames == 0
        || h.window.stride == 0
        || h.joints.is_empty()
    {
        return Err(
            r.error("fps/window/joints", "need a positive fps, window, stride and at least one joint")
        );
    }
    let width = h.joints.len() * 3;
    let normaliser =
        Normaliser { mean: r.f64("normaliser.mean", &[width])?, std: r.f64("normaliser.std", &[width])? };
    let (k, dims) = (h.latent, h.window.frames * width);
    let embedding = match h.kind {
        ExtractorKind::Pca => Embedding::Pca(Pca {
            window_mean: r.f64("pca.window_mean", &[dims])?,
            components: r.f64("pca.components", &[k, dims])?,
            explained_variance: r.f64("pca.explained_variance", &[k])?,
        }),
        ExtractorKind::Autoencoder => {
            let (Some(layers), Some(encoder_layers)) = (h.layers, h.encoder_layers) else {
                return Err(r.error("layers", "an autoencoder checkpoint needs its layer list"));
            };
            let net = r.net("autoencoder", layers, (width, h.window.frames))?;
            let ae = Autoencoder { net, encoder_layers };
            let fits = encoder_layers <= ae.net.layers().len()
                && ae.net.shape_after(encoder_layers) == (k, 1)
                && ae.net.shape_after(ae.net.layers().len()) == (width, h.window.frames);
            if !fits {
                return Err(r.error(
                    "encoder_layers",
                    format!("the layers do not map windows to a {k}-d latent and back"),
                ));
            }
            Embedding::Autoencoder(ae)
        }
    };
    let classifier = match h.classifier {
        None => None,
        Some(c) => Some(load_classifier(&r, c, k)?),
    };
    Ok(Extractor {
        joints: h.joints,
        fps: h.fps,
        window: h.window,
        normaliser,
        embedding,
        classifier,
        training_loss: h.training_loss,
    })
}

fn load_classifier(r: &TensorReader, c: ClassifierHeader, k: usize) -> Result<EmotionClassifier> {
    let n = c.labels.len();
    if n < 2 {
        return Err(r.error("classifier.labels", format!("needs at least 2 labels, has {n}")));
    }
    let model = match c.kind {
        ClassifierKind::Softmax => {
            let layers = c.layers.ok_or_else(|| r.error("classifier.layers", "missing"))?;
            let net = r.net("classifier", layers, (k, 1))?;
            if net.shape_after(net.layers().len()) != (n, 1) {
                return Err(r.error("classifier.layers", format!("do not end in {n} logits")));
            }
            ClassifierModel::Softmax {
                mean: r.f64("classifier.mean", &[k])?,
                std: r.f64("classifier.std", &[k])?,
                net,
            }
        }
        ClassifierKind::NaiveBayes => ClassifierModel::NaiveBayes {
            centroids: r.f64("classifier.centroids", &[n, k])?,
            variances: r.f64("classifier.variances", &[n, k])?,
        },
    };
    Ok(EmotionClassifier { labels: c.labels, model })
}
