//! `tmqa study serve` and `tmqa study export` end to end: the security refusals, a load test
//! of 200 simulated participants beside 2,000 half-open connections, a crash test (kill -9
//! mid-load, restart on the same database), the admin's release and reset, and the export
//! read back. The playlist file is built here, with tiny videos made by ffmpeg. The
//! real-browser test is in `browser.rs`, the flood test and the slow clients in `attack.rs`.

mod attack;
mod browser;
#[path = "../common/mod.rs"]
mod common;
mod fixture;

use std::collections::{HashMap, HashSet};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;

use fixture::{Fixture, Server};
use serde_json::{json, Value};

#[test]
fn every_forbidden_request_is_refused_and_logged() {
    let fixture = Fixture::new(
        1,
        "[timings]\nplay_seconds = 0.3\ntraining_scale_seconds = 0\n",
    );
    let server = Server::start(&fixture);
    let client = server.client();

    // Arrival: a participant id the server would not store, no consent, a second session.
    assert_eq!(
        client
            .post(
                "/api/session",
                None,
                &json!({"participant": "a b/../c", "consent": true})
            )
            .0,
        422
    );
    assert_eq!(
        client
            .post(
                "/api/session",
                None,
                &json!({"participant": "alice", "consent": false})
            )
            .0,
        422
    );
    let alice = client.new_session("alice");
    assert_eq!(
        client
            .post(
                "/api/session",
                None,
                &json!({"participant": "alice", "consent": true})
            )
            .0,
        409
    );
    let bob = client.new_session("bob");

    // A participant only reads their own session, and only with its token.
    assert_eq!(client.get("/api/state", None).0, 401);
    assert_eq!(
        client
            .get("/api/state", Some("0123456789abcdef0123456789abcdef"))
            .0,
        401
    );
    assert_eq!(client.get("/api/state", Some(&bob)).1["participant"], "bob");

    // A failing device gets its reasons and no playlist: a 1366 x 768 screen at 125% browser
    // zoom (the page sizes the videos for the ratio, so they still come out at 650 x 550).
    let (status, small) = client.post(
        "/api/checks",
        Some(&alice),
        &json!({"screen_width": 1366, "screen_height": 768, "device_pixel_ratio": 1.25,
                "window_outer_width": 1366, "window_inner_width": 1092.8,
                "video_css_width": 520, "video_css_height": 440, "layout_css_width": 1080, "layout_css_height": 560,
                "fullscreen": false}),
    );
    assert_eq!(status, 200);
    assert_eq!(small["passed"], false);
    let reasons: Vec<&str> = small["reasons"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r.as_str().unwrap())
        .collect();
    assert_eq!(reasons.len(), 3, "{reasons:?}");
    assert_eq!(
        reasons[0],
        "screen 1708 x 960 is smaller than the 1920 x 1080 pixels this study needs"
    );
    assert_eq!(
        reasons[1],
        "browser zoom is 125%, it must be 100% (Ctrl+0 resets it)"
    );
    assert_eq!(reasons[2], "the page is not in full screen");
    assert_eq!(client.get("/api/state", Some(&alice)).1["stage"], "checks");

    // Rating before the checks and training are done.
    let first_trial = fixture.file.playlists[0].trials[0].trial.clone();
    let (status, refused) = client.post(
        "/api/trial/start",
        Some(&alice),
        &json!({"trial": first_trial}),
    );
    assert_eq!(
        (status, refused["error"].as_str().unwrap()),
        (409, "the checks and training are not finished")
    );

    // A training pair acknowledged before its videos could have played.
    assert_eq!(
        client
            .post("/api/checks", Some(&alice), &fixture::device_ok())
            .1["passed"],
        true
    );
    let (status, early_training) = client.post("/api/training", Some(&alice), &json!({"pair": 0}));
    assert_eq!(status, 409);
    assert!(
        early_training["error"]
            .as_str()
            .unwrap()
            .contains("before its videos and scale could have been shown (285 ms)"),
        "{early_training}"
    );
    let state = client.pass_checks_and_training(&alice, fixture.file.training.len());
    // What the browser loads names no stimulus and no video file: videos have opaque ids.
    let text = state.to_string();
    for trial in &fixture.file.playlists[0].trials {
        assert!(
            !text.contains(&trial.stimulus),
            "{} in {text}",
            trial.stimulus
        );
    }
    for video in &fixture.file.videos {
        assert!(!text.contains(video.as_str()), "{video} in {text}");
    }
    let order: Vec<String> = state["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["trial"].as_str().unwrap().to_string())
        .collect();
    let rate = |trial: &str, score: i64| {
        client.post(
            "/api/rating",
            Some(&alice),
            &json!({"trial": trial, "score": score, "reference_played_ms": 300, "stimulus_played_ms": 300}),
        )
    };
    let error = |response: (u16, Value)| {
        (
            response.0,
            response.1["error"].as_str().unwrap_or("").to_string(),
        )
    };

    // A pair that is not in the playlist, one out of order, one never started.
    assert_eq!(
        error(rate("t99", 3)),
        (403, "trial \"t99\" is not in your playlist".into())
    );
    assert_eq!(
        client
            .post(
                "/api/trial/start",
                Some(&alice),
                &json!({"trial": order[1]})
            )
            .0,
        409
    );
    assert!(error(rate(&order[0], 3)).1.contains("never started"));
    // Too early: the videos cannot have ended yet.
    assert_eq!(
        client
            .post(
                "/api/trial/start",
                Some(&alice),
                &json!({"trial": order[0]})
            )
            .0,
        200
    );
    let early = error(rate(&order[0], 3));
    assert_eq!(early.0, 409);
    assert!(
        early.1.starts_with("rating sent before both videos ended"),
        "{}",
        early.1
    );
    std::thread::sleep(Duration::from_millis(350));
    // The browser saying the videos played only briefly is refused too.
    let short = client.post("/api/rating", Some(&alice), &json!({"trial": order[0], "score": 3, "reference_played_ms": 300, "stimulus_played_ms": 100}));
    assert!(error(short)
        .1
        .starts_with("rating sent before both videos ended"));
    // Scores outside 1..5.
    assert_eq!(
        error(rate(&order[0], 0)),
        (422, "score 0 is outside 1..5".into())
    );
    assert_eq!(
        error(rate(&order[0], 6)),
        (422, "score 6 is outside 1..5".into())
    );
    // Now a valid rating, then a second one of the same pair.
    assert_eq!(rate(&order[0], 4).0, 200);
    assert_eq!(
        error(rate(&order[0], 2)),
        (409, format!("trial {} is already rated", order[0]))
    );
    // Bob cannot rate for Alice: his session has no playlist yet, and tokens are per session.
    assert_eq!(client.post("/api/rating", Some(&bob), &json!({"trial": order[1], "score": 3, "reference_played_ms": 300, "stimulus_played_ms": 300})).0, 409);

    // Malformed and oversized bodies.
    assert_eq!(
        client
            .post_text("/api/rating", Some(&alice), "{\"trial\": ")
            .0,
        400
    );
    assert_eq!(
        client
            .post_text(
                "/api/rating",
                Some(&alice),
                &format!("{{\"trial\": \"{}\"}}", "x".repeat(20_000))
            )
            .0,
        413
    );

    // Videos: by the ids the state gives only; neither a file's name nor anything else in or
    // outside the folder.
    let url = state["trials"][0]["reference"].as_str().unwrap();
    assert!(
        url.starts_with("/videos/") && url.len() == "/videos/".len() + 24,
        "{url}"
    );
    assert_eq!(client.get(url, None).0, 200);
    assert_eq!(client.get("/videos/secret.txt", None).0, 404);
    assert_eq!(client.get("/videos/m%2Freference.mp4", None).0, 404);
    assert_eq!(client.get("/videos/..%2F..%2Fplaylists.json", None).0, 404);

    // Admin: only with the token; its page lists every refusal above.
    assert_eq!(client.get("/api/admin/progress", None).0, 401);
    assert_eq!(client.get_admin("/api/admin/progress", "wrong").0, 401);
    let (status, admin) = client.get_admin("/api/admin/progress", &server.admin_token);
    assert_eq!(status, 200);
    let logged: Vec<&str> = admin["refusals"]
        .as_array()
        .unwrap()
        .iter()
        .map(|r| r["reason"].as_str().unwrap())
        .collect();
    for expected in [
        "participant id must be",
        "consent not given",
        "already has a session",
        "no session token",
        "unknown session token",
        "is not in your playlist",
        "never started",
        "before its videos and scale could have been shown",
        "rating sent before both videos ended",
        "score 6 is outside 1..5",
        "is already rated",
        "malformed request body",
        "request body over 16384 bytes",
        "is not one of the study's",
        "admin endpoint without the admin token",
    ] {
        assert!(
            logged.iter().any(|r| r.contains(expected)),
            "{expected:?} not logged: {logged:?}"
        );
    }
    assert_eq!(admin["rejections"][0]["count"], 1);
    assert_eq!(admin["playlists"][0]["in_progress"], 1);
    // Each kind of refusal is logged once per source, and no session token is written.
    let stderr = server.stderr();
    assert!(stderr.contains("refused: 127.0.0.1 /api/rating alice: score 0 is outside 1..5"));
    assert!(!stderr.contains("score 6 is outside"), "{stderr}");
    assert!(!stderr.contains(&alice) && !stderr.contains(&bob));
    let scores = admin["refusals"]
        .as_array()
        .unwrap()
        .iter()
        .find(|r| r["reason"] == "score 6 is outside 1..5")
        .unwrap();
    assert_eq!(
        (&scores["count"], &scores["participant"], &scores["route"]),
        (&json!(2), &json!("alice"), &json!("/api/rating"))
    );
}

#[test]
fn request_rates_are_bounded_per_session_and_per_address() {
    let fixture = Fixture::new(1, "[timings]\nplay_seconds = 1.0\n[limits]\nrequests_per_minute_per_session = 10\nrequests_per_minute_per_address = 15\n");
    let server = Server::start(&fixture);
    let client = server.client();
    let token = client.new_session("carol");
    let statuses: Vec<u16> = (0..12)
        .map(|_| client.get("/api/state", Some(&token)).0)
        .collect();
    assert_eq!(
        statuses.iter().filter(|&&s| s == 200).count(),
        10,
        "{statuses:?}"
    );
    assert_eq!(&statuses[10..], &[429, 429]);
    // Requests without a session count against the address: the session creation above and 14 more pass.
    let statuses: Vec<u16> = (0..16).map(|_| client.get("/api/state", None).0).collect();
    assert_eq!(
        statuses.iter().filter(|&&s| s == 401).count(),
        14,
        "{statuses:?}"
    );
    assert!(statuses[14..].iter().all(|&s| s == 429));
    let stderr = server.stderr();
    assert!(stderr.contains(
        "refused: 127.0.0.1 /api/state carol: over 10 requests a minute from this session"
    ));
    assert!(!stderr.contains(&token), "the session token is a secret");
}

/// One simulated participant's acknowledged ratings: trial id to score.
type Acknowledged = HashMap<String, i64>;

#[test]
fn two_hundred_participants_complete_beside_two_thousand_half_open_connections() {
    const PARTICIPANTS: usize = 200;
    let slow = attack::sized("TMQA_SLOW_CLIENTS", 2000);
    // The test process holds the slow connections too.
    tmqa_study_server::raise_open_file_limit();
    let fixture = Fixture::new(4, LOAD_CONFIG);
    let mut server = Server::start(&fixture);
    let address = attack::address(&server);

    // One address gets at most 64 connections at once: the rest are closed at once.
    let greedy: Vec<std::net::TcpStream> = (0..100)
        .map(|_| attack::connect_from(attack::source(4, 0), address).unwrap())
        .collect();
    std::thread::sleep(Duration::from_millis(500));
    let closed_at_once = greedy
        .iter()
        .filter(|stream| {
            stream.set_nonblocking(true).unwrap();
            match std::io::Read::read(&mut &**stream, &mut [0u8; 1]) {
                Err(e) => e.kind() != std::io::ErrorKind::WouldBlock,
                Ok(_) => true,
            }
        })
        .count();
    assert_eq!(closed_at_once, 36);
    drop(greedy);

    // Half-open connections, 50 from each address (40 addresses for 2,000), held (and opened
    // again when the server's header timeout closes them) while everyone takes the study.
    let opening = std::time::Instant::now();
    let slow_clients = attack::SlowClients::start(address, slow, 50);
    let client = server.client();
    // The server holds them all at once (they are accepted within the 10 s header timeout).
    let open = || {
        let (_, admin) = client.get_admin("/api/admin/progress", &server.admin_token);
        admin["connections"]["open"].as_u64().unwrap()
    };
    while open() < slow as u64 && opening.elapsed() < Duration::from_secs(8) {
        std::thread::sleep(Duration::from_millis(100));
    }
    let held = open();
    // Every one of them has been accepted by now, so each header timeout runs from here at
    // the latest (the 2,000 connects alone can take seconds on a busy machine).
    let all_held = std::time::Instant::now();
    println!(
        "slow clients: {slow} opened in {:.2} s, {held} connections open on the server",
        opening.elapsed().as_secs_f64()
    );
    assert!(held >= slow as u64, "{held} open");
    let started = std::time::Instant::now();
    let results: Vec<(String, Acknowledged, Vec<Duration>)> = std::thread::scope(|scope| {
        let handles: Vec<_> = (0..PARTICIPANTS)
            .map(|i| {
                let client = server.client();
                let training = fixture.file.training.len();
                scope.spawn(move || {
                    let participant = format!("load{i:03}");
                    let token = client.new_session(&participant);
                    let mut acknowledged = Acknowledged::new();
                    let mut latencies = Vec::new();
                    let done = client.run_participant(
                        &participant,
                        &token,
                        training,
                        &mut acknowledged,
                        &mut |l| latencies.push(l),
                    );
                    assert_eq!(done, Ok(()), "{participant}");
                    (participant, acknowledged, latencies)
                })
            })
            .collect();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let study_seconds = started.elapsed().as_secs_f64();
    let mut latencies: Vec<Duration> = results.iter().flat_map(|r| r.2.iter().copied()).collect();
    latencies.sort();
    let percentile =
        |p: f64| latencies[((latencies.len() as f64 * p).ceil() as usize).min(latencies.len()) - 1];
    println!(
        "load test: {PARTICIPANTS} participants beside {slow} half-open connections, {} ratings in {study_seconds:.1} s; \
         rating request latency p50 {:.1} ms, p99 {:.1} ms, max {:.1} ms",
        latencies.len(),
        percentile(0.5).as_secs_f64() * 1e3,
        percentile(0.99).as_secs_f64() * 1e3,
        latencies.last().unwrap().as_secs_f64() * 1e3
    );

    // Balanced to within one completion: 200 participants over 4 playlists of 50.
    let (_, admin) = server
        .client()
        .get_admin("/api/admin/progress", &server.admin_token);
    let completed: Vec<u64> = admin["playlists"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["completed"].as_u64().unwrap())
        .collect();
    assert_eq!(completed.iter().sum::<u64>(), PARTICIPANTS as u64);
    assert!(
        completed.iter().max().unwrap() - completed.iter().min().unwrap() <= 1,
        "{completed:?}"
    );
    assert_eq!(admin["completions"].as_array().unwrap().len(), PARTICIPANTS);

    // The export holds exactly the acknowledged ratings: none lost, none twice.
    let exported = fixture.export();
    assert_eq!(exported.len(), PARTICIPANTS * 33);
    let mut seen = HashSet::new();
    let by_participant: HashMap<&str, &Acknowledged> =
        results.iter().map(|r| (r.0.as_str(), &r.1)).collect();
    for row in &exported {
        assert!(
            seen.insert((row["participant"].clone(), row["trial"].clone())),
            "duplicate {row:?}"
        );
        let score: i64 = row["score"].parse().unwrap();
        assert_eq!(
            by_participant[row["participant"].as_str()].get(&row["trial"]),
            Some(&score),
            "{row:?}"
        );
    }

    // Wait until the 10 s header timeout has closed each half-open connection (which was
    // opened again), with 2 s for the watcher's rounds over the 2,000.
    if let Some(wait) = Duration::from_millis(12_000).checked_sub(all_held.elapsed()) {
        std::thread::sleep(wait);
    }
    // SIGTERM with the slow connections still held: the server is gone within its 1 s grace
    // period (plus the time to write the last counts), not after the clients' 10 s timeout.
    let (report, held) = slow_clients.stop();
    let (stopping, status) = server.terminate();
    drop(held);
    println!(
        "slow clients: {} held, closed by the header timeout and reopened {} times; SIGTERM to exit {:.2} s",
        report.open,
        report.reopened,
        stopping.as_secs_f64()
    );
    assert!(slow == 0 || report.fewest_closes >= 1, "{report:?}");
    assert!(status.success(), "{status}");
    assert!(stopping < Duration::from_millis(2500), "{stopping:?}");
}

/// 200 participants at once: short videos, the default 10 s header timeout and a 1 s
/// shutdown grace period. They all come from 127.0.0.1, as if through the study's TLS proxy: its
/// connections are not bounded per address, and its requests get a high rate bound.
const LOAD_CONFIG: &str =
    "completions_per_playlist = 50\n[timings]\nplay_seconds = 0.2\ntraining_scale_seconds = 0\n\
[limits]\nrequests_per_minute_per_address = 100000\n[connections]\nshutdown_grace_seconds = 1\n\
[proxy]\ntrusted = [\"127.0.0.1\"]\n";

#[test]
fn a_killed_server_keeps_every_acknowledged_rating_and_participants_resume() {
    // The load test's 200 participants, killed under them.
    const PARTICIPANTS: usize = 200;
    let fixture = Fixture::new(4, LOAD_CONFIG);
    let mut server = Server::start(&fixture);
    let training = fixture.file.training.len();
    let participants: Vec<(String, String)> = (0..PARTICIPANTS)
        .map(|i| {
            let participant = format!("crash{i:02}");
            let token = server.client().new_session(&participant);
            (participant, token)
        })
        .collect();
    // Everyone rates until the server dies under them, once 1000 ratings (of 6600) are in.
    const KILL_AFTER: usize = 1000;
    let ratings = AtomicUsize::new(0);
    let acknowledged: Vec<Acknowledged> = std::thread::scope(|scope| {
        let handles: Vec<_> = participants
            .iter()
            .map(|(participant, token)| {
                let client = server.client();
                let ratings = &ratings;
                scope.spawn(move || {
                    let mut acknowledged = Acknowledged::new();
                    let mut count = |_| {
                        ratings.fetch_add(1, Ordering::SeqCst);
                    };
                    let outcome = client.run_participant(
                        participant,
                        token,
                        training,
                        &mut acknowledged,
                        &mut count,
                    );
                    assert!(outcome.is_err(), "{participant} finished before the kill");
                    acknowledged
                })
            })
            .collect();
        while ratings.load(Ordering::SeqCst) < KILL_AFTER
            && !handles.iter().all(|h| h.is_finished())
        {
            std::thread::sleep(Duration::from_millis(5));
        }
        server.kill_9();
        handles.into_iter().map(|h| h.join().unwrap()).collect()
    });
    let before: usize = acknowledged.iter().map(HashMap::len).sum();
    assert!(
        before >= KILL_AFTER,
        "{before} ratings acknowledged before the kill"
    );

    // Restarted on the same database: every acknowledged rating is there, each participant
    // resumes at their next pair (a rating in flight at the kill may have been stored unacknowledged).
    let server = Server::start(&fixture);
    let client = server.client();
    let mut resumed = Vec::new();
    for ((participant, token), acked) in participants.iter().zip(&acknowledged) {
        let (status, state) = client.get("/api/state", Some(token));
        assert_eq!(status, 200, "{participant}");
        let rated = state["rated"].as_u64().unwrap() as usize;
        assert!(
            rated == acked.len() || rated == acked.len() + 1,
            "{participant}: {rated} stored, {} acknowledged",
            acked.len()
        );
        resumed.push(rated);
    }
    let after_restart: HashMap<(String, String), i64> = fixture
        .export_all()
        .into_iter()
        .map(|r| {
            (
                (r["participant"].clone(), r["trial"].clone()),
                r["score"].parse().unwrap(),
            )
        })
        .collect();
    for ((participant, _), acked) in participants.iter().zip(&acknowledged) {
        for (trial, score) in acked {
            assert_eq!(
                after_restart.get(&(participant.clone(), trial.clone())),
                Some(score),
                "{participant} {trial} lost"
            );
        }
    }
    let unacknowledged = resumed
        .iter()
        .zip(&acknowledged)
        .filter(|(rated, acked)| **rated > acked.len())
        .count();

    // And they finish their playlists.
    std::thread::scope(|scope| {
        for ((participant, token), acked) in participants.iter().zip(&acknowledged) {
            let client = server.client();
            let mut acked = acked.clone();
            scope.spawn(move || {
                assert_eq!(
                    client.run_participant(participant, token, training, &mut acked, &mut |_| ()),
                    Ok(())
                )
            });
        }
    });
    let exported = fixture.export();
    assert_eq!(exported.len(), PARTICIPANTS * 33);
    let unique: HashSet<(&str, &str)> = exported
        .iter()
        .map(|r| (r["participant"].as_str(), r["trial"].as_str()))
        .collect();
    assert_eq!(unique.len(), exported.len());
    let (_, admin) = server
        .client()
        .get_admin("/api/admin/progress", &server.admin_token);
    let completed: Vec<u64> = admin["playlists"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["completed"].as_u64().unwrap())
        .collect();
    assert!(
        completed.iter().max().unwrap() - completed.iter().min().unwrap() <= 1,
        "{completed:?}"
    );
    println!(
        "crash test: {PARTICIPANTS} participants, {before} ratings acknowledged before kill -9, all present after the restart \
         ({unacknowledged} more stored whose answer the kill cut off); every participant resumed and finished"
    );
}

#[test]
fn export_writes_the_ratings_csv_of_completed_participants() {
    let fixture = Fixture::new(
        1,
        "[timings]\nplay_seconds = 0.05\ntraining_scale_seconds = 0\n",
    );
    let server = Server::start(&fixture);
    let client = server.client();
    let finished = client.new_session("finished");
    let mut acknowledged = Acknowledged::new();
    assert_eq!(
        client.run_participant(
            "finished",
            &finished,
            fixture.file.training.len(),
            &mut acknowledged,
            &mut |_| ()
        ),
        Ok(())
    );
    let partial = client.new_session("partial");
    client.pass_checks_and_training(&partial, fixture.file.training.len());

    let rows = fixture.export();
    assert_eq!(rows.len(), 33);
    let playlist = &fixture.file.playlists[0];
    for row in &rows {
        let trial = playlist
            .trials
            .iter()
            .find(|t| t.trial == row["trial"])
            .unwrap();
        assert_eq!(
            (row["participant"].as_str(), row["playlist"].as_str()),
            ("finished", playlist.id.as_str())
        );
        assert_eq!(
            (row["stimulus"].as_str(), row["kind"].as_str()),
            (trial.stimulus.as_str(), trial.kind.as_str())
        );
        assert_eq!(
            row["score"].parse::<i64>().unwrap(),
            acknowledged[&row["trial"]]
        );
        assert!(
            row["time"].ends_with('Z') && row["time"].len() == 24,
            "{}",
            row["time"]
        );
    }
    // The rows follow the participant's showing order, which is the seeded shuffle.
    let shown: Vec<&str> = rows.iter().map(|r| r["trial"].as_str()).collect();
    let expected: Vec<&str> = tmqa_study_server::trial_order(&playlist.trials, "finished")
        .into_iter()
        .map(|i| playlist.trials[i].trial.as_str())
        .collect();
    assert_eq!(shown, expected);

    // A database that is not there, or not a study's, is bad input (exit code 3).
    let missing = fixture.run_export(&[
        "--db",
        fixture.dir.path().join("none.sqlite").to_str().unwrap(),
    ]);
    assert_eq!(missing.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&missing.stderr).contains("none.sqlite: no such database"));
    // The database is an input: the export never overwrites it.
    let db = fixture.dir.path().join("study.sqlite");
    let onto_db = fixture.run_export(&["--db", db.to_str().unwrap(), "-o", db.to_str().unwrap()]);
    assert_eq!(onto_db.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&onto_db.stderr).contains("is an input of this command"));
    assert_eq!(fixture.export().len(), 33);

    // What `export` writes is what `tmqa mos` reads: one MOS row per rated stimulus.
    let ratings = fixture.dir.path().join("ratings.csv");
    let exported = fixture.run_export(&[
        "--db",
        db.to_str().unwrap(),
        "-o",
        ratings.to_str().unwrap(),
    ]);
    assert_eq!(
        exported.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&exported.stderr)
    );
    let mos = fixture.dir.path().join("mos.csv");
    common::ok(common::tmqa(&[
        "mos",
        ratings.to_str().unwrap(),
        "-o",
        mos.to_str().unwrap(),
    ]));
    let table = std::fs::read_to_string(&mos).unwrap();
    for row in rows.iter().filter(|r| r["kind"] == "stimulus") {
        assert!(
            table.contains(&format!("\"{}\"", row["stimulus"])) || table.contains(&row["stimulus"]),
            "{} not in {table}",
            row["stimulus"]
        );
    }
    assert!(table.lines().next().unwrap().contains("MOS"), "{table}");
}

