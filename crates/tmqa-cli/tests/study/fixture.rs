//! A study to serve in tests: a playlist file built in code, tiny videos made by ffmpeg, a
//! config; the server as a child process; a participant simulated over the HTTP API.

use std::collections::HashMap;
use std::io::{BufRead, BufReader};
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::time::Duration;

use crate::common;
use serde_json::{json, Value};
use tmqa_study::{
    Playlist, PlaylistFile, TrainingPair, Trial, TrialKind, VideoSpec, PLAYLIST_FORMAT,
    PLAYLIST_FORMAT_VERSION,
};

pub struct Fixture {
    pub dir: tempfile::TempDir,
    pub file: PlaylistFile,
}

/// The turntable size and frame rate of paper section 4.2, one second long.
const VIDEO: VideoSpec = VideoSpec {
    width: tmqa_conditions::contract::RENDER_WIDTH,
    height: tmqa_conditions::contract::RENDER_HEIGHT,
    fps: tmqa_conditions::viewing::VIDEO_FPS,
    seconds: 1.0,
    bitrate_kbps: 500,
};

impl Fixture {
    /// `playlists` playlists of 33 trials (29 stimuli, a poor and a high golden unit, a
    /// repeated one shown twice) and 5 training pairs; `config` is the study's TOML.
    pub fn new(playlists: usize, config: &str) -> Fixture {
        let dir = tempfile::tempdir().unwrap();
        let trial = |p: usize, i: usize| {
            let (kind, stimulus) = match i {
                29 => (TrialKind::GuPoor, format!("m_p{p}_poor")),
                30 => (TrialKind::GuHigh, format!("m_p{p}_high")),
                31 | 32 => (TrialKind::GuRepeat, format!("m_p{p}_repeat")),
                _ => (TrialKind::Stimulus, format!("m_p{p}_s{i:02}")),
            };
            Trial {
                trial: format!("t{i:02}"),
                stimulus_video: format!("m/{stimulus}.mp4"),
                stimulus,
                source: "m".into(),
                kind,
                reference_video: "m/reference.mp4".into(),
                pseudo_mos: 1.0 + (i % 5) as f64,
            }
        };
        let training: Vec<TrainingPair> = (0..5)
            .map(|i| TrainingPair {
                stimulus: format!("train_{i}"),
                reference_video: "train/reference.mp4".into(),
                stimulus_video: format!("train/train_{i}.mp4"),
                expected: 5 - i as u8,
            })
            .collect();
        let playlists: Vec<Playlist> = (0..playlists)
            .map(|p| Playlist {
                id: format!("p{p:03}"),
                trials: (0..33).map(|i| trial(p, i)).collect(),
            })
            .collect();
        let mut videos: Vec<String> = training
            .iter()
            .flat_map(|t| [t.reference_video.clone(), t.stimulus_video.clone()])
            .chain(playlists.iter().flat_map(|p| {
                p.trials
                    .iter()
                    .flat_map(|t| [t.reference_video.clone(), t.stimulus_video.clone()])
            }))
            .collect();
        videos.sort();
        videos.dedup();
        let file = PlaylistFile {
            format: PLAYLIST_FORMAT.into(),
            version: PLAYLIST_FORMAT_VERSION,
            video: VIDEO,
            training,
            playlists,
            videos,
        };
        file.validate().unwrap();

        // Two encodings (a sharp reference, a blurred stimulus), copied to every listed path.
        let encode = |name: &str, filter: &str| {
            let path = dir.path().join(name);
            encode_video(&path, VIDEO.seconds, filter);
            path
        };
        let sharp = encode("sharp.mp4", "null");
        let blurred = encode("blurred.mp4", "boxblur=6");
        for video in &file.videos {
            let path = dir.path().join("videos").join(video);
            std::fs::create_dir_all(path.parent().unwrap()).unwrap();
            std::fs::copy(
                if video.ends_with("reference.mp4") {
                    &sharp
                } else {
                    &blurred
                },
                path,
            )
            .unwrap();
        }
        // A file in the videos folder that the study does not list: it must not be served.
        std::fs::write(dir.path().join("videos/secret.txt"), "not a study video").unwrap();
        std::fs::write(
            dir.path().join("playlists.json"),
            serde_json::to_string_pretty(&file).unwrap(),
        )
        .unwrap();
        std::fs::write(dir.path().join("study.toml"), config).unwrap();
        Fixture { dir, file }
    }

