//! The HTTP side of the platform: routes, request validation, bounds on bodies and rates,
//! and the log of refused requests. Every handler that reads or writes the database runs on
//! a blocking thread holding the one connection, so each request's checks and its write see
//! the same state.

use std::collections::{HashMap, HashSet};
use std::net::SocketAddr;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::Instant;

use axum::body::{to_bytes, Body, Bytes};
use axum::extract::{ConnectInfo, Path as UrlPath, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use serde::Deserialize;
use serde_json::{json, Value};
use tmqa_study::{PlaylistFile, Trial};

use crate::clock::now_ms;
use crate::config::StudyConfig;
use crate::order::{fnv1a, trial_order};
use crate::store::{NewRating, Session, Store};
use crate::ServerError;

const INDEX_HTML: &str = include_str!("web/index.html");
const APP_JS: &str = include_str!("web/app.js");
const ADMIN_HTML: &str = include_str!("web/admin.html");
const ADMIN_JS: &str = include_str!("web/admin.js");
const STYLE_CSS: &str = include_str!("web/style.css");

/// The header carrying a participant's session token.
const SESSION_HEADER: &str = "x-session";
/// The header carrying the admin token.
const ADMIN_HEADER: &str = "x-admin-token";

/// A study ready to serve: its playlist file, settings and videos folder, checked.
pub struct Study {
    file: PlaylistFile,
    config: StudyConfig,
    videos_dir: PathBuf,
    videos: HashSet<String>,
    fingerprint: String,
}

impl Study {
    /// Checks that every video the playlist file lists is a file in `videos_dir`.
    pub fn new(
        file: PlaylistFile,
        config: StudyConfig,
        videos_dir: &Path,
    ) -> Result<Study, ServerError> {
        if file.playlists.is_empty() {
            return Err(ServerError::Input(
                "the playlist file has no playlists".into(),
            ));
        }
        for video in &file.videos {
            if !videos_dir.join(video).is_file() {
                return Err(ServerError::Input(format!(
                    "{}: video {video} is listed but missing",
                    videos_dir.display()
                )));
            }
        }
        // A rating sooner than play_seconds after its start is refused, so with videos
        // shorter than that no rating could ever be accepted.
        if config.timings.play_seconds > file.video.seconds {
            return Err(ServerError::Input(format!(
                "the config's play_seconds {} is longer than the videos ({} s in the playlist file)",
                config.timings.play_seconds, file.video.seconds
            )));
        }
        let fingerprint = format!(
            "{:016x}",
            fnv1a(
                serde_json::to_string(&file)
                    .expect("a playlist file serialises")
                    .as_bytes()
            )
        );
        Ok(Study {
            videos: file.videos.iter().cloned().collect(),
            file,
            config,
            videos_dir: videos_dir.to_path_buf(),
            fingerprint,
        })
    }

    fn playlist(&self, id: &str) -> Option<&[Trial]> {
        self.file
            .playlists
            .iter()
            .find(|p| p.id == id)
            .map(|p| p.trials.as_slice())
    }
}

/// Where the server listens and the admin token it made, for the caller to print.
pub struct Listening {
    pub address: SocketAddr,
    pub admin_token: String,
}

/// Serves the study until Ctrl-C or SIGTERM, on a listener bound to `address` (port 0 picks
/// a free port). `on_listening` is called once the port is open.
pub fn serve(
    study: Study,
    db: &Path,
    address: SocketAddr,
    on_listening: impl FnOnce(&Listening),
) -> Result<(), ServerError> {
    let store = Store::open(db, &study.fingerprint)?;
    let tokens: HashSet<String> = store.tokens()?.into_iter().collect();
    let app = Arc::new(App {
        admin_token: random_hex(16)?,
        study,
        store: Mutex::new(store),
        tokens: Mutex::new(tokens),
        limiter: RateLimiter::new(),
        rate_limited: AtomicU64::new(0),
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(address).await?;
        on_listening(&Listening {
            address: listener.local_addr()?,
            admin_token: app.admin_token.clone(),
        });
        let router = router(app);
        axum::serve(
            listener,
            router.into_make_service_with_connect_info::<SocketAddr>(),
        )
        .with_graceful_shutdown(shutdown_signal())
        .await?;
        Ok(())
    })
}

async fn shutdown_signal() {
    let mut terminate = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
        .expect("SIGTERM handler");
    tokio::select! {
        _ = tokio::signal::ctrl_c() => {}
        _ = terminate.recv() => {}
    }
}

struct App {
    study: Study,
    store: Mutex<Store>,
    /// The live session tokens: requests with one are rate-limited per session, others per address.
    tokens: Mutex<HashSet<String>>,
    admin_token: String,
    limiter: RateLimiter,
    rate_limited: AtomicU64,
}

impl App {
    fn store(&self) -> MutexGuard<'_, Store> {
        self.store
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }
}

