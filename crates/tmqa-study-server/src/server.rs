//! The HTTP side of the platform: routes, request validation, bounds on bodies and rates,
//! and the log of refused requests. Every handler that reads or writes the database runs on
//! a blocking thread holding the one connection, so each request's checks and its write see
//! the same state.

use std::collections::HashMap;
use std::net::{IpAddr, SocketAddr};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};

use axum::body::{to_bytes, Body, Bytes};
use axum::extract::{ConnectInfo, Extension, MatchedPath, Path as UrlPath, Request, State};
use axum::http::{header, HeaderMap, HeaderValue, StatusCode};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::Router;
use serde::Deserialize;
use serde_json::{json, Value};
use tmqa_study::{PlaylistFile, Trial, VideoSpec};

use crate::clock::now_ms;
use crate::config::{Checks, StudyConfig};
use crate::conn::{connections_allowed, raise_open_file_limit, serve_connections, Bounds};
use crate::net::{source_of, TrustedProxies};
use crate::order::{fnv1a, trial_order};
use crate::refusals::RefusalLog;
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
    proxies: TrustedProxies,
    fingerprint: String,
}

impl Study {
    /// Checks that every video the playlist file lists is a file in `videos_dir` that lasts
    /// at least `play_seconds` (a rating sooner than that after its start is refused, so
    /// with shorter videos no rating could ever be accepted).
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
        let play_seconds = config.timings.play_seconds;
        if play_seconds > file.video.seconds {
            return Err(ServerError::Input(format!(
                "the config's play_seconds {play_seconds} is longer than the videos ({} s in the playlist file)",
                file.video.seconds
            )));
        }
        // One frame of leeway: an encoder may end the last frame a little early.
        let shortest = play_seconds - 1.0 / f64::from(file.video.fps.max(1));
        for video in &file.videos {
            let path = videos_dir.join(video);
            if !path.is_file() {
                return Err(ServerError::Input(format!(
                    "{}: video {video} is listed but missing",
                    videos_dir.display()
                )));
            }
            let seconds = crate::mp4::duration_seconds(&path)
                .map_err(|e| ServerError::Input(format!("{}: {e}", path.display())))?;
            if seconds < shortest {
                return Err(ServerError::Input(format!(
                    "{}: the video lasts {seconds:.2} s, less than play_seconds {play_seconds}: no rating could be accepted \
                     (make the videos as long as the playlist file says, or lower [timings] play_seconds)",
                    path.display()
                )));
            }
        }
        let proxies = TrustedProxies::new(&config.proxy.trusted).map_err(ServerError::Input)?;
        let fingerprint = format!(
            "{:016x}",
            fnv1a(
                serde_json::to_string(&file)
                    .expect("a playlist file serialises")
                    .as_bytes()
            )
        );
        Ok(Study {
            file,
            config,
            videos_dir: videos_dir.to_path_buf(),
            proxies,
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

/// Where the server listens, the admin token it made and its connection bound, for the
/// caller to print.
pub struct Listening {
    pub address: SocketAddr,
    pub admin_token: String,
    pub max_connections: usize,
    pub open_file_limit: u64,
}

/// How often the refusal counts are written to the database.
const REFUSAL_FLUSH: Duration = Duration::from_secs(1);

/// Serves the study until Ctrl-C or SIGTERM, on a listener bound to `address` (port 0 picks
/// a free port). `on_listening` is called once the port is open.
pub fn serve(
    study: Study,
    db: &Path,
    address: SocketAddr,
    on_listening: impl FnOnce(&Listening),
) -> Result<(), ServerError> {
    let store = Store::open(db, &study.fingerprint)?;
    let tokens: HashMap<String, String> = store.tokens()?.into_iter().collect();
    let video_ids = store.video_ids(&study.file.videos, || random_hex(12))?;
    let (refused, dropped) = store.refusal_counts()?;
    let refusals = RefusalLog::new(study.config.limits.max_refusal_sources, refused, dropped);
    let open_file_limit = raise_open_file_limit();
    let max_connections =
        connections_allowed(study.config.connections.max_connections, open_file_limit);
    let bounds = Bounds::new(&study.config.connections, max_connections);
    let app = Arc::new(App {
        admin_token: random_hex(16)?,
        videos_by_id: video_ids
            .iter()
            .map(|(p, id)| (id.clone(), p.clone()))
            .collect(),
        video_ids,
        study,
        store: Mutex::new(store),
        tokens: Mutex::new(tokens),
        limiter: RateLimiter::new(),
        rate_limited: AtomicU64::new(0),
        refusals,
        open_connections: Arc::new(AtomicUsize::new(0)),
        max_connections,
    });
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()?;
    let served = runtime.block_on(async {
        let listener = tokio::net::TcpListener::bind(address).await?;
        on_listening(&Listening {
            address: listener.local_addr()?,
            admin_token: app.admin_token.clone(),
            max_connections,
            open_file_limit,
        });
        let flusher = tokio::spawn(flush_refusals_every(app.clone(), REFUSAL_FLUSH));
        let over_bound = {
            let app = app.clone();
            move |ip: IpAddr| {
                app.refusals.note(
                    &source_of(ip),
                    "(connection)",
                    None,
                    "too many connections from one address",
                    &format!(
                        "over {} connections at once from this address",
                        app.study.config.connections.max_connections_per_address
                    ),
                    now_ms(),
                )
            }
        };
        serve_connections(
            listener,
            router(app.clone()),
            bounds.clone(),
            app.open_connections.clone(),
            app.study.proxies.clone(),
            over_bound,
            shutdown_signal(),
        )
        .await;
        flusher.abort();
        Ok::<_, ServerError>(())
    });
    // Handlers still running on blocking threads get the grace period too, then the counts
    // of refusals are written a last time.
    runtime.shutdown_timeout(bounds.grace);
    flush_refusals(&app)?;
    served
}

async fn flush_refusals_every(app: Arc<App>, every: Duration) {
    let mut interval = tokio::time::interval(every);
    loop {
        interval.tick().await;
        let app = app.clone();
        let flushed = tokio::task::spawn_blocking(move || flush_refusals(&app)).await;
        if let Ok(Err(e)) = flushed {
            eprintln!("error: {e}");
        }
    }
}

fn flush_refusals(app: &App) -> Result<(), ServerError> {
    let changes = app.refusals.take_changes();
    if changes.rows.is_empty() && changes.dropped.is_none() {
        return Ok(());
    }
    app.store().save_refusals(&changes)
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
    /// The live session tokens and their participants: requests with one are rate-limited
    /// per session, others per address.
    tokens: Mutex<HashMap<String, String>>,
    admin_token: String,
    limiter: RateLimiter,
    rate_limited: AtomicU64,
    refusals: RefusalLog,
    /// Each video's opaque id (its URL), and back: no stimulus name reaches a browser.
    video_ids: HashMap<String, String>,
    videos_by_id: HashMap<String, String>,
    open_connections: Arc<AtomicUsize>,
    max_connections: usize,
}

impl App {
    fn store(&self) -> MutexGuard<'_, Store> {
        self.store
            .lock()
            .unwrap_or_else(|poisoned| poisoned.into_inner())
    }

    fn tokens(&self) -> MutexGuard<'_, HashMap<String, String>> {
        self.tokens.lock().unwrap_or_else(|p| p.into_inner())
    }
}

/// The client a request comes from (through a trusted proxy, the one it names).
#[derive(Clone, Copy)]
struct Client(IpAddr);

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
        .route("/videos/{id}", get(video))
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
        .route(
            "/api/admin/participant",
            post(|s, c, r| api(s, c, r, admin_participant)),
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

/// The client's address, the rate bound and security headers, for every request.
async fn bound_rate(
    State(app): State<Arc<App>>,
    ConnectInfo(peer): ConnectInfo<SocketAddr>,
    mut request: Request,
    next: Next,
) -> Response {
    let client = app.study.proxies.client(peer.ip(), request.headers());
    request.extensions_mut().insert(Client(client));
    let presented = request
        .headers()
        .get(SESSION_HEADER)
        .and_then(|v| v.to_str().ok());
    let session = presented.filter(|token| app.tokens().contains_key(*token));
    let limits = &app.study.config.limits;
    let (key, limit, per) = match session {
        Some(token) => (
            format!("session {token}"),
            limits.requests_per_minute_per_session,
            "session",
        ),
        None => (
            format!("address {client}"),
            limits.requests_per_minute_per_address,
            "address",
        ),
    };
    let count = app.limiter.count(&key);
    if count > limit {
        app.rate_limited.fetch_add(1, Ordering::Relaxed);
        // The token is a secret: the log names the session by its participant.
        let participant = session.and_then(|token| app.tokens().get(token).cloned());
        app.refusals.note(
            &source_of(client),
            &route_of(&request),
            participant.as_deref(),
            "over the rate limit",
            &format!("over {limit} requests a minute from this {per}"),
            now_ms(),
        );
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

/// The route a request matched (its pattern, never the path the client sent).
fn route_of(request: &Request) -> String {
    request
        .extensions()
        .get::<MatchedPath>()
        .map_or("(no route)", |p| p.as_str())
        .to_string()
}

/// Serves a video by its opaque id: only the study's videos can be reached, and nothing in
/// the URL names the stimulus.
async fn video(
    State(app): State<Arc<App>>,
    Extension(client): Extension<Client>,
    UrlPath(id): UrlPath<String>,
) -> Response {
    let Some(path) = app.videos_by_id.get(&id) else {
        let failure = Failure::refused(
            StatusCode::NOT_FOUND,
            None,
            "not one of the study's videos",
            format!("video {id:?} is not one of the study's"),
        );
        return respond(&app, client, "/videos/{id}", Err(failure));
    };
    let opened = async {
        let file = tokio::fs::File::open(app.study.videos_dir.join(path)).await?;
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
    /// The request broke a rule: answered with `status` and counted in the refusal log
    /// under its `kind` (a fixed text; `reason` may quote the request).
    Refused {
        status: StatusCode,
        participant: Option<String>,
        kind: &'static str,
        reason: String,
    },
    /// The server failed (the database): answered 500.
    Internal(ServerError),
}

impl Failure {
    fn refused(
        status: StatusCode,
        participant: Option<&Session>,
        kind: &'static str,
        reason: impl Into<String>,
    ) -> Failure {
        Failure::Refused {
            status,
            participant: participant.map(|s| s.participant.clone()),
            kind,
            reason: reason.into(),
        }
    }

    /// A refusal whose reason is its kind.
    fn plain(status: StatusCode, participant: Option<&Session>, reason: &'static str) -> Failure {
        Failure::refused(status, participant, reason, reason)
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
            return Err(Failure::plain(
                StatusCode::UNAUTHORIZED,
                None,
                "no session token",
            ));
        };
        let unknown = || Failure::plain(StatusCode::UNAUTHORIZED, None, "unknown session token");
        // Guessed tokens are told apart in memory: a flood of them never reaches the database.
        if !self.app.tokens().contains_key(token) {
            return Err(unknown());
        }
        self.store.session(token)?.ok_or_else(unknown)
    }

    fn parse<T: serde::de::DeserializeOwned>(
        &self,
        session: Option<&Session>,
    ) -> Result<T, Failure> {
        serde_json::from_slice(self.body).map_err(|e| {
            Failure::refused(
                StatusCode::BAD_REQUEST,
                session,
                "malformed request body",
                format!("malformed request body: {e}"),
            )
        })
    }
}

type Handler = fn(&mut Call) -> Result<Value, Failure>;

/// Runs an API handler on a blocking thread with the database, once its body is in: at
/// most `max_body_bytes`, within `body_seconds`.
async fn api(
    State(app): State<Arc<App>>,
    Extension(client): Extension<Client>,
    request: Request,
    handler: Handler,
) -> Response {
    let route = route_of(&request);
    let (parts, body) = request.into_parts();
    let limits = &app.study.config.limits;
    let wait = Duration::from_secs_f64(app.study.config.connections.body_seconds);
    let received = tokio::time::timeout(wait, to_bytes(Body::new(body), limits.max_body_bytes));
    let refused = match received.await {
        Ok(Ok(body)) => Ok(body),
        Ok(Err(_)) => Err((
            StatusCode::PAYLOAD_TOO_LARGE,
            "request body too large",
            format!("request body over {} bytes", limits.max_body_bytes),
        )),
        Err(_) => Err((
            StatusCode::REQUEST_TIMEOUT,
            "request body too slow",
            format!(
                "request body not received within {:.1} s",
                wait.as_secs_f64()
            ),
        )),
    };
    let body = match refused {
        Ok(body) => body,
        Err((status, kind, reason)) => {
            let failure = Failure::refused(status, None, kind, reason);
            return respond(&app, client, &route, Err(failure));
        }
    };
    let blocking = app.clone();
    let result = tokio::task::spawn_blocking(move || {
        let app = blocking;
        let mut store = app.store();
        let mut call = Call {
            app: &app,
            store: &mut store,
            headers: &parts.headers,
            body: &body,
            now_ms: now_ms(),
        };
        handler(&mut call)
    })
    .await;
    match result {
        Ok(result) => respond(&app, client, &route, result),
        Err(_) => StatusCode::INTERNAL_SERVER_ERROR.into_response(),
    }
}

fn respond(app: &App, client: Client, route: &str, result: Result<Value, Failure>) -> Response {
    match result {
        Ok(value) => axum::Json(value).into_response(),
        Err(Failure::Refused {
            status,
            participant,
            kind,
            reason,
        }) => {
            app.refusals.note(
                &source_of(client.0),
                route,
                participant.as_deref(),
                kind,
                &reason,
                now_ms(),
            );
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

fn create_session(call: &mut Call) -> Result<Value, Failure> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Arrival {
        participant: String,
        consent: bool,
    }
    let arrival: Arrival = call.parse(None)?;
    // A recruiting service's participant id: short, and safe to show and to put in a CSV.
    if !tmqa_study::valid_id(&arrival.participant) {
        return Err(Failure::plain(
            StatusCode::UNPROCESSABLE_ENTITY,
            None,
            "participant id must be 1-64 letters, digits, '-', '_' or '.'",
        ));
    }
    if !arrival.consent {
        return Err(Failure::plain(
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
                .tokens()
                .insert(token.clone(), arrival.participant.clone());
            Ok(json!({ "token": token }))
        }
        None => Err(Failure::Refused {
            status: StatusCode::CONFLICT,
            participant: Some(arrival.participant),
            kind: "participant already has a session",
            reason: "this participant id already has a session (in another browser?); the study's admin can release it".into(),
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
    let video_url = |path: &String| format!("/videos/{}", app.video_ids[path]);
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

/// What the page measured of the participant's screen, all in CSS pixels but the ratio.
#[derive(Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
struct Device {
    /// `screen.width`, `screen.height`.
    screen_width: f64,
    screen_height: f64,
    /// Device pixels per CSS pixel: OS scaling times the browser's zoom.
    device_pixel_ratio: f64,
    /// `window.outerWidth` over `window.innerWidth` is the browser's zoom (Chromium and
    /// Safari keep the outer width in screen pixels).
    window_outer_width: f64,
    window_inner_width: f64,
    /// A video of the player as laid out for this screen, and the whole pair with captions.
    video_css_width: f64,
    video_css_height: f64,
    layout_css_width: f64,
    layout_css_height: f64,
    fullscreen: bool,
    #[serde(default)]
    user_agent: String,
}

/// Why a device fails the checks (paper section 4.3), none if it passes. What matters is
/// that each video is shown pixel for pixel: its CSS size times devicePixelRatio is its
/// native size, so OS scaling (a Retina screen, a laptop at 150%) is fine.
fn device_failures(device: &Device, checks: &Checks, video: &VideoSpec) -> Vec<String> {
    let ratio = device.device_pixel_ratio;
    let measured = [
        device.screen_width,
        device.screen_height,
        ratio,
        device.window_outer_width,
        device.window_inner_width,
        device.video_css_width,
        device.video_css_height,
        device.layout_css_width,
        device.layout_css_height,
    ];
    if !measured.iter().all(|v| v.is_finite() && *v > 0.0) {
        return vec!["the page could not measure the screen".into()];
    }
    let mut reasons = Vec::new();
    let (width, height) = (device.screen_width * ratio, device.screen_height * ratio);
    if width.round() < f64::from(checks.min_screen_width)
        || height.round() < f64::from(checks.min_screen_height)
    {
        reasons.push(format!(
            "screen {} x {} is smaller than the {} x {} pixels this study needs",
            width.round(),
            height.round(),
            checks.min_screen_width,
            checks.min_screen_height
        ));
    }
    if checks.require_zoom_100 {
        let zoom = device.window_outer_width / device.window_inner_width;
        // Chromium's zoom levels nearest 100% are 90% and 110%.
        if (zoom - 1.0).abs() > 0.02 {
            reasons.push(format!(
                "browser zoom is {:.0}%, it must be 100% (Ctrl+0 resets it)",
                zoom * 100.0
            ));
        }
        let shown = (
            device.video_css_width * ratio,
            device.video_css_height * ratio,
        );
        if (shown.0 - f64::from(video.width)).abs() > 1.0
            || (shown.1 - f64::from(video.height)).abs() > 1.0
        {
            reasons.push(format!(
                "the videos would be shown at {:.0} x {:.0} pixels instead of their {} x {}",
                shown.0, shown.1, video.width, video.height
            ));
        }
    }
    if device.layout_css_width > device.screen_width
        || device.layout_css_height > device.screen_height
    {
        reasons.push(format!(
            "the screen ({:.0} x {:.0} at scale {ratio}) cannot show the two videos side by side at their real size ({:.0} x {:.0} needed)",
            device.screen_width, device.screen_height, device.layout_css_width, device.layout_css_height
        ));
    }
    if checks.require_fullscreen && !device.fullscreen {
        reasons.push("the page is not in full screen".into());
    }
    reasons
}

/// The device checks (paper section 4.3); a device that passes gets a playlist.
fn checks(call: &mut Call) -> Result<Value, Failure> {
    let session = call.session()?;
    if session.playlist.is_some() {
        return Ok(
            json!({"passed": true, "reasons": [], "state": session_state(call.app, &session, None)}),
        );
    }
    let device: Device = call.parse(Some(&session))?;
    let device_json = serde_json::to_string(&device).expect("device facts serialise");
    let reasons = device_failures(
        &device,
        &call.app.study.config.checks,
        &call.app.study.file.video,
    );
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
        return Err(Failure::plain(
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
            "training pair out of order",
            format!(
                "training pair {} out of order (next is {} of {pairs})",
                seen.pair, session.training_seen
            ),
        ));
    }
    // A training pair is both videos, then the scale for training_scale_seconds: it cannot
    // end sooner after the previous step (the checks, or the previous pair) ended. The
    // videos get the rating's 5% leeway for the browser's event timing.
    let timings = &call.app.study.config.timings;
    let shortest = (timings.play_seconds * 950.0 + timings.training_scale_seconds * 1000.0) as i64;
    let elapsed = call.now_ms - session.step_started_ms.unwrap_or(i64::MIN / 2);
    if elapsed < shortest {
        return Err(Failure::refused(
            StatusCode::CONFLICT,
            Some(&session),
            "training pair ended too early",
            format!(
                "training pair {} ended {elapsed} ms after the previous step, before its videos and scale could have been shown ({shortest} ms)",
                seen.pair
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
        return Err(Failure::plain(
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
            "trial not in the playlist",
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
            "trial already rated",
            format!("trial {trial} is already rated"),
        ));
    }
    if position > session.rated {
        return Err(Failure::refused(
            StatusCode::CONFLICT,
            Some(session),
            "trial out of order",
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
            "score outside 1..5",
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
                "trial never started",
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
            "rating before both videos ended",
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
            "trial already rated",
            format!("trial {} is already rated", rate.trial),
        ));
    }
    Ok(
        json!({"rated": session.rated + 1, "total": session.trial_order.len(), "completion_code": code}),
    )
}

/// Refuses a request without the admin token.
fn require_admin(call: &Call) -> Result<(), Failure> {
    let presented = call
        .headers
        .get(ADMIN_HEADER)
        .and_then(|v| v.to_str().ok())
        .unwrap_or("");
    if same_secret(presented, &call.app.admin_token) {
        Ok(())
    } else {
        Err(Failure::plain(
            StatusCode::UNAUTHORIZED,
            None,
            "admin endpoint without the admin token",
        ))
    }
}

/// Refused requests the admin page lists: the most recently seen sources.
const ADMIN_REFUSALS: usize = 100;

/// Progress per playlist, completions, check rejections and recent refusals: admin token only.
fn admin_progress(call: &mut Call) -> Result<Value, Failure> {
    require_admin(call)?;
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
    let (refusals, refusals_dropped) = call.app.refusals.latest(ADMIN_REFUSALS);
    Ok(json!({
        "playlists": playlists,
        "completions": call.store.completions()?,
        "rejections": rejections,
        "refusals": refusals,
        "refusals_dropped": refusals_dropped,
        "rate_limited": call.app.rate_limited.load(Ordering::Relaxed),
        "connections": {"open": call.app.open_connections.load(Ordering::Relaxed), "max": call.app.max_connections},
    }))
}

/// Frees a participant who lost their session (cleared the browser's storage, changed
/// browser): `release` keeps their progress and lets their next arrival take the session
/// over; `reset` deletes an unfinished session and its ratings, so they start again.
fn admin_participant(call: &mut Call) -> Result<Value, Failure> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields, rename_all = "lowercase")]
    enum Action {
        Release,
        Reset,
    }
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Order {
        participant: String,
        action: Action,
    }
    require_admin(call)?;
    let order: Order = call.parse(None)?;
    let outcome = match order.action {
        Action::Release => call.store.release(&order.participant)?,
        Action::Reset => call.store.reset(&order.participant)?,
    };
    let old_token = match outcome {
        Ok(token) => token,
        Err(why) => {
            return Err(Failure::refused(
                StatusCode::CONFLICT,
                None,
                "admin action refused",
                format!("participant {:?}: {why}", order.participant),
            ))
        }
    };
    call.app.tokens().remove(&old_token);
    Ok(json!({"participant": order.participant, "done": true}))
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

#[cfg(test)]
mod tests {
    use super::*;

    /// What the page measures on a screen of `css` CSS pixels at `ratio`, in full screen, at
    /// browser zoom `zoom`, for the paper's 650 x 550 videos laid out two abreast.
    fn device(css: (f64, f64), ratio: f64, zoom: f64) -> Device {
        let video = (650.0 / ratio, 550.0 / ratio);
        Device {
            screen_width: css.0,
            screen_height: css.1,
            device_pixel_ratio: ratio,
            window_outer_width: css.0,
            window_inner_width: css.0 / zoom,
            video_css_width: video.0,
            video_css_height: video.1,
            layout_css_width: 2.0 * video.0 + 40.0,
            layout_css_height: video.1 + 130.0,
            fullscreen: true,
            user_agent: String::new(),
        }
    }

    fn failures(device: &Device) -> Vec<String> {
        let video = VideoSpec {
            width: 650,
            height: 550,
            fps: 30,
            seconds: 8.0,
            bitrate_kbps: 3000,
        };
        device_failures(device, &Checks::default(), &video)
    }

    #[test]
    fn scaled_screens_pass_and_zoom_small_screens_and_shrunk_videos_fail() {
        // A 1920 x 1080 monitor; a Retina MacBook (1440 x 900 CSS pixels at 2x); a 1920 x 1080
        // laptop at 125% and a 4K screen at 200% OS scaling: each shows the videos pixel for pixel.
        for (css, ratio) in [
            ((1920.0, 1080.0), 1.0),
            ((1440.0, 900.0), 2.0),
            ((1536.0, 864.0), 1.25),
            ((1920.0, 1080.0), 2.0),
        ] {
            assert_eq!(
                failures(&device(css, ratio, 1.0)),
                Vec::<String>::new(),
                "{css:?} at {ratio}"
            );
        }
        // Browser zoom 110% on the monitor: devicePixelRatio 1.1 and a narrower viewport.
        assert_eq!(
            failures(&device((1920.0, 1080.0), 1.1, 1.1)),
            ["browser zoom is 110%, it must be 100% (Ctrl+0 resets it)"]
        );
        // A 1366 x 768 laptop at 100%.
        let small = failures(&device((1366.0, 768.0), 1.0, 1.0));
        assert_eq!(
            small,
            ["screen 1366 x 768 is smaller than the 1920 x 1080 pixels this study needs"]
        );
        // Videos squeezed by the page's layout; a layout that does not fit; not in full screen.
        let mut squeezed = device((1920.0, 1080.0), 1.0, 1.0);
        squeezed.video_css_width = 600.0;
        squeezed.layout_css_width = 2000.0;
        squeezed.fullscreen = false;
        assert_eq!(
            failures(&squeezed),
            [
                "the videos would be shown at 600 x 550 pixels instead of their 650 x 550",
                "the screen (1920 x 1080 at scale 1) cannot show the two videos side by side at their real size (2000 x 680 needed)",
                "the page is not in full screen",
            ]
        );
        let mut broken = device((1920.0, 1080.0), 1.0, 1.0);
        broken.device_pixel_ratio = f64::NAN;
        assert_eq!(failures(&broken), ["the page could not measure the screen"]);
    }
}