    pub fn videos(&self) -> PathBuf {
        self.dir.path().join("videos")
    }

    /// Rewrites the playlist file (after a test changed `file`, bypassing validation).
    pub fn write_playlists(&self, file: &PlaylistFile) {
        std::fs::write(
            self.dir.path().join("playlists.json"),
            serde_json::to_string_pretty(file).unwrap(),
        )
        .unwrap();
    }

    fn serve_command(&self) -> Command {
        let mut command = common::command(&["study", "serve"]);
        let path = |name: &str| self.dir.path().join(name);
        command
            .arg(path("playlists.json"))
            .arg("--videos")
            .arg(self.videos())
            .arg("--db")
            .arg(path("study.sqlite"))
            .arg("--config")
            .arg(path("study.toml"))
            .args(["--port", "0"]);
        command
    }

    /// Runs `tmqa study serve` expecting it to stop by itself (a refused start).
    pub fn run_serve(&self, extra: &[&str]) -> Output {
        self.serve_command().args(extra).output().unwrap()
    }

    pub fn run_export(&self, args: &[&str]) -> Output {
        common::command(&["study", "export"])
            .args(args)
            .output()
            .unwrap()
    }

    /// `tmqa study export` of the completed participants, as rows by column name.
    pub fn export(&self) -> Vec<HashMap<String, String>> {
        self.export_with(&[])
    }

    /// `tmqa study export --all`: every stored rating.
    pub fn export_all(&self) -> Vec<HashMap<String, String>> {
        self.export_with(&["--all"])
    }

    fn export_with(&self, extra: &[&str]) -> Vec<HashMap<String, String>> {
        let output = self.dir.path().join("ratings.csv");
        let db = self.dir.path().join("study.sqlite");
        let mut args = vec!["--db", db.to_str().unwrap(), "-o", output.to_str().unwrap()];
        args.extend(extra);
        let result = self.run_export(&args);
        assert!(
            result.status.success(),
            "{}",
            String::from_utf8_lossy(&result.stderr)
        );
        let text = std::fs::read_to_string(&output).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header, tmqa_study::RATINGS_COLUMNS);
        lines
            .map(|line| {
                header
                    .iter()
                    .map(|h| h.to_string())
                    .zip(line.split(',').map(String::from))
                    .collect()
            })
            .collect()
    }
}

/// Encodes a test pattern of `seconds` at the paper's video size and frame rate.
pub fn encode_video(path: &std::path::Path, seconds: f64, filter: &str) {
    let status = Command::new("ffmpeg")
        .args(["-loglevel", "error", "-y", "-f", "lavfi", "-i"])
        .arg(format!(
            "testsrc=size={}x{}:rate={}:duration={seconds}",
            VIDEO.width, VIDEO.height, VIDEO.fps
        ))
        .args([
            "-vf", filter, "-c:v", "libx264", "-pix_fmt", "yuv420p", "-b:v", "500k",
        ])
        .arg(path)
        .status()
        .expect("ffmpeg runs (bash scripts/system-deps installs it)");
    assert!(status.success());
}

/// `tmqa study serve` running as a child process on a free port.
pub struct Server {
    child: Child,
    pub url: String,
    pub admin_token: String,
    stderr: PathBuf,
}