fn router(app: Arc<App>) -> Router {
    Router::new()
        .route(
            "/",
            get(|| async { page(INDEX_HTML, "text/html; charset=utf-8") }),
        )
        .route(
            "/app.js",
            get(|| async { page(APP_JS, "text/javascript; charset=utf-8") }),
        )
        .route(
            "/style.css",
            get(|| async { page(STYLE_CSS, "text/css; charset=utf-8") }),
        )
        .route(
            "/admin",
            get(|| async { page(ADMIN_HTML, "text/html; charset=utf-8") }),
        )
        .route(
            "/admin.js",
            get(|| async { page(ADMIN_JS, "text/javascript; charset=utf-8") }),
        )
        .route("/videos/{*path}", get(video))
        .route("/api/session", post(|s, c, r| api(s, c, r, create_session)))
        .route("/api/state", get(|s, c, r| api(s, c, r, state)))
        .route("/api/checks", post(|s, c, r| api(s, c, r, checks)))
        .route("/api/training", post(|s, c, r| api(s, c, r, training)))
        .route(
            "/api/trial/start",
            post(|s, c, r| api(s, c, r, start_trial)),
        )
        .route("/api/rating", post(|s, c, r| api(s, c, r, rating)))
        .route(
            "/api/admin/progress",
            get(|s, c, r| api(s, c, r, admin_progress)),
        )
        .layer(middleware::from_fn_with_state(app.clone(), bound_rate))
        .with_state(app)
}

fn page(text: &'static str, content_type: &'static str) -> Response {
    ([(header::CONTENT_TYPE, content_type)], text).into_response()
}

/// Per-minute request counts by key, reset each minute.
struct RateLimiter {
    started: Instant,
    window: Mutex<(u64, HashMap<String, u32>)>,
}

impl RateLimiter {
    fn new() -> Self {
        RateLimiter {
            started: Instant::now(),
            window: Mutex::new((0, HashMap::new())),
        }
    }

    /// The key's request count in this minute, this request included.
    fn count(&self, key: &str) -> u32 {
        let minute = self.started.elapsed().as_secs() / 60;
        let mut window = self
            .window
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner());
        if window.0 != minute {
            *window = (minute, HashMap::new());
        }
        let count = window.1.entry(key.to_string()).or_insert(0);
        *count = count.saturating_add(1);
        *count
    }
}