#[test]
fn serve_refuses_a_missing_video_impossible_timings_and_a_foreign_database() {
    // The fixture's videos last 1 s; the paper's default play_seconds is 8.
    let fixture = Fixture::new(1, "");
    let output = fixture.run_serve(&[]);
    assert_eq!(output.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&output.stderr)
        .contains("play_seconds 8 is longer than the videos (1 s in the playlist file)"));

    let fixture = Fixture::new(1, "[timings]\nplay_seconds = 1.0\n");
    std::fs::remove_file(fixture.videos().join(&fixture.file.videos[1])).unwrap();
    let output = fixture.run_serve(&[]);
    assert_eq!(output.status.code(), Some(3));
    assert!(
        String::from_utf8_lossy(&output.stderr).contains("is listed but missing"),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );

    let fixture = Fixture::new(1, "[timings]\nplay_seconds = 1.0\n");
    drop(Server::start(&fixture));
    let mut other = fixture.file.clone();
    other.playlists[0].id = "another".into();
    std::fs::write(
        fixture.dir.path().join("playlists.json"),
        serde_json::to_string(&other).unwrap(),
    )
    .unwrap();
    let output = fixture.run_serve(&[]);
    assert_eq!(output.status.code(), Some(3));
    assert!(String::from_utf8_lossy(&output.stderr)
        .contains("belongs to a study with another playlist file"));
}