impl Server {
    pub fn start(fixture: &Fixture) -> Server {
        let stderr = fixture.dir.path().join(format!(
            "server-{}.log",
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .unwrap()
                .as_nanos()
        ));
        let mut child = fixture
            .serve_command()
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&stderr).unwrap())
            .spawn()
            .unwrap();
        let mut lines = BufReader::new(child.stdout.take().unwrap()).lines();
        let (mut url, mut admin_token) = (None, None);
        while url.is_none() {
            let Some(line) = lines.next() else {
                panic!(
                    "the server stopped: {}",
                    std::fs::read_to_string(&stderr).unwrap()
                );
            };
            let line = line.unwrap();
            if let Some(rest) = line.strip_prefix("admin page: ") {
                admin_token = rest.split_once('#').map(|(_, token)| token.to_string());
            }
            url = line.strip_prefix("listening on ").map(String::from);
        }
        // Keep reading so the server never blocks on a full pipe.
        std::thread::spawn(move || lines.for_each(drop));
        Server {
            child,
            url: url.unwrap(),
            admin_token: admin_token.expect("the admin token is printed"),
            stderr,
        }
    }

    pub fn client(&self) -> Client {
        let config = ureq::Agent::config_builder()
            .http_status_as_error(false)
            .timeout_global(Some(Duration::from_secs(60)))
            .build();
        Client {
            agent: config.into(),
            base: self.url.clone(),
        }
    }

    pub fn stderr(&self) -> String {
        std::fs::read_to_string(&self.stderr).unwrap()
    }

    /// SIGKILL: no shutdown, no flush, like a crash.
    pub fn kill_9(&mut self) {
        self.child.kill().unwrap();
        self.child.wait().unwrap();
    }

    /// SIGTERM, as a service manager stops it: how long the server took to exit, and its status.
    pub fn terminate(&mut self) -> (Duration, std::process::ExitStatus) {
        let sent = std::time::Instant::now();
        let status = Command::new("kill")
            .args(["-TERM", &self.child.id().to_string()])
            .status()
            .unwrap();
        assert!(status.success());
        let exit = self.child.wait().unwrap();
        (sent.elapsed(), exit)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// What the page measures on a 1920 x 1080 screen at 100%, in full screen: the checks pass.
pub fn device_ok() -> Value {
    json!({"screen_width": 1920, "screen_height": 1080, "device_pixel_ratio": 1.0,
           "window_outer_width": 1920, "window_inner_width": 1920,
           "video_css_width": VIDEO.width, "video_css_height": VIDEO.height,
           "layout_css_width": 1340, "layout_css_height": 680,
           "fullscreen": true, "user_agent": "test"})
}

/// How long the page takes over a training pair: both videos, then the scale.
fn training_pair_time(state: &Value) -> Duration {
    Duration::from_secs_f64(
        state["play_seconds"].as_f64().unwrap() + state["training_scale_seconds"].as_f64().unwrap(),
    )
}

#[derive(Clone)]
pub struct Client {
    agent: ureq::Agent,
    base: String,
}

fn answer(
    response: Result<ureq::http::Response<ureq::Body>, ureq::Error>,
) -> Result<(u16, Value), String> {
    let mut response = response.map_err(|e| e.to_string())?;
    let status = response.status().as_u16();
    // Videos come back as bytes, everything else as JSON.
    let bytes = response
        .body_mut()
        .with_config()
        .limit(64 << 20)
        .read_to_vec()
        .map_err(|e| e.to_string())?;
    Ok((
        status,
        serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    ))
}

impl Client {
    fn try_get(&self, path: &str, header: Option<(&str, &str)>) -> Result<(u16, Value), String> {
        let mut request = self.agent.get(format!("{}{path}", self.base));
        if let Some((name, value)) = header {
            request = request.header(name, value);
        }
        answer(request.call())
    }

    fn try_post(
        &self,
        path: &str,
        token: Option<&str>,
        body: &str,
    ) -> Result<(u16, Value), String> {
        let mut request = self
            .agent
            .post(format!("{}{path}", self.base))
            .header("content-type", "application/json");
        if let Some(token) = token {
            request = request.header("x-session", token);
        }
        answer(request.send(body))
    }

    pub fn get(&self, path: &str, token: Option<&str>) -> (u16, Value) {
        self.try_get(path, token.map(|t| ("x-session", t))).unwrap()
    }

    pub fn get_admin(&self, path: &str, admin_token: &str) -> (u16, Value) {
        self.try_get(path, Some(("x-admin-token", admin_token)))
            .unwrap()
    }

    pub fn post_admin(&self, path: &str, admin_token: &str, body: &Value) -> (u16, Value) {
        let request = self
            .agent
            .post(format!("{}{path}", self.base))
            .header("content-type", "application/json")
            .header("x-admin-token", admin_token);
        answer(request.send(body.to_string())).unwrap()
    }

    pub fn post(&self, path: &str, token: Option<&str>, body: &Value) -> (u16, Value) {
        self.post_text(path, token, &body.to_string())
    }

    pub fn post_text(&self, path: &str, token: Option<&str>, body: &str) -> (u16, Value) {
        self.try_post(path, token, body).unwrap()
    }

    /// A consenting participant's new session token.
    pub fn new_session(&self, participant: &str) -> String {
        let (status, body) = self.post(
            "/api/session",
            None,
            &json!({"participant": participant, "consent": true}),
        );
        assert_eq!(status, 200, "{body}");
        body["token"].as_str().unwrap().to_string()
    }

    /// Passes the device checks and watches the training; returns the session's state.
    pub fn pass_checks_and_training(&self, token: &str, training: usize) -> Value {
        let (status, checked) = self.post("/api/checks", Some(token), &device_ok());
        assert_eq!(
            (status, &checked["passed"]),
            (200, &json!(true)),
            "{checked}"
        );
        for pair in 0..training {
            std::thread::sleep(training_pair_time(&checked["state"]));
            assert_eq!(
                self.post("/api/training", Some(token), &json!({"pair": pair}))
                    .0,
                200
            );
        }
        let (_, state) = self.get("/api/state", Some(token));
        assert_eq!(state["stage"], "test");
        state
    }

    /// Takes a participant from wherever their session is to the completion code, recording
    /// each acknowledged rating and telling `on_rating` each rating request's latency; stops
    /// at the first failed request (the server gone) with its error.
    pub fn run_participant(
        &self,
        participant: &str,
        token: &str,
        training: usize,
        acknowledged: &mut HashMap<String, i64>,
        on_rating: &mut dyn FnMut(Duration),
    ) -> Result<(), String> {
        let ok = |result: Result<(u16, Value), String>| match result {
            Ok((200, body)) => Ok(body),
            Ok((status, body)) => Err(format!("{status} {body}")),
            Err(e) => Err(e),
        };
        let mut state = ok(self.try_get("/api/state", Some(("x-session", token))))?;
        if state["stage"] == "checks" {
            state = ok(self.try_post("/api/checks", Some(token), &device_ok().to_string()))?
                ["state"]
                .clone();
        }
        let seen = state["training_seen"].as_u64().unwrap() as usize;
        for pair in seen..training {
            std::thread::sleep(training_pair_time(&state));
            ok(self.try_post(
                "/api/training",
                Some(token),
                &json!({"pair": pair}).to_string(),
            ))?;
        }
        let play = Duration::from_secs_f64(state["play_seconds"].as_f64().unwrap());
        let played_ms = play.as_millis() as u64;
        let trials = state["trials"].as_array().unwrap();
        for trial in &trials[state["rated"].as_u64().unwrap() as usize..] {
            let id = trial["trial"].as_str().unwrap();
            ok(self.try_post(
                "/api/trial/start",
                Some(token),
                &json!({"trial": id}).to_string(),
            ))?;
            std::thread::sleep(play);
            let score = score_of(participant, id);
            let body = json!({"trial": id, "score": score, "reference_played_ms": played_ms, "stimulus_played_ms": played_ms});
            let sent = std::time::Instant::now();
            let answer = ok(self.try_post("/api/rating", Some(token), &body.to_string()))?;
            acknowledged.insert(id.to_string(), score);
            on_rating(sent.elapsed());
            if answer["completion_code"].is_string() {
                return Ok(());
            }
        }
        Err(format!(
            "{participant}: no completion code after the last pair"
        ))
    }
}

/// A simulated participant's score of a trial: fixed by the two names, spread over 1..5.
pub fn score_of(participant: &str, trial: &str) -> i64 {
    let hash = format!("{participant}/{trial}")
        .bytes()
        .fold(0u64, |h, b| h.wrapping_mul(31).wrapping_add(u64::from(b)));
    (hash % 5) as i64 + 1
}