/// Rate bound and security headers for every request.
async fn bound_rate(
    State(app): State<Arc<App>>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    request: Request,
    next: Next,
) -> Response {
    let presented = request
        .headers()
        .get(SESSION_HEADER)
        .and_then(|v| v.to_str().ok());
    let session = presented.filter(|token| {
        app.tokens
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .contains(*token)
    });
    let limits = &app.study.config.limits;
    let (key, limit) = match session {
        Some(token) => (
            format!("session {token}"),
            limits.requests_per_minute_per_session,
        ),
        None => (
            format!("address {}", peer.ip()),
            limits.requests_per_minute_per_address,
        ),
    };
    let count = app.limiter.count(&key);
    if count > limit {
        app.rate_limited.fetch_add(1, Ordering::Relaxed);
        // One line per key and minute: logging every refused request would let a flood fill the log.
        if count == limit + 1 {
            eprintln!(
                "refused: {} {} over {limit} requests a minute from {key}",
                peer.ip(),
                request.uri().path()
            );
        }
        return (
            StatusCode::TOO_MANY_REQUESTS,
            axum::Json(json!({"error": "too many requests, wait a minute"})),
        )
            .into_response();
    }
    let is_api = request.uri().path().starts_with("/api/");
    let mut response = next.run(request).await;
    let headers = response.headers_mut();
    headers.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static("default-src 'self'; media-src 'self' blob:; img-src 'self' data:; frame-ancestors 'none'"),
    );
    headers.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    headers.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    if is_api {
        headers.insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    }
    response
}

/// Serves a video only if the playlist file lists it: no other file can be reached.
async fn video(
    State(app): State<Arc<App>>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    UrlPath(path): UrlPath<String>,
) -> Response {
    if !app.study.videos.contains(&path) {
        let failure = Failure::refused(
            StatusCode::NOT_FOUND,
            None,
            format!("video {path:?} is not one of the study's"),
        );
        let app = app.clone();
        return tokio::task::spawn_blocking(move || {
            respond(&app.store(), peer, "/videos", Err(failure))
        })
        .await
        .unwrap_or_else(|_| StatusCode::INTERNAL_SERVER_ERROR.into_response());
    }
    let opened = async {
        let file = tokio::fs::File::open(app.study.videos_dir.join(&path)).await?;
        let length = file.metadata().await?.len();
        Ok::<_, std::io::Error>((file, length))
    };
    match opened.await {
        Ok((file, length)) => (
            [
                (header::CONTENT_TYPE, "video/mp4".to_string()),
                (header::CONTENT_LENGTH, length.to_string()),
                (header::CACHE_CONTROL, "private, max-age=3600".to_string()),
            ],
            Body::from_stream(tokio_util::io::ReaderStream::new(file)),
        )
            .into_response(),
        Err(e) => {
            eprintln!("error: video {path}: {e}");
            StatusCode::INTERNAL_SERVER_ERROR.into_response()
        }
    }
}

/// Why a request was not carried out.
enum Failure {
    /// The request broke a rule: answered with `status` and logged as a refusal.
    Refused {
        status: StatusCode,
        participant: Option<String>,
        reason: String,
    },
    /// The server failed (the database): answered 500.
    Internal(ServerError),
}

impl Failure {
    fn refused(
        status: StatusCode,
        participant: Option<&Session>,
        reason: impl Into<String>,
    ) -> Failure {
        Failure::Refused {
            status,
            participant: participant.map(|s| s.participant.clone()),
            reason: reason.into(),
        }
    }
}

impl From<ServerError> for Failure {
    fn from(error: ServerError) -> Self {
        Failure::Internal(error)
    }
}

/// What an API handler sees: the request's headers and body, the database, the clock.
struct Call<'a> {
    app: &'a App,
    store: &'a mut Store,
    headers: &'a HeaderMap,
    body: &'a Bytes,
    now_ms: i64,
}

impl Call<'_> {
    fn session(&self) -> Result<Session, Failure> {
        let token = self
            .headers
            .get(SESSION_HEADER)
            .and_then(|v| v.to_str().ok());
        let Some(token) = token else {
            return Err(Failure::refused(
                StatusCode::UNAUTHORIZED,
                None,
                "no session token",
            ));
        };
        self.store.session(token)?.ok_or_else(|| {
            Failure::refused(StatusCode::UNAUTHORIZED, None, "unknown session token")
        })
    }

    fn parse<T: serde::de::DeserializeOwned>(
        &self,
        session: Option<&Session>,
    ) -> Result<T, Failure> {
        serde_json::from_slice(self.body).map_err(|e| {
            Failure::refused(
                StatusCode::BAD_REQUEST,
                session,
                format!("malformed request body: {e}"),
            )
        })
    }
}