#[test]
fn serve_refuses_a_video_shorter_than_play_seconds_and_an_id_outside_the_character_set() {
    let fixture = Fixture::new(1, "[timings]\nplay_seconds = 1.0\n");
    // The duration read from the container is ffprobe's.
    let video = fixture.videos().join(&fixture.file.videos[0]);
    let probed = std::process::Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-show_entries",
            "format=duration",
            "-of",
            "csv=p=0",
        ])
        .arg(&video)
        .output()
        .unwrap();
    let ffprobe: f64 = String::from_utf8_lossy(&probed.stdout)
        .trim()
        .parse()
        .unwrap();
    let read = tmqa_study_server::video_duration_seconds(&video).unwrap();
    assert!(
        (read - ffprobe).abs() < 1e-3 && (read - 1.0).abs() < 0.05,
        "{read} vs {ffprobe}"
    );

    // `tmqa videos --frames 12` makes half-second videos; the playlist file still says 1 s.
    let short = fixture.videos().join(&fixture.file.videos[3]);
    fixture::encode_video(&short, 0.5, "null");
    let output = fixture.run_serve(&[]);
    assert_eq!(output.status.code(), Some(3));
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert!(
        stderr.contains(&format!(
            "{}: the video lasts 0.50 s, less than play_seconds 1",
            short.display()
        )),
        "{stderr}"
    );
    fixture::encode_video(&short, 1.0, "null");

    // A hand-made playlist whose trial id has a comma: refused before any participant stalls on it.
    let mut comma = fixture.file.clone();
    comma.playlists[0].trials[4].trial = "t04,x".into();
    fixture.write_playlists(&comma);
    let output = fixture.run_serve(&[]);
    assert_eq!(output.status.code(), Some(3));
    assert!(
        String::from_utf8_lossy(&output.stderr).contains(
            "playlist p000: trial id \"t04,x\": ids must be 1-64 ASCII letters, digits, '-', '_' or '.'"
        ),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
}

