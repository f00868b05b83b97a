//! The study's SQLite database: sessions, ratings, device-check rejections, the counts of
//! refused requests and the videos' opaque ids.
//!
//! Durability: the database is in WAL mode with `synchronous = FULL`, so every commit is
//! fsynced to the write-ahead log before the server answers. A rating that got its answer is
//! therefore on disk even if the process is killed (`kill -9`) or the machine loses power the
//! next instant; NORMAL would already survive a process kill (the log is in the OS cache) but
//! not a power cut.

use std::collections::HashMap;
use std::path::Path;

use rusqlite::{params, Connection, OpenFlags, OptionalExtension};
use tmqa_study::{Rating, TrialKind};

use crate::clock::rfc3339_ms;
use crate::refusals::{Changes, RefusalCount, RefusalKey};
use crate::ServerError;

const SCHEMA: &str = "
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS sessions (
    id INTEGER PRIMARY KEY,
    token TEXT NOT NULL UNIQUE,
    participant TEXT NOT NULL UNIQUE,
    created_ms INTEGER NOT NULL,
    last_seen_ms INTEGER NOT NULL,
    device TEXT,
    playlist TEXT,
    trial_order TEXT,
    training_seen INTEGER NOT NULL DEFAULT 0,
    current_trial TEXT,
    current_started_ms INTEGER,
    current_starts INTEGER NOT NULL DEFAULT 0,
    completed_ms INTEGER,
    completion_code TEXT
);
CREATE TABLE IF NOT EXISTS ratings (
    session INTEGER NOT NULL REFERENCES sessions(id),
    position INTEGER NOT NULL,
    trial TEXT NOT NULL,
    stimulus TEXT NOT NULL,
    kind TEXT NOT NULL,
    score INTEGER NOT NULL CHECK (score BETWEEN 1 AND 5),
    started_ms INTEGER NOT NULL,
    rated_ms INTEGER NOT NULL,
    starts INTEGER NOT NULL,
    reference_played_ms INTEGER NOT NULL,
    stimulus_played_ms INTEGER NOT NULL,
    fullscreen_exits INTEGER NOT NULL,
    PRIMARY KEY (session, trial),
    UNIQUE (session, position)
);
CREATE TABLE IF NOT EXISTS rejections (
    id INTEGER PRIMARY KEY,
    session INTEGER NOT NULL REFERENCES sessions(id),
    time_ms INTEGER NOT NULL,
    reason TEXT NOT NULL,
    device TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS refused_requests (
    source TEXT NOT NULL,
    route TEXT NOT NULL,
    participant TEXT NOT NULL,
    kind TEXT NOT NULL,
    count INTEGER NOT NULL,
    first_ms INTEGER NOT NULL,
    last_ms INTEGER NOT NULL,
    reason TEXT NOT NULL,
    PRIMARY KEY (source, route, participant, kind)
);
CREATE TABLE IF NOT EXISTS videos (path TEXT PRIMARY KEY, id TEXT NOT NULL UNIQUE);
";

/// Columns added to `sessions` since its first version, added to an older database on open:
/// when the session's current step began (the checks passed, a training pair ended), and
/// when the admin released it.
const ADDED_SESSION_COLUMNS: [(&str, &str); 2] =
    [("step_started_ms", "INTEGER"), ("released_ms", "INTEGER")];

/// One participant's session as stored.
#[derive(Debug, Clone)]
pub struct Session {
    pub id: i64,
    pub participant: String,
    pub playlist: Option<String>,
    /// Trial ids in the participant's order, once a playlist is assigned.
    pub trial_order: Vec<String>,
    pub training_seen: usize,
    pub current_trial: Option<String>,
    pub current_started_ms: Option<i64>,
    pub current_starts: u32,
    /// When the current training step began: the checks passed or the previous pair ended.
    pub step_started_ms: Option<i64>,
    pub rated: usize,
    pub completion_code: Option<String>,
}

/// A rating as the server stores it, with what the checks measured.
pub struct NewRating<'a> {
    pub trial: &'a str,
    pub stimulus: &'a str,
    pub kind: TrialKind,
    pub score: u8,
    pub started_ms: i64,
    pub rated_ms: i64,
    pub reference_played_ms: i64,
    pub stimulus_played_ms: i64,
    pub fullscreen_exits: u32,
}