type Handler = fn(&mut Call) -> Result<Value, Failure>;

/// Runs an API handler on a blocking thread with the database, after bounding its body.
async fn api(
    State(app): State<Arc<App>>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    request: Request,
    handler: Handler,
) -> Response {
    let route = request.uri().path().to_string();
    let (parts, body) = request.into_parts();
    let body = to_bytes(Body::new(body), app.study.config.limits.max_body_bytes).await;
    tokio::task::spawn_blocking(move || {
        let mut store = app.store();
        let result = match &body {
            Ok(body) => {
                let mut call = Call {
                    app: &app,
                    store: &mut store,
                    headers: &parts.headers,
                    body,
                    now_ms: now_ms(),
                };
                handler(&mut call)
            }
            Err(_) => Err(Failure::refused(
                StatusCode::PAYLOAD_TOO_LARGE,
                None,
                format!(
                    "request body over {} bytes",
                    app.study.config.limits.max_body_bytes
                ),
            )),
        };
        respond(&store, peer, &route, result)
    })
    .await
    .unwrap_or_else(|_| StatusCode::INTERNAL_SERVER_ERROR.into_response())
}

fn respond(
    store: &Store,
    peer: SocketAddr,
    route: &str,
    result: Result<Value, Failure>,
) -> Response {
    match result {
        Ok(value) => axum::Json(value).into_response(),
        Err(Failure::Refused {
            status,
            participant,
            reason,
        }) => {
            eprintln!(
                "refused: {} {route} {}: {reason}",
                peer.ip(),
                participant.as_deref().unwrap_or("-")
            );
            if let Err(e) = store.log_refusal(
                &peer.ip().to_string(),
                route,
                participant.as_deref(),
                &reason,
                now_ms(),
            ) {
                eprintln!("error: {e}");
            }
            (status, axum::Json(json!({ "error": reason }))).into_response()
        }
        Err(Failure::Internal(e)) => {
            eprintln!("error: {route}: {e}");
            (
                StatusCode::INTERNAL_SERVER_ERROR,
                axum::Json(json!({"error": "internal error"})),
            )
                .into_response()
        }
    }
}

fn random_hex(bytes: usize) -> Result<String, ServerError> {
    let mut buffer = vec![0u8; bytes];
    getrandom::fill(&mut buffer)
        .map_err(|e| ServerError::Io(std::io::Error::other(e.to_string())))?;
    Ok(buffer.iter().map(|b| format!("{b:02x}")).collect())
}

/// A recruiting service's participant id: short, and safe to show and to put in a CSV.
fn valid_participant_id(id: &str) -> bool {
    (1..=64).contains(&id.len())
        && id
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"-_.".contains(&b))
}

fn create_session(call: &mut Call) -> Result<Value, Failure> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Arrival {
        participant: String,
        consent: bool,
    }
    let arrival: Arrival = call.parse(None)?;
    if !valid_participant_id(&arrival.participant) {
        return Err(Failure::refused(
            StatusCode::UNPROCESSABLE_ENTITY,
            None,
            "participant id must be 1-64 letters, digits, '-', '_' or '.'",
        ));
    }
    if !arrival.consent {
        return Err(Failure::refused(
            StatusCode::UNPROCESSABLE_ENTITY,
            None,
            "consent not given",
        ));
    }
    let token = random_hex(16)?;
    match call
        .store
        .create_session(&arrival.participant, &token, call.now_ms)?
    {
        Some(_) => {
            call.app
                .tokens
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .insert(token.clone());
            Ok(json!({ "token": token }))
        }
        None => Err(Failure::Refused {
            status: StatusCode::CONFLICT,
            participant: Some(arrival.participant),
            reason: "this participant id already has a session (in another browser?)".into(),
        }),
    }
}

