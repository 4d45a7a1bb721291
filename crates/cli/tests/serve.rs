//! `ohgesture view` and `ohgesture serve` as a user starts them: the URL on stdout, the page and the
//! files served, nothing else reachable, and the refusals.
use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};

const MOTION: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\t\
    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Head\n\t{\n\t\t\
    OFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\n\
    MOTION\nFrames: 2\nFrame Time: 0.0333333\n0 90 0 0 0 0 10 0 0\n2 90 0 20 0 0 20 0 0\n";

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ohgesture"))
}

/// A plain HTTP/1.0 GET: (status code, body).
fn get(host: &str, path: &str) -> (u16, String) {
    let mut stream = TcpStream::connect(host).unwrap();
    write!(stream, "GET {path} HTTP/1.0\r\nHost: {host}\r\n\r\n").unwrap();
    let mut answer = String::new();
    stream.read_to_string(&mut answer).unwrap();
    let status = answer.split(' ').nth(1).unwrap().parse().unwrap();
    (status, answer.split_once("\r\n\r\n").map(|(_, body)| body.to_string()).unwrap_or_default())
}

/// Kills the server when the test ends, however it ends.
struct Server(Child);

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

#[test]
fn view_prints_the_url_and_serves_only_the_page_and_its_files() {
    let dir = tempfile::tempdir().unwrap();
    let motion = dir.path().join("out.bvh");
    std::fs::write(&motion, MOTION).unwrap();
    let mut child = bin()
        .arg("view")
        .arg(&motion)
        .args(["--emotion", "sad", "--json"])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let _server = Server(child);
    let mut line = String::new();
    BufReader::new(stdout).read_line(&mut line).unwrap();
    let url: serde_json::Value = serde_json::from_str(&line).unwrap();
    let url = url["url"].as_str().unwrap();
    let host = url.trim_start_matches("http://").trim_end_matches('/');
    assert!(host.starts_with("127.0.0.1:"), "{url}");
    let (status, page) = get(host, "/");
    assert_eq!(status, 200);
    assert!(page.contains("viewer.js"));
    assert_eq!(get(host, "/files/motion.bvh"), (200, MOTION.to_string()));
    let (_, config) = get(host, "/config.json");
    let config: serde_json::Value = serde_json::from_str(&config).unwrap();
    assert_eq!((config["emotion"].as_str(), config["compare"].is_null()), (Some("sad"), true));
    assert_eq!(get(host, "/vendor/three/three.module.js").0, 200);
    for path in ["/files/compare.bvh", "/files/../../etc/passwd", "/out.bvh", "/files/speech"] {
        assert_eq!(get(host, path).0, 404, "{path}");
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn refusals_are_clear() {
    let dir = tempfile::tempdir().unwrap();
    let motion = dir.path().join("out.bvh");
    std::fs::write(&motion, MOTION).unwrap();
    let public = bin().arg("view").arg(&motion).args(["--addr", "0.0.0.0:0"]).output().unwrap();
    assert!(!public.status.success());
    assert!(String::from_utf8_lossy(&public.stderr).contains("--public"), "{public:?}");
    let broken = dir.path().join("broken.bvh");
    std::fs::write(&broken, "HIERARCHY\nROOT Hips\n{").unwrap();
    let run = bin().arg("view").arg(&broken).output().unwrap();
    assert!(String::from_utf8_lossy(&run.stderr).contains("broken.bvh"), "{run:?}");
    for flag in ["--stream-idle-s", "--stream-timeout-s", "--body-timeout-s", "--timeout-s"] {
        let run = bin().args(["serve", "--checkpoint", "missing/", flag, "0"]).output().unwrap();
        let stderr = String::from_utf8_lossy(&run.stderr);
        assert!(!run.status.success() && stderr.contains(flag) && stderr.contains("positive"), "{stderr}");
    }
    let (Some(ckpt), Some(mean)) = (
        fileio::fixture("golden/dsg_random_init_state_dict.pt"),
        fileio::fixture("zeggs/dsg_zeggs_mean_1141.npz"),
    ) else {
        return;
    };
    let run = bin().arg("serve").arg("--checkpoint").arg(&ckpt).arg("--stats").arg(&mean).output().unwrap();
    assert!(String::from_utf8_lossy(&run.stderr).contains("--wavlm"), "{run:?}");
}