/// Per-playlist counts for balancing and for the admin page.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct PlaylistCounts {
    pub completed: u32,
    pub in_progress: u32,
}

#[derive(Debug, serde::Serialize)]
pub struct Completion {
    pub participant: String,
    pub playlist: String,
    pub completion_code: String,
    pub time: String,
}

/// Which sessions' ratings an export includes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExportScope {
    /// Only participants who rated their whole playlist (what `tmqa mos` expects).
    Completed,
    /// Every stored rating, finished sessions or not.
    All,
}

pub struct Store {
    connection: Connection,
    path: String,
}

/// The error of a failed statement on the database at `path`, for when a transaction holds
/// the connection.
fn database_error(path: &str) -> impl Fn(rusqlite::Error) -> ServerError + Copy + '_ {
    move |source| ServerError::Database {
        path: path.to_string(),
        source,
    }
}

impl Store {
    /// Opens (creating if needed) the database of the study whose playlist file has the
    /// given fingerprint; a database made for another playlist file is refused.
    pub fn open(path: &Path, playlist_fingerprint: &str) -> Result<Store, ServerError> {
        let shown = path.display().to_string();
        let database = database_error(&shown);
        let connection = Connection::open(path).map_err(database)?;
        connection
            .execute_batch("PRAGMA journal_mode = WAL; PRAGMA synchronous = FULL; PRAGMA foreign_keys = ON; PRAGMA busy_timeout = 5000;")
            .map_err(database)?;
        connection.execute_batch(SCHEMA).map_err(database)?;
        for (column, kind) in ADDED_SESSION_COLUMNS {
            let present: bool = connection
                .query_row(
                    "SELECT COUNT(*) FROM pragma_table_info('sessions') WHERE name = ?1",
                    [column],
                    |row| row.get(0),
                )
                .map_err(database)?;
            if !present {
                connection
                    .execute_batch(&format!("ALTER TABLE sessions ADD COLUMN {column} {kind}"))
                    .map_err(database)?;
            }
        }
        let stored: Option<String> = connection
            .query_row(
                "SELECT value FROM meta WHERE key = 'playlist_fingerprint'",
                [],
                |row| row.get(0),
            )
            .optional()
            .map_err(database)?;
        match stored {
            None => {
                connection
                    .execute(
                        "INSERT INTO meta (key, value) VALUES ('playlist_fingerprint', ?1)",
                        [playlist_fingerprint],
                    )
                    .map_err(database)?;
            }
            Some(stored) if stored != playlist_fingerprint => {
                return Err(ServerError::Input(format!(
                    "{shown}: this database belongs to a study with another playlist file; use a new --db"
                )));
            }
            Some(_) => {}
        }
        Ok(Store {
            connection,
            path: shown,
        })
    }

    fn error(&self, source: rusqlite::Error) -> ServerError {
        ServerError::Database {
            path: self.path.clone(),
            source,
        }
    }

    /// Every live session's token and participant, to tell a live session from a guessed
    /// one before the database is asked.
    pub fn tokens(&self) -> Result<Vec<(String, String)>, ServerError> {
        self.text_pairs("SELECT token, participant FROM sessions WHERE released_ms IS NULL")
    }

    /// The rows of a query of two text columns.
    fn text_pairs<T: FromIterator<(String, String)>>(&self, sql: &str) -> Result<T, ServerError> {
        let mut statement = self.connection.prepare(sql).map_err(|e| self.error(e))?;
        let rows = statement
            .query_map([], |row| Ok((row.get(0)?, row.get(1)?)))
            .and_then(Iterator::collect);
        rows.map_err(|e| self.error(e))
    }