/// The participant's own session: stage, what to show, where they are.
fn state(call: &mut Call) -> Result<Value, Failure> {
    let session = call.session()?;
    Ok(session_state(call.app, &session, None))
}

fn session_state(app: &App, session: &Session, full: Option<bool>) -> Value {
    let study = &app.study;
    let config = &study.config;
    let video_url = |path: &str| format!("/videos/{path}");
    let trials: Vec<Value> = session
        .playlist
        .as_deref()
        .and_then(|id| study.playlist(id))
        .map(|trials| {
            session
                .trial_order
                .iter()
                .filter_map(|id| trials.iter().find(|t| &t.trial == id))
                .map(|t| json!({"trial": t.trial, "reference": video_url(&t.reference_video), "stimulus": video_url(&t.stimulus_video)}))
                .collect()
        })
        .unwrap_or_default();
    let stage = if full == Some(true) {
        "full"
    } else if session.playlist.is_none() {
        "checks"
    } else if session.completion_code.is_some() {
        "done"
    } else if session.training_seen < study.file.training.len() {
        "training"
    } else {
        "test"
    };
    let training: Vec<Value> = study
        .file
        .training
        .iter()
        .map(|t| json!({"reference": video_url(&t.reference_video), "stimulus": video_url(&t.stimulus_video), "expected": t.expected}))
        .collect();
    json!({
        "participant": session.participant,
        "stage": stage,
        "labels": config.scale.labels,
        "play_seconds": config.timings.play_seconds,
        "training_scale_seconds": config.timings.training_scale_seconds,
        "checks": config.checks,
        "video": {"width": study.file.video.width, "height": study.file.video.height},
        "training": training,
        "training_seen": session.training_seen,
        "trials": trials,
        "rated": session.rated,
        "completion_code": session.completion_code,
    })
}

/// The device checks (paper section 4.3); a device that passes gets a playlist.
fn checks(call: &mut Call) -> Result<Value, Failure> {
    #[derive(Deserialize, serde::Serialize)]
    #[serde(deny_unknown_fields)]
    struct Device {
        screen_width: u32,
        screen_height: u32,
        device_pixel_ratio: f64,
        fullscreen: bool,
        #[serde(default)]
        user_agent: String,
    }
    let session = call.session()?;
    if session.playlist.is_some() {
        return Ok(
            json!({"passed": true, "reasons": [], "state": session_state(call.app, &session, None)}),
        );
    }
    let device: Device = call.parse(Some(&session))?;
    let device_json = serde_json::to_string(&device).expect("device facts serialise");
    let checks = &call.app.study.config.checks;
    let mut reasons = Vec::new();
    if device.screen_width < checks.min_screen_width
        || device.screen_height < checks.min_screen_height
    {
        reasons.push(format!(
            "screen {} x {} is smaller than the {} x {} this study needs",
            device.screen_width,
            device.screen_height,
            checks.min_screen_width,
            checks.min_screen_height
        ));
    }
    if checks.require_zoom_100 && (device.device_pixel_ratio - 1.0).abs() > 0.01 {
        reasons.push(format!(
            "page zoom is {:.0}%, it must be 100%",
            device.device_pixel_ratio * 100.0
        ));
    }
    if checks.require_fullscreen && !device.fullscreen {
        reasons.push("the page is not in full screen".into());
    }
    if !reasons.is_empty() {
        call.store
            .record_rejection(session.id, &reasons.join("; "), &device_json, call.now_ms)?;
        return Ok(json!({"passed": false, "reasons": reasons}));
    }
    let Some(playlist) = choose_playlist(call)? else {
        return Ok(
            json!({"passed": true, "reasons": [], "state": session_state(call.app, &session, Some(true))}),
        );
    };
    let trials = call
        .app
        .study
        .playlist(&playlist)
        .expect("chosen among the study's playlists");
    let order: Vec<&str> = trial_order(trials, &session.participant)
        .into_iter()
        .map(|i| trials[i].trial.as_str())
        .collect();
    call.store
        .assign(session.id, &playlist, &order, &device_json, call.now_ms)?;
    let session = call.session()?;
    Ok(json!({"passed": true, "reasons": [], "state": session_state(call.app, &session, None)}))
}

