//! The service over HTTP: health, generation, the queue, and every kind of bad request.
mod common;

use reqwest::multipart::{Form, Part};
use reqwest::StatusCode;
use serde_json::Value;
use serve::Limits;
use std::net::SocketAddr;

struct Server {
    addr: SocketAddr,
    client: reqwest::Client,
    _dir: tempfile::TempDir,
}

impl Server {
    /// A server on the small test checkpoint; `None` without fixtures.
    async fn start(capacity: usize, limits: Limits) -> Option<Self> {
        let dir = tempfile::tempdir().unwrap();
        let ckpt = common::checkpoint(dir.path())?;
        let addr = common::start_service(&ckpt, capacity, limits).await;
        Some(Self { addr, client: reqwest::Client::new(), _dir: dir })
    }

    fn url(&self, path: &str) -> String {
        format!("http://{}{path}", self.addr)
    }

    async fn health(&self) -> Value {
        let answer = self.client.get(self.url("/v1/health")).send().await.unwrap();
        assert_eq!(answer.status(), StatusCode::OK);
        answer.json().await.unwrap()
    }

    async fn generate(&self, form: Form) -> reqwest::Response {
        self.client.post(self.url("/v1/generate")).multipart(form).send().await.unwrap()
    }
}

/// A form with `seconds` of speech and `fields`.
fn form(seconds: f64, fields: &[(&'static str, &str)]) -> Form {
    let audio = Part::bytes(common::wav(&common::speech_samples(seconds))).file_name("speech.wav");
    fields.iter().fold(Form::new().part("audio", audio), |f, &(k, v)| f.text(k, v.to_string()))
}

/// The status and the JSON error message of a failed answer.
async fn error(answer: reqwest::Response) -> (StatusCode, String) {
    let status = answer.status();
    let body: Value = answer.json().await.expect("errors are JSON");
    (status, body["error"].as_str().expect("an error message").to_string())
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn health_names_the_model_and_the_queue() {
    let Some(server) = Server::start(3, Limits::default()).await else { return };
    let health = server.health().await;
    assert_eq!(health["ok"], true);
    assert_eq!(health["model"], "ckpt");
    assert_eq!(health["variant"], "dsg");
    assert_eq!(health["encoder"], "acoustic");
    assert_eq!(health["queue"]["depth"], 0);
    assert_eq!(health["queue"]["capacity"], 3);
    let page = server.client.get(server.url("/")).send().await.unwrap().text().await.unwrap();
    assert!(page.contains("/viewer.js") && page.contains("upload"), "the viewer page");
    let config: Value =
        server.client.get(server.url("/config.json")).send().await.unwrap().json().await.unwrap();
    assert_eq!(config["steps"], generate::Settings::default().steps, "the form starts from generate's steps");
    let (status, message) = error(server.client.get(server.url("/etc/passwd")).send().await.unwrap()).await;
    assert_eq!((status, message.as_str()), (StatusCode::NOT_FOUND, "no such resource"));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn generates_a_bvh_as_long_as_the_speech_and_json_frames() {
    let Some(server) = Server::start(2, Limits::default()).await else { return };
    let answer = server.generate(form(4.0, &[("emotion", "happy"), ("steps", "4"), ("seed", "3")])).await;
    assert_eq!(answer.status(), StatusCode::OK);
    let bvh = motion::Bvh::parse(&answer.text().await.unwrap(), "answer", Default::default()).unwrap();
    assert_eq!(bvh.frames(), 240, "4 s at 60 fps");
    assert_eq!(bvh.skeleton.joints.len(), motion::zeggs::JOINT_COUNT);
    let fields = [("steps", "4"), ("seed", "3"), ("format", "json"), ("fps", "20"), ("smooth", "false")];
    let json: Value = server.generate(form(4.0, &fields)).await.json().await.unwrap();
    assert_eq!(json["frames"], 80);
    assert_eq!(json["fps"], 20.0);
    assert_eq!(json["joints"].as_array().unwrap().len(), 75);
    assert_eq!(json["motion"][79].as_array().unwrap().len(), bvh.skeleton.channel_count());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn a_full_queue_answers_503_with_retry_after_and_recovers() {
    let Some(server) = Server::start(2, Limits::default()).await else { return };
    let server = std::sync::Arc::new(server);
    let requests = (0..8).map(|_| {
        let server = server.clone();
        tokio::spawn(async move { server.generate(form(4.0, &[("steps", "100")])).await })
    });
    let requests: Vec<_> = requests.collect();
    let (mut done, mut refused) = (0, 0);
    for request in requests {
        let answer = request.await.unwrap();
        match answer.status() {
            StatusCode::OK => {
                motion::Bvh::parse(&answer.text().await.unwrap(), "answer", Default::default()).unwrap();
                done += 1;
            }
            StatusCode::SERVICE_UNAVAILABLE => {
                assert_eq!(answer.headers()["retry-after"], "1");
                assert!(error(answer).await.1.contains("queue is full"));
                refused += 1;
            }
            other => panic!("unexpected {other}"),
        }
    }
    assert_eq!(done + refused, 8);
    assert!(done >= 2 && refused >= 1, "{done} done, {refused} refused");
    assert_eq!(server.health().await["queue"]["depth"], 0);
    assert_eq!(server.generate(form(1.0, &[("steps", "2")])).await.status(), StatusCode::OK);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn bad_requests_get_the_right_status_and_a_message() {
    let limits = Limits { max_body_bytes: 1 << 20, max_seconds: 5.0, ..Limits::default() };
    let Some(server) = Server::start(2, limits).await else { return };
    let cases: Vec<(Form, StatusCode, &str)> = vec![
        (form(1.0, &[("emotion", "joyful")]), StatusCode::BAD_REQUEST, "joyful"),
        (form(1.0, &[("steps", "0")]), StatusCode::BAD_REQUEST, "steps"),
        (form(1.0, &[("steps", "many")]), StatusCode::BAD_REQUEST, "'many'"),
        (form(1.0, &[("sampler", "euler")]), StatusCode::BAD_REQUEST, "euler"),
        (form(1.0, &[("format", "mp4")]), StatusCode::BAD_REQUEST, "mp4"),
        (form(1.0, &[("colour", "red")]), StatusCode::BAD_REQUEST, "unknown field 'colour'"),
        (Form::new().text("emotion", "happy"), StatusCode::BAD_REQUEST, "no audio"),
        (
            Form::new().part("audio", Part::bytes(b"%PDF-1.4 not speech".to_vec())),
            StatusCode::BAD_REQUEST,
            "not a WAV or FLAC",
        ),
        (form(6.0, &[]), StatusCode::PAYLOAD_TOO_LARGE, "limit of 5.0 s"),
        (form(0.02, &[]), StatusCode::BAD_REQUEST, "too short"),
    ];
    for (form, status, needle) in cases {
        let (got, message) = error(server.generate(form).await).await;
        assert_eq!(got, status, "{message}");
        assert!(message.contains(needle), "'{message}' should mention '{needle}'");
    }
    // The field at fault is named as the client spelt it, never as a command-line flag.
    let fields = [
        (form(1.0, &[("eta", "2")]), "eta"),
        (form(1.0, &[("emotion", "joyful")]), "emotion"),
        (form(1.0, &[("intensity", "NaN")]), "intensity"),
        (form(1.0, &[("steps", "0")]), "steps"),
        (form(1.0, &[("sampler", "euler")]), "sampler"),
        // The test network never learnt the null speech, so speech guidance is refused.
        (form(1.0, &[("speech_guidance", "2")]), "speech_guidance"),
    ];
    for (form, field) in fields {
        let body: Value = server.generate(form).await.json().await.unwrap();
        assert_eq!(body["field"], field, "{body}");
        let message = body["error"].as_str().unwrap();
        assert!(message.starts_with(field) && !message.contains("--"), "{message}");
    }
    let garbage = server
        .client
        .post(server.url("/v1/generate"))
        .header("content-type", "multipart/form-data; boundary=xyz")
        .body("--xyz\r\nthis is not a part")
        .send()
        .await
        .unwrap();
    assert_eq!(error(garbage).await.0, StatusCode::BAD_REQUEST);
    let not_a_form =
        server.client.post(server.url("/v1/generate")).json(&serde_json::json!({"audio": 1})).send();
    let (status, message) = error(not_a_form.await.unwrap()).await;
    assert!(status.is_client_error() && message.contains("multipart"), "{status} {message}");
    let (status, body) = oversized(server.addr, 2 << 20).await;
    assert_eq!(status, 413, "{body}");
    assert!(body.contains("larger than this server's limit of 1048576 bytes"), "{body}");
    assert_eq!(server.health().await["ok"], true, "the server still answers");
}

/// Announces a multipart body of `bytes` bytes and waits for the answer before sending it (`Expect:
/// 100-continue`), as a careful client does: a server that refuses early answers without reading it.
async fn oversized(addr: SocketAddr, bytes: usize) -> (u16, String) {
    use tokio::io::AsyncWriteExt;
    let mut socket = tokio::net::TcpStream::connect(addr).await.unwrap();
    let head = format!(
        "POST /v1/generate HTTP/1.1\r\nHost: {addr}\r\nContent-Type: multipart/form-data; boundary=x\r\n\
         Content-Length: {bytes}\r\nExpect: 100-continue\r\nConnection: close\r\n\r\n"
    );
    socket.write_all(head.as_bytes()).await.unwrap();
    let answer = answer_of(&mut socket).await;
    let status = answer.split(' ').nth(1).unwrap().parse().unwrap();
    (status, answer)
}

/// Opens a raw upload that announces `content_length` bytes but sends only the start of an audio part.
async fn partial_upload(addr: SocketAddr, content_length: usize) -> tokio::net::TcpStream {
    use tokio::io::AsyncWriteExt;
    let mut socket = tokio::net::TcpStream::connect(addr).await.unwrap();
    let head = format!(
        "POST /v1/generate HTTP/1.1\r\nHost: {addr}\r\nContent-Type: multipart/form-data; boundary=x\r\n\
         Content-Length: {content_length}\r\nConnection: close\r\n\r\n--x\r\nContent-Disposition: form-data; name=\"audio\"\r\n\r\nRIFF"
    );
    socket.write_all(head.as_bytes()).await.unwrap();
    socket
}

/// Everything the server sends on `socket` until it closes (within 10 s).
async fn answer_of(socket: &mut tokio::net::TcpStream) -> String {
    use tokio::io::AsyncReadExt;
    let mut answer = String::new();
    let read = socket.read_to_string(&mut answer);
    tokio::time::timeout(std::time::Duration::from_secs(10), read).await.expect("an answer").unwrap();
    answer
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn a_stalled_upload_gets_408_and_holds_no_place_in_the_queue() {
    let limits = Limits { body_timeout: std::time::Duration::from_millis(800), ..Limits::default() };
    let Some(server) = Server::start(1, limits).await else { return };
    let mut socket = partial_upload(server.addr, 5000).await;
    let started = std::time::Instant::now();
    // The only place in the queue is free for others while the upload stalls.
    let answer = server.generate(form(1.0, &[("steps", "2")])).await;
    assert_eq!(answer.status(), StatusCode::OK);
    let answer = answer_of(&mut socket).await;
    assert!(started.elapsed() >= std::time::Duration::from_millis(700), "not before the limit");
    assert!(answer.starts_with("HTTP/1.1 408"), "{answer}");
    assert!(answer.contains(r#"{"error":"the request body did not arrive within 0.8 s"}"#), "{answer}");
}

/// Found by `fuzz/serve_http`: a body shorter than its Content-Length, then the client's side closed,
/// was answered 500 (multer calls a failed body stream a server error); it is a bad request.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
async fn a_body_cut_short_is_a_bad_request() {
    use tokio::io::AsyncWriteExt;
    let Some(server) = Server::start(1, Limits::default()).await else { return };
    let mut socket = partial_upload(server.addr, 210).await;
    socket.shutdown().await.unwrap();
    let answer = answer_of(&mut socket).await;
    assert!(answer.starts_with("HTTP/1.1 400"), "{answer}");
    assert!(answer.contains("reading the form"), "{answer}");
}