    /// Each video's opaque id, made by `new_id` the first time the study starts and kept, so
    /// a restart keeps the browsers' cached videos valid.
    pub fn video_ids(
        &self,
        videos: &[String],
        mut new_id: impl FnMut() -> Result<String, ServerError>,
    ) -> Result<HashMap<String, String>, ServerError> {
        let mut ids: HashMap<String, String> = self.text_pairs("SELECT path, id FROM videos")?;
        for video in videos {
            if !ids.contains_key(video) {
                let id = new_id()?;
                self.connection
                    .execute(
                        "INSERT INTO videos (path, id) VALUES (?1, ?2)",
                        params![video, id],
                    )
                    .map_err(|e| self.error(e))?;
                ids.insert(video.clone(), id);
            }
        }
        Ok(ids)
    }

    /// A new session, or the participant's released one taken over with the new token;
    /// `None` if the participant already has a session.
    pub fn create_session(
        &self,
        participant: &str,
        token: &str,
        now_ms: i64,
    ) -> Result<Option<Session>, ServerError> {
        let inserted = self
            .connection
            .execute(
                "INSERT INTO sessions (token, participant, created_ms, last_seen_ms) VALUES (?1, ?2, ?3, ?3)
                 ON CONFLICT (participant) DO UPDATE SET token = excluded.token, released_ms = NULL, last_seen_ms = excluded.last_seen_ms
                 WHERE sessions.released_ms IS NOT NULL",
                params![token, participant, now_ms],
            )
            .map_err(|e| self.error(e))?;
        if inserted == 0 {
            return Ok(None);
        }
        self.session(token)
    }

    pub fn session(&self, token: &str) -> Result<Option<Session>, ServerError> {
        let row = self
            .connection
            .query_row(
                "SELECT id, participant, playlist, trial_order, training_seen, current_trial, current_started_ms, current_starts,
                        completion_code, (SELECT COUNT(*) FROM ratings WHERE session = sessions.id), step_started_ms
                 FROM sessions WHERE token = ?1 AND released_ms IS NULL",
                [token],
                |row| {
                    let order: Option<String> = row.get(3)?;
                    Ok(Session {
                        id: row.get(0)?,
                        participant: row.get(1)?,
                        playlist: row.get(2)?,
                        trial_order: order.map(|o| o.split(',').map(String::from).collect()).unwrap_or_default(),
                        training_seen: row.get::<_, i64>(4)? as usize,
                        current_trial: row.get(5)?,
                        current_started_ms: row.get(6)?,
                        current_starts: row.get(7)?,
                        completion_code: row.get(8)?,
                        rated: row.get::<_, i64>(9)? as usize,
                        step_started_ms: row.get(10)?,
                    })
                },
            )
            .optional();
        row.map_err(|e| self.error(e))
    }

    pub fn record_rejection(
        &self,
        session: i64,
        reason: &str,
        device: &str,
        now_ms: i64,
    ) -> Result<(), ServerError> {
        self.connection
            .execute(
                "INSERT INTO rejections (session, time_ms, reason, device) VALUES (?1, ?2, ?3, ?4)",
                params![session, now_ms, reason, device],
            )
            .map_err(|e| self.error(e))?;
        Ok(())
    }

    /// Completed and in-progress (active since `active_since_ms`) sessions per playlist id.
    pub fn playlist_counts(
        &self,
        active_since_ms: i64,
    ) -> Result<HashMap<String, PlaylistCounts>, ServerError> {
        let mut statement = self
            .connection
            .prepare(
                "SELECT playlist, SUM(completed_ms IS NOT NULL), SUM(completed_ms IS NULL AND last_seen_ms >= ?1)
                 FROM sessions WHERE playlist IS NOT NULL GROUP BY playlist",
            )
            .map_err(|e| self.error(e))?;
        let rows = statement
            .query_map([active_since_ms], |row| {
                Ok((
                    row.get::<_, String>(0)?,
                    PlaylistCounts {
                        completed: row.get(1)?,
                        in_progress: row.get(2)?,
                    },
                ))
            })
            .and_then(Iterator::collect);
        rows.map_err(|e| self.error(e))
    }