/// The playlist still short of its completions with the fewest completed plus in-progress
/// sessions (the first such in the file); `None` when every playlist is complete.
fn choose_playlist(call: &Call) -> Result<Option<String>, Failure> {
    let config = &call.app.study.config;
    let active_since = call.now_ms - i64::from(config.idle_minutes) * 60_000;
    let counts = call.store.playlist_counts(active_since)?;
    let chosen = call
        .app
        .study
        .file
        .playlists
        .iter()
        .map(|p| (p, counts.get(&p.id).cloned().unwrap_or_default()))
        .filter(|(_, c)| c.completed < config.completions_per_playlist)
        .min_by_key(|(_, c)| c.completed + c.in_progress)
        .map(|(p, _)| p.id.clone());
    Ok(chosen)
}

fn training(call: &mut Call) -> Result<Value, Failure> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Seen {
        pair: usize,
    }
    let session = call.session()?;
    let seen: Seen = call.parse(Some(&session))?;
    if session.playlist.is_none() {
        return Err(Failure::refused(
            StatusCode::CONFLICT,
            Some(&session),
            "the device checks are not passed yet",
        ));
    }
    let pairs = call.app.study.file.training.len();
    if seen.pair != session.training_seen || seen.pair >= pairs {
        return Err(Failure::refused(
            StatusCode::CONFLICT,
            Some(&session),
            format!(
                "training pair {} out of order (next is {} of {pairs})",
                seen.pair, session.training_seen
            ),
        ));
    }
    call.store
        .training_seen(session.id, seen.pair + 1, call.now_ms)?;
    Ok(json!({"training_seen": seen.pair + 1}))
}

/// The trial a rating or a start names, checked against the session: in its playlist, not
/// yet rated, and the next one in its order.
fn next_trial<'a>(app: &'a App, session: &Session, trial: &str) -> Result<&'a Trial, Failure> {
    let study = &app.study;
    if session.playlist.is_none() || session.training_seen < study.file.training.len() {
        return Err(Failure::refused(
            StatusCode::CONFLICT,
            Some(session),
            "the checks and training are not finished",
        ));
    }
    let playlist = session.playlist.as_deref().expect("checked above");
    let found = study
        .playlist(playlist)
        .and_then(|trials| trials.iter().find(|t| t.trial == trial));
    let Some(found) = found else {
        return Err(Failure::refused(
            StatusCode::FORBIDDEN,
            Some(session),
            format!("trial {trial:?} is not in your playlist"),
        ));
    };
    let position = session
        .trial_order
        .iter()
        .position(|t| t == trial)
        .expect("the order holds every trial");
    if position < session.rated {
        return Err(Failure::refused(
            StatusCode::CONFLICT,
            Some(session),
            format!("trial {trial} is already rated"),
        ));
    }
    if position > session.rated {
        return Err(Failure::refused(
            StatusCode::CONFLICT,
            Some(session),
            format!(
                "trial {trial} is out of order (next is {})",
                session.trial_order[session.rated]
            ),
        ));
    }
    Ok(found)
}

fn start_trial(call: &mut Call) -> Result<Value, Failure> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Start {
        trial: String,
    }
    let session = call.session()?;
    let start: Start = call.parse(Some(&session))?;
    next_trial(call.app, &session, &start.trial)?;
    call.store
        .start_trial(&session, &start.trial, call.now_ms)?;
    Ok(json!({"started": start.trial}))
}

