//! The study server under attack: clients that open connections and never finish a request,
//! and a flood of requests the server refuses. Connections come from chosen loopback
//! addresses (127.0.0.0/8 is all local on Linux), so the server sees many sources.
//!
//! The slow-client test is the load test in `main.rs` run beside [`SlowClients`]; the flood
//! test is here. `TMQA_SLOW_CLIENTS` and `TMQA_FLOOD_REQUESTS` make them larger
//! (bench/study-server/attack.sh).

use std::io::{ErrorKind, Read, Write};
use std::net::{Ipv4Addr, SocketAddr, TcpStream};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde_json::json;

use crate::fixture::{Fixture, Server};

/// A number from the environment, else `default`.
pub fn sized(variable: &str, default: usize) -> usize {
    std::env::var(variable)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

/// A TCP connection to `server` from the local address `from`.
pub fn connect_from(from: Ipv4Addr, server: SocketAddr) -> std::io::Result<TcpStream> {
    let socket = socket2::Socket::new(socket2::Domain::IPV4, socket2::Type::STREAM, None)?;
    socket.bind(&SocketAddr::new(from.into(), 0).into())?;
    socket.connect(&server.into())?;
    Ok(socket.into())
}

/// The server's address from its URL.
pub fn address(server: &Server) -> SocketAddr {
    server.url.trim_start_matches("http://").parse().unwrap()
}

/// The loopback address `127.0.<a>.<b>` for source number `i` of a group.
pub fn source(group: u8, i: usize) -> Ipv4Addr {
    Ipv4Addr::new(127, group, (i / 250) as u8, (i % 250 + 1) as u8)
}

/// The start of a request that is never finished.
const HALF_REQUEST: &[u8] = b"GET / HTTP/1.1\r\nHost: study\r\nX-Slow: ";

/// Connections that each send the start of a request and then nothing, from many
/// addresses, opened again whenever the server closes one, until stopped.
pub struct SlowClients {
    stop: Arc<AtomicBool>,
    handle: JoinHandle<(SlowReport, Vec<TcpStream>)>,
}

#[derive(Debug)]
pub struct SlowReport {
    /// Connections open when stopped.
    pub open: usize,
    /// Times the server closed one (its header timeout) and it was opened again.
    pub reopened: usize,
    /// The fewest times any one connection was closed by the server.
    pub fewest_closes: usize,
}

impl SlowClients {
    /// `count` connections to `server`, `per_source` from each address of group 2.
    pub fn start(server: SocketAddr, count: usize, per_source: usize) -> SlowClients {
        let open = move |i: usize| -> TcpStream {
            let stream = connect_from(source(2, i / per_source), server).unwrap();
            (&stream).write_all(HALF_REQUEST).unwrap();
            stream.set_nonblocking(true).unwrap();
            stream
        };
        let mut streams: Vec<TcpStream> = (0..count).map(open).collect();
        let stop = Arc::new(AtomicBool::new(false));
        let stopping = stop.clone();
        let handle = std::thread::spawn(move || {
            let mut closes = vec![0usize; streams.len()];
            let mut byte = [0u8; 1];
            while !stopping.load(Ordering::SeqCst) {
                for (i, stream) in streams.iter_mut().enumerate() {
                    let closed = match stream.read(&mut byte) {
                        Ok(0) => true,
                        Ok(_) => false,
                        Err(e) => e.kind() != ErrorKind::WouldBlock,
                    };
                    if closed {
                        closes[i] += 1;
                        *stream = open(i);
                    }
                }
                std::thread::sleep(Duration::from_millis(100));
            }
            let report = SlowReport {
                open: streams.len(),
                reopened: closes.iter().sum(),
                fewest_closes: closes.iter().copied().min().unwrap_or(0),
            };
            (report, streams)
        });
        SlowClients { stop, handle }
    }

    /// Stops watching and reopening; the connections stay open until the returned streams drop.
    pub fn stop(self) -> (SlowReport, Vec<TcpStream>) {
        self.stop.store(true, Ordering::SeqCst);
        self.handle.join().unwrap()
    }
}

/// Sends one request and reads its answer's status; `None` if the server closed the
/// connection instead (after answering a refused body, it may reset it). The connection is
/// dropped after an answer that closes it.
fn exchange(
    stream: &mut Option<TcpStream>,
    from: Ipv4Addr,
    server: SocketAddr,
    request: &[u8],
) -> Option<u16> {
    if stream.is_none() {
        *stream = Some(connect_from(from, server).unwrap());
    }
    let connection = stream.as_mut().unwrap();
    let answer = (|| -> std::io::Result<(u16, bool)> {
        connection.write_all(request)?;
        let mut head = Vec::new();
        let mut byte = [0u8; 1];
        while !head.ends_with(b"\r\n\r\n") {
            if connection.read(&mut byte)? == 0 {
                return Err(ErrorKind::UnexpectedEof.into());
            }
            head.push(byte[0]);
        }
        let head = String::from_utf8_lossy(&head).to_ascii_lowercase();
        let status: u16 = head[9..12].parse().unwrap();
        let length: usize = head
            .lines()
            .find_map(|l| l.strip_prefix("content-length:"))
            .map_or(0, |v| v.trim().parse().unwrap());
        let mut body = vec![0u8; length];
        connection.read_exact(&mut body)?;
        Ok((status, head.contains("connection: close")))
    })();
    match answer {
        Ok((status, close)) => {
            if close {
                *stream = None;
            }
            Some(status)
        }
        Err(_) => {
            *stream = None;
            None
        }
    }
}

fn total_size(paths: &[std::path::PathBuf]) -> u64 {
    paths
        .iter()
        .map(|p| std::fs::metadata(p).map_or(0, |m| m.len()))
        .sum()
}

#[test]
fn a_flood_of_refused_requests_leaves_the_log_bounded_and_the_real_refusals_on_the_admin_page() {
    let requests = sized("TMQA_FLOOD_REQUESTS", 100_000);
    let fixture = Fixture::new(
        1,
        "[timings]\nplay_seconds = 0.2\ntraining_scale_seconds = 0\n[limits]\nrequests_per_minute_per_address = 100000000\n",
    );
    let server = Server::start(&fixture);
    let client = server.client();

    // A real participant's refusals, before the flood: a rating sent too early, a bad score.
    let token = client.new_session("real-participant");
    let state = client.pass_checks_and_training(&token, fixture.file.training.len());
    let first = state["trials"][0]["trial"].as_str().unwrap().to_string();
    let rate = |score: i64| {
        client.post("/api/rating", Some(&token), &json!({"trial": first, "score": score, "reference_played_ms": 200, "stimulus_played_ms": 200})).0
    };
    assert_eq!(
        client
            .post("/api/trial/start", Some(&token), &json!({"trial": first}))
            .0,
        200
    );
    assert_eq!(rate(3), 409);
    assert_eq!(rate(9), 422);
    std::thread::sleep(Duration::from_millis(1500));
    let db = ["study.sqlite", "study.sqlite-wal"].map(|n| fixture.dir.path().join(n));
    let log_before = server.stderr().len() as u64;
    let db_before = total_size(&db);

    // The flood: unknown videos with 8 KB names, bodies twice the limit with forged tokens,
    // guessed tokens, 10 KB participant ids, and 60 KB paths (refused by the HTTP layer before
    // any route), round robin, from four threads and eight addresses.
    let server_address = address(&server);
    let long_name = "v".repeat(8 * 1024);
    let forged_body = format!("{{\"trial\": \"{}\"}}", "x".repeat(32 * 1024));
    let long_id = format!(
        "{{\"participant\": \"{}\", \"consent\": true}}",
        "p".repeat(10 * 1024)
    );
    let huge_path = "a".repeat(60 * 1024);
    let kinds: [Vec<u8>; 5] = [
        format!("GET /videos/{long_name} HTTP/1.1\r\nHost: s\r\n\r\n").into_bytes(),
        format!("POST /api/rating HTTP/1.1\r\nHost: s\r\nX-Session: {}\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{forged_body}", "f".repeat(32), forged_body.len()).into_bytes(),
        format!("GET /api/state HTTP/1.1\r\nHost: s\r\nX-Session: {}\r\n\r\n", "0".repeat(32)).into_bytes(),
        format!("POST /api/session HTTP/1.1\r\nHost: s\r\nContent-Type: application/json\r\nContent-Length: {}\r\n\r\n{long_id}", long_id.len()).into_bytes(),
        format!("GET /{huge_path} HTTP/1.1\r\nHost: s\r\n\r\n").into_bytes(),
    ];
    const THREADS: usize = 4;
    let started = Instant::now();
    let outcomes: Vec<Vec<Option<u16>>> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..THREADS)
            .map(|t| {
                let kinds = &kinds;
                scope.spawn(move || {
                    let mut streams: Vec<Option<TcpStream>> = (0..2).map(|_| None).collect();
                    (t..requests)
                        .step_by(THREADS)
                        .map(|i| {
                            let slot = (i / THREADS) % 2;
                            let from = source(3, t * 2 + slot);
                            exchange(
                                &mut streams[slot],
                                from,
                                server_address,
                                &kinds[i % kinds.len()],
                            )
                        })
                        .collect()
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let seconds = started.elapsed().as_secs_f64();
    let answered: Vec<u16> = outcomes.iter().flatten().flatten().copied().collect();
    assert!(
        answered.iter().all(|s| (400..500).contains(s)),
        "a flood request was not refused"
    );
    let reset = outcomes.iter().flatten().filter(|o| o.is_none()).count();

    // Once the counts are written (every second): growth in bytes of the database and the log.
    std::thread::sleep(Duration::from_millis(2500));
    let db_growth = total_size(&db).saturating_sub(db_before);
    let log_growth = server.stderr().len() as u64 - log_before;
    let (_, admin) = server
        .client()
        .get_admin("/api/admin/progress", &server.admin_token);
    let refusals = admin["refusals"].as_array().unwrap();
    let flood_rows: Vec<_> = refusals
        .iter()
        .filter(|r| r["source"].as_str().unwrap().starts_with("127.3."))
        .collect();
    let flood_counted: u64 = flood_rows
        .iter()
        .map(|r| r["count"].as_u64().unwrap())
        .sum();
    println!(
        "flood test: {requests} requests in {seconds:.1} s ({:.0}/s), {} answered 4xx, {reset} connections reset after a refused body; \
         database +{:.3} MB, log +{:.3} MB; {} refusal rows for the flood counting {flood_counted}",
        requests as f64 / seconds,
        answered.len(),
        db_growth as f64 / 1e6,
        log_growth as f64 / 1e6,
        flood_rows.len()
    );
    // Every request that reached a route is counted (the 60 KB paths never do); one row per
    // source and kind of refusal.
    let routed = (0..requests).filter(|i| i % kinds.len() != 4).count() as u64;
    assert_eq!(flood_counted, routed);
    assert!(flood_rows.len() <= 8 * 4, "{} rows", flood_rows.len());
    assert!(db_growth < 1_000_000, "database grew {db_growth} bytes");
    assert!(log_growth < 64_000, "log grew {log_growth} bytes");
    assert_eq!(admin["refusals_dropped"], 0);
    // The real participant's refusals are still listed, with what they were.
    let real: Vec<&str> = refusals
        .iter()
        .filter(|r| r["participant"] == "real-participant")
        .map(|r| r["reason"].as_str().unwrap())
        .collect();
    assert!(
        real.iter()
            .any(|r| r.starts_with("rating sent before both videos ended")),
        "{real:?}"
    );
    assert!(real.contains(&"score 9 is outside 1..5"), "{real:?}");
    // Nothing the flood sent is written out at length.
    assert!(!server.stderr().contains(&long_name[..300]));
}