    /// Gives the session its playlist and trial order and stores its device facts.
    pub fn assign(
        &self,
        session: i64,
        playlist: &str,
        trial_order: &[&str],
        device: &str,
        now_ms: i64,
    ) -> Result<(), ServerError> {
        self.connection
            .execute(
                "UPDATE sessions SET playlist = ?2, trial_order = ?3, device = ?4, last_seen_ms = ?5, step_started_ms = ?5 WHERE id = ?1 AND playlist IS NULL",
                params![session, playlist, trial_order.join(","), device, now_ms],
            )
            .map_err(|e| self.error(e))?;
        Ok(())
    }

    pub fn training_seen(&self, session: i64, seen: usize, now_ms: i64) -> Result<(), ServerError> {
        self.connection
            .execute(
                "UPDATE sessions SET training_seen = ?2, last_seen_ms = ?3, step_started_ms = ?3 WHERE id = ?1",
                params![session, seen as i64, now_ms],
            )
            .map_err(|e| self.error(e))?;
        Ok(())
    }

    /// Records that a trial's videos started; a trial started again (after a reload) counts its starts.
    pub fn start_trial(
        &self,
        session: &Session,
        trial: &str,
        now_ms: i64,
    ) -> Result<(), ServerError> {
        let starts = if session.current_trial.as_deref() == Some(trial) {
            session.current_starts + 1
        } else {
            1
        };
        self.connection
            .execute(
                "UPDATE sessions SET current_trial = ?2, current_started_ms = ?3, current_starts = ?4, last_seen_ms = ?3 WHERE id = ?1",
                params![session.id, trial, now_ms, starts],
            )
            .map_err(|e| self.error(e))?;
        Ok(())
    }

