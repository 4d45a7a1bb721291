//! Fuzzes the service end to end: each input is the raw bytes of one HTTP/1.1 request (request line,
//! headers, a multipart or any other body; or a WebSocket handshake to `/v1/stream` followed by the
//! client's frames), sent over loopback to `ohgesture serve`'s router running in this process on a tiny
//! random network. Every request must get an answer with a status the service
//! documents (never a 500, never a hang past the limits), or a closed connection where hyper refuses
//! the bytes as HTTP.
#![no_main]

use generate::Generator;
use libfuzzer_sys::fuzz_target;
use model::{Checkpoint, ModelConfig, Variant, Weights};
use serve::queue::Queue;
use serve::{Limits, Service};
use std::io::{Read, Write};
use std::net::{Shutdown, SocketAddr, TcpStream};
use std::sync::{Arc, OnceLock};
use std::time::Duration;

/// The statuses `POST /v1/generate`, `GET /v1/health`, the viewer and unknown routes may answer.
const ALLOWED: [u16; 14] = [101, 200, 400, 404, 405, 408, 411, 413, 415, 422, 426, 431, 503, 504];

fuzz_target!(|data: &[u8]| {
    let mut tcp = TcpStream::connect(server()).expect("the server listens");
    tcp.set_read_timeout(Some(Duration::from_secs(8))).unwrap();
    // The server may answer and close before it has read everything: a failed write is no finding.
    let _ = tcp.write_all(data);
    let _ = tcp.shutdown(Shutdown::Write);
    let mut answer = Vec::new();
    if let Err(e) = tcp.read_to_end(&mut answer) {
        assert!(
            e.kind() != std::io::ErrorKind::WouldBlock && e.kind() != std::io::ErrorKind::TimedOut,
            "no answer in 8 s"
        );
    }
    if answer.is_empty() {
        return; // hyper closed a connection that was not HTTP
    }
    let line = answer.split(|&b| b == b'\r').next().unwrap_or_default();
    // hyper answers an HTTP/1.0 request in HTTP/1.0.
    let status = std::str::from_utf8(line)
        .ok()
        .and_then(|l| l.strip_prefix("HTTP/1.1 ").or(l.strip_prefix("HTTP/1.0 ")));
    let code: u16 = status.and_then(|s| s.get(..3)).and_then(|c| c.parse().ok()).expect("a status line");
    assert!(ALLOWED.contains(&code), "answered {}", String::from_utf8_lossy(line));
});

fn server() -> SocketAddr {
    static SERVER: OnceLock<SocketAddr> = OnceLock::new();
    *SERVER.get_or_init(start)
}

/// Starts the service on a tiny DSG network (latent 32, one layer, acoustic features, unit statistics)
/// with short limits, on a runtime of its own thread.
fn start() -> SocketAddr {
    let dir = tempfile::tempdir().expect("a scratch folder").keep();
    let folder = dir.join("ckpt");
    let mut config = ModelConfig::published(Variant::Dsg);
    (config.audio.encoder, config.audio.dim) = ("acoustic".into(), audio::acoustic::ACOUSTIC_DIM);
    let n = &mut config.network;
    (n.latent, n.layers, n.heads, n.ff, n.local_heads, n.style_latent, n.audio_latent) =
        (32, 1, 2, 64, 2, 8, 8);
    let tensors = Weights::init(config.clone(), 7).to_tensors();
    Checkpoint { config, tensors, source: folder.clone(), stats: None }.save_folder(&folder).unwrap();
    let stats = motion::stats::Stats::new(vec![0.0; 1141], vec![1.0; 1141]).unwrap();
    stats.write_safetensors(&folder.join(model::checkpoint::STATS_FILE)).unwrap();
    let generator = Generator::load(&folder, None, None).unwrap();
    let limits = Limits {
        max_body_bytes: 256 << 10,
        max_seconds: 4.0,
        timeout: Duration::from_secs(5),
        max_steps: 4,
        body_timeout: Duration::from_secs(1),
        stream_idle: Duration::from_secs(1),
        stream_timeout: Duration::from_secs(5),
        head_timeout: Duration::from_secs(1),
    };
    let service = Service {
        generator: Arc::new(generator),
        vectors: None,
        asr: None,
        queue: Queue::new(2, 1, 1),
        limits,
    };
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let runtime = tokio::runtime::Runtime::new().unwrap();
        runtime.block_on(async move {
            let listener = serve::bind("127.0.0.1:0".parse().unwrap(), false).await.unwrap();
            tx.send(listener.local_addr().unwrap()).unwrap();
            serve::serve(listener, service.app()).await;
        });
    });
    rx.recv().unwrap()
}