#[test]
fn the_admin_releases_or_resets_a_participant_who_lost_their_session() {
    let fixture = Fixture::new(
        1,
        "[timings]\nplay_seconds = 0.05\ntraining_scale_seconds = 0\n",
    );
    let server = Server::start(&fixture);
    let client = server.client();
    let admin = |participant: &str, action: &str, token: &str| {
        client.post_admin(
            "/api/admin/participant",
            token,
            &json!({"participant": participant, "action": action}),
        )
    };
    // Carol rates two pairs, then clears her browser's storage: a new arrival is refused.
    let carol = client.new_session("carol");
    let state = client.pass_checks_and_training(&carol, fixture.file.training.len());
    for trial in &state["trials"].as_array().unwrap()[..2] {
        let id = trial["trial"].as_str().unwrap();
        assert_eq!(
            client
                .post("/api/trial/start", Some(&carol), &json!({"trial": id}))
                .0,
            200
        );
        std::thread::sleep(Duration::from_millis(60));
        let rated = client.post(
            "/api/rating",
            Some(&carol),
            &json!({"trial": id, "score": 4, "reference_played_ms": 50, "stimulus_played_ms": 50}),
        );
        assert_eq!(rated.0, 200, "{}", rated.1);
    }
    let arrival = json!({"participant": "carol", "consent": true});
    assert_eq!(client.post("/api/session", None, &arrival).0, 409);
    // Only the admin may release her.
    assert_eq!(admin("carol", "release", "wrong").0, 401);
    assert_eq!(admin("nobody", "release", &server.admin_token).0, 409);
    assert_eq!(admin("carol", "release", &server.admin_token).0, 200);
    // The old token no longer works; her next arrival continues at her third pair.
    assert_eq!(client.get("/api/state", Some(&carol)).0, 401);
    let again = client.new_session("carol");
    let (_, resumed) = client.get("/api/state", Some(&again));
    assert_eq!(
        (&resumed["stage"], &resumed["rated"]),
        (&json!("test"), &json!(2))
    );
    assert_eq!(
        client.post("/api/session", None, &arrival).0,
        409,
        "released once"
    );

    // Reset: Dave's unfinished session and ratings are deleted and he starts from the consent.
    let dave = client.new_session("dave");
    client.pass_checks_and_training(&dave, fixture.file.training.len());
    assert_eq!(admin("dave", "reset", &server.admin_token).0, 200);
    assert_eq!(client.get("/api/state", Some(&dave)).0, 401);
    let fresh = client.new_session("dave");
    let (_, state) = client.get("/api/state", Some(&fresh));
    assert_eq!(
        (&state["stage"], &state["rated"]),
        (&json!("checks"), &json!(0))
    );

    // A participant who finished keeps their ratings: reset is refused.
    let mut acknowledged = Acknowledged::new();
    let token = client.new_session("erin");
    assert_eq!(
        client.run_participant(
            "erin",
            &token,
            fixture.file.training.len(),
            &mut acknowledged,
            &mut |_| ()
        ),
        Ok(())
    );
    let (status, refused) = admin("erin", "reset", &server.admin_token);
    assert_eq!(status, 409);
    assert!(
        refused["error"]
            .as_str()
            .unwrap()
            .contains("has finished the study"),
        "{refused}"
    );
    assert_eq!(fixture.export().len(), 33);
}