    /// Stores a rating and, with the playlist's last one, the completion, in one transaction.
    /// Returns false (storing nothing) if the trial was already rated.
    pub fn add_rating(
        &mut self,
        session: &Session,
        rating: &NewRating,
        completion_code: Option<&str>,
    ) -> Result<bool, ServerError> {
        let database = database_error(&self.path);
        let transaction = self.connection.transaction().map_err(database)?;
        let inserted = transaction
            .execute(
                "INSERT INTO ratings (session, position, trial, stimulus, kind, score, started_ms, rated_ms, starts,
                                      reference_played_ms, stimulus_played_ms, fullscreen_exits)
                 VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8, ?9, ?10, ?11, ?12) ON CONFLICT DO NOTHING",
                params![
                    session.id,
                    session.rated as i64,
                    rating.trial,
                    rating.stimulus,
                    rating.kind.as_str(),
                    rating.score,
                    rating.started_ms,
                    rating.rated_ms,
                    session.current_starts,
                    rating.reference_played_ms,
                    rating.stimulus_played_ms,
                    rating.fullscreen_exits
                ],
            )
            .map_err(database)?;
        if inserted == 0 {
            return Ok(false);
        }
        transaction
            .execute(
                "UPDATE sessions SET current_trial = NULL, current_started_ms = NULL, current_starts = 0, last_seen_ms = ?2,
                        completed_ms = CASE WHEN ?3 IS NULL THEN NULL ELSE ?2 END, completion_code = ?3 WHERE id = ?1",
                params![session.id, rating.rated_ms, completion_code],
            )
            .map_err(database)?;
        transaction.commit().map_err(database)?;
        Ok(true)
    }

    /// The participant's session id, token and whether they finished, if they have one.
    fn participant_session(
        &self,
        participant: &str,
    ) -> Result<Option<(i64, String, bool)>, ServerError> {
        self.connection
            .query_row(
                "SELECT id, token, completed_ms IS NOT NULL FROM sessions WHERE participant = ?1",
                [participant],
                |row| Ok((row.get(0)?, row.get(1)?, row.get(2)?)),
            )
            .optional()
            .map_err(|e| self.error(e))
    }

    /// Releases the participant's session: its token stops working and their next arrival
    /// takes the session over where it was. The old token, or why not.
    pub fn release(&self, participant: &str) -> Result<Result<String, String>, ServerError> {
        let Some((id, token, _)) = self.participant_session(participant)? else {
            return Ok(Err("no such participant".into()));
        };
        // The column is unique and never empty: an unguessable placeholder until the next arrival.
        self.connection
            .execute(
                "UPDATE sessions SET released_ms = ?2, token = 'released-' || id || '-' || hex(randomblob(16)) WHERE id = ?1",
                params![id, crate::clock::now_ms()],
            )
            .map_err(|e| self.error(e))?;
        Ok(Ok(token))
    }

    /// Deletes an unfinished session with its ratings and check rejections. The old token,
    /// or why not (a finished participant's ratings are the study's data).
    pub fn reset(&mut self, participant: &str) -> Result<Result<String, String>, ServerError> {
        let Some((id, token, completed)) = self.participant_session(participant)? else {
            return Ok(Err("no such participant".into()));
        };
        if completed {
            return Ok(Err(
                "has finished the study; their ratings are kept (release them instead)".into(),
            ));
        }
        let database = database_error(&self.path);
        let transaction = self.connection.transaction().map_err(database)?;
        for table in ["ratings", "rejections"] {
            transaction
                .execute(&format!("DELETE FROM {table} WHERE session = ?1"), [id])
                .map_err(database)?;
        }
        transaction
            .execute("DELETE FROM sessions WHERE id = ?1", [id])
            .map_err(database)?;
        transaction.commit().map_err(database)?;
        Ok(Ok(token))
    }

    /// The refusal log as stored, and how many refusals it could not keep.
    pub fn refusal_counts(&self) -> Result<(Vec<(RefusalKey, RefusalCount)>, u64), ServerError> {
        let mut statement = self
            .connection
            .prepare("SELECT source, route, participant, kind, count, first_ms, last_ms, reason FROM refused_requests")
            .map_err(|e| self.error(e))?;
        let rows = statement
            .query_map([], |row| {
                Ok((
                    RefusalKey {
                        source: row.get(0)?,
                        route: row.get(1)?,
                        participant: row.get(2)?,
                        kind: row.get(3)?,
                    },
                    RefusalCount {
                        count: row.get(4)?,
                        first_ms: row.get(5)?,
                        last_ms: row.get(6)?,
                        reason: row.get(7)?,
                    },
                ))
            })
            .and_then(Iterator::collect);
        let rows = rows.map_err(|e| self.error(e))?;
        let dropped: Option<String> = self
            .connection
            .query_row(
                "SELECT value FROM meta WHERE key = 'refusals_dropped'",
                [],
                |row| row.get(0),
            )
            .optional()
            .map_err(|e| self.error(e))?;
        Ok((rows, dropped.and_then(|d| d.parse().ok()).unwrap_or(0)))
    }

    /// Writes the refusal log's changes in one transaction.
    pub fn save_refusals(&mut self, changes: &Changes) -> Result<(), ServerError> {
        let database = database_error(&self.path);
        let transaction = self.connection.transaction().map_err(database)?;
        for (key, row) in &changes.rows {
            transaction
                .execute(
                    "INSERT INTO refused_requests (source, route, participant, kind, count, first_ms, last_ms, reason)
                     VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, ?8)
                     ON CONFLICT (source, route, participant, kind) DO UPDATE SET count = excluded.count, last_ms = excluded.last_ms, reason = excluded.reason",
                    params![key.source, key.route, key.participant, key.kind, row.count, row.first_ms, row.last_ms, row.reason],
                )
                .map_err(database)?;
        }
        if let Some(dropped) = changes.dropped {
            transaction
                .execute(
                    "INSERT INTO meta (key, value) VALUES ('refusals_dropped', ?1) ON CONFLICT (key) DO UPDATE SET value = excluded.value",
                    [dropped.to_string()],
                )
                .map_err(database)?;
        }
        transaction.commit().map_err(database)
    }

    pub fn completions(&self) -> Result<Vec<Completion>, ServerError> {
        let mut statement = self
            .connection
            .prepare("SELECT participant, playlist, completion_code, completed_ms FROM sessions WHERE completed_ms IS NOT NULL ORDER BY completed_ms")
            .map_err(|e| self.error(e))?;
        let rows = statement
            .query_map([], |row| {
                Ok(Completion {
                    participant: row.get(0)?,
                    playlist: row.get(1)?,
                    completion_code: row.get(2)?,
                    time: rfc3339_ms(row.get(3)?),
                })
            })
            .and_then(Iterator::collect);
        rows.map_err(|e| self.error(e))
    }

    /// Device-check rejections counted by reason.
    pub fn rejection_counts(&self) -> Result<Vec<(String, u32)>, ServerError> {
        let mut statement = self
            .connection
            .prepare("SELECT reason, COUNT(*) FROM rejections GROUP BY reason ORDER BY reason")
            .map_err(|e| self.error(e))?;
        let rows = statement
            .query_map([], |row| Ok((row.get(0)?, row.get(1)?)))
            .and_then(Iterator::collect);
        rows.map_err(|e| self.error(e))
    }
}