fn rating(call: &mut Call) -> Result<Value, Failure> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Rate {
        trial: String,
        score: i64,
        reference_played_ms: i64,
        stimulus_played_ms: i64,
        #[serde(default)]
        fullscreen_exits: u32,
    }
    let session = call.session()?;
    let rate: Rate = call.parse(Some(&session))?;
    if !(1..=5).contains(&rate.score) {
        return Err(Failure::refused(
            StatusCode::UNPROCESSABLE_ENTITY,
            Some(&session),
            format!("score {} is outside 1..5", rate.score),
        ));
    }
    let trial = next_trial(call.app, &session, &rate.trial)?;
    let play_ms = (call.app.study.config.timings.play_seconds * 1000.0) as i64;
    let started_ms = match (&session.current_trial, session.current_started_ms) {
        (Some(current), Some(started)) if *current == rate.trial => started,
        _ => {
            return Err(Failure::refused(
                StatusCode::CONFLICT,
                Some(&session),
                format!("trial {} was never started", rate.trial),
            ))
        }
    };
    // The server's own clock decides: the videos cannot have ended before play_seconds passed
    // since the trial started. The browser's play times must say the same (5% leeway for its
    // event timing).
    let elapsed = call.now_ms - started_ms;
    let min_played = play_ms * 95 / 100;
    if elapsed < play_ms
        || rate.reference_played_ms < min_played
        || rate.stimulus_played_ms < min_played
    {
        return Err(Failure::refused(
            StatusCode::CONFLICT,
            Some(&session),
            format!(
                "rating sent before both videos ended ({elapsed} ms after the start, played {} and {} ms of {play_ms})",
                rate.reference_played_ms, rate.stimulus_played_ms
            ),
        ));
    }
    let last = session.rated + 1 == session.trial_order.len();
    let code = if last {
        Some(random_hex(5)?.to_uppercase())
    } else {
        None
    };
    let stored = NewRating {
        trial: &trial.trial,
        stimulus: &trial.stimulus,
        kind: trial.kind,
        score: rate.score as u8,
        started_ms,
        rated_ms: call.now_ms,
        reference_played_ms: rate.reference_played_ms,
        stimulus_played_ms: rate.stimulus_played_ms,
        fullscreen_exits: rate.fullscreen_exits,
    };
    if !call.store.add_rating(&session, &stored, code.as_deref())? {
        return Err(Failure::refused(
            StatusCode::CONFLICT,
            Some(&session),
            format!("trial {} is already rated", rate.trial),
        ));
    }
    Ok(
        json!({"rated": session.rated + 1, "total": session.trial_order.len(), "completion_code": code}),
    )
}

/// Progress per playlist, completions, check rejections and recent refusals: admin token only.
fn admin_progress(call: &mut Call) -> Result<Value, Failure> {
    let presented = call
        .headers
        .get(ADMIN_HEADER)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    if !same_secret(presented, &call.app.admin_token) {
        return Err(Failure::refused(
            StatusCode::UNAUTHORIZED,
            None,
            "admin endpoint without the admin token",
        ));
    }
    let config = &call.app.study.config;
    let counts = call
        .store
        .playlist_counts(call.now_ms - i64::from(config.idle_minutes) * 60_000)?;
    let playlists: Vec<Value> = call
        .app
        .study
        .file
        .playlists
        .iter()
        .map(|p| {
            let c = counts.get(&p.id).cloned().unwrap_or_default();
            json!({"playlist": p.id, "completed": c.completed, "in_progress": c.in_progress, "target": config.completions_per_playlist})
        })
        .collect();
    let rejections: Vec<Value> = call
        .store
        .rejection_counts()?
        .into_iter()
        .map(|(reason, count)| json!({"reason": reason, "count": count}))
        .collect();
    Ok(json!({
        "playlists": playlists,
        "completions": call.store.completions()?,
        "rejections": rejections,
        "refusals": call.store.refusals(100)?,
        "rate_limited": call.app.rate_limited.load(Ordering::Relaxed),
    }))
}

/// Compares secrets in time independent of where they differ.
fn same_secret(presented: &str, secret: &str) -> bool {
    presented.len() == secret.len()
        && presented
            .bytes()
            .zip(secret.bytes())
            .fold(0u8, |diff, (a, b)| diff | (a ^ b))
            == 0
}