/// The stored ratings as ratings-CSV rows, by participant then showing order. The database
/// is opened read-only, so a running server keeps serving.
pub fn export_ratings(path: &Path, scope: ExportScope) -> Result<Vec<Rating>, ServerError> {
    let shown = path.display().to_string();
    if !path.is_file() {
        return Err(ServerError::Input(format!("{shown}: no such database")));
    }
    let database = database_error(&shown);
    let connection =
        Connection::open_with_flags(path, OpenFlags::SQLITE_OPEN_READ_ONLY).map_err(database)?;
    let has_ratings: bool = connection
        .query_row(
            "SELECT COUNT(*) FROM sqlite_master WHERE type = 'table' AND name = 'ratings'",
            [],
            |row| row.get(0),
        )
        .map_err(database)?;
    if !has_ratings {
        return Err(ServerError::Input(format!(
            "{shown}: not a tmqa study database (no ratings table)"
        )));
    }
    let mut statement = connection
        .prepare(
            "SELECT s.participant, s.playlist, r.trial, r.stimulus, r.kind, r.score, r.rated_ms
             FROM ratings r JOIN sessions s ON s.id = r.session
             WHERE ?1 OR s.completed_ms IS NOT NULL
             ORDER BY s.participant, r.position",
        )
        .map_err(database)?;
    let rows = statement
        .query_map([scope == ExportScope::All], |row| {
            let kind: String = row.get(4)?;
            Ok(Rating {
                participant: row.get(0)?,
                playlist: row.get(1)?,
                trial: row.get(2)?,
                stimulus: row.get(3)?,
                kind: TrialKind::parse(&kind).ok_or_else(|| {
                    rusqlite::Error::FromSqlConversionFailure(
                        4,
                        rusqlite::types::Type::Text,
                        format!("unknown trial kind {kind:?}").into(),
                    )
                })?,
                score: row.get(5)?,
                time: rfc3339_ms(row.get(6)?),
            })
        })
        .and_then(Iterator::collect);
    rows.map_err(database)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_database_commits_durably_and_belongs_to_one_playlist_file() {
        let dir = std::env::temp_dir().join(format!("tmqa-store-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("study.sqlite");
        let store = Store::open(&path, "fingerprint-a").unwrap();
        let journal: String = store
            .connection
            .query_row("PRAGMA journal_mode", [], |row| row.get(0))
            .unwrap();
        let synchronous: i64 = store
            .connection
            .query_row("PRAGMA synchronous", [], |row| row.get(0))
            .unwrap();
        assert_eq!(
            (journal.as_str(), synchronous),
            ("wal", 2),
            "WAL with synchronous = FULL (2)"
        );
        assert!(store.create_session("p1", "token1", 0).unwrap().is_some());
        assert!(
            store.create_session("p1", "token2", 0).unwrap().is_none(),
            "one session per participant id"
        );
        drop(store);
        assert!(Store::open(&path, "fingerprint-a")
            .unwrap()
            .session("token1")
            .unwrap()
            .is_some());
        let foreign = Store::open(&path, "fingerprint-b").err().unwrap();
        assert!(
            foreign.to_string().contains("another playlist file"),
            "{foreign}"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
