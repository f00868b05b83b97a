//! The log of refused requests, bounded whatever clients send. Refusals are counted per
//! source, route, participant and kind of refusal (count, first and last seen, the latest
//! reason), every text field is cut short and stripped of control characters, and past
//! `max_refusal_sources` rows a refusal of a new kind is only counted. A flood from one
//! source is therefore one row and one log line, however long it lasts; a flood spread over
//! many sources stops growing the log at the cap.
//!
//! The counts live in memory (what the admin page shows) and are written to the database
//! once a second in one transaction, so a flood costs no disk write per request.

use std::collections::{HashMap, HashSet};
use std::sync::{Mutex, MutexGuard};

use crate::clock::rfc3339_ms;

/// Longest kept route, participant and kind of refusal, in characters.
const MAX_FIELD_CHARS: usize = 100;
/// Longest kept reason (it may quote what the client sent).
const MAX_REASON_CHARS: usize = 200;

#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct RefusalKey {
    pub source: String,
    pub route: String,
    /// Empty for a request without a session.
    pub participant: String,
    pub kind: String,
}

#[derive(Debug, Clone, PartialEq)]
pub struct RefusalCount {
    pub count: u64,
    pub first_ms: i64,
    pub last_ms: i64,
    pub reason: String,
}

/// A row of the admin page's refusal table.
#[derive(Debug, serde::Serialize)]
pub struct Refusal {
    pub first: String,
    pub last: String,
    pub count: u64,
    pub source: String,
    pub route: String,
    pub participant: String,
    pub reason: String,
}

#[derive(Default)]
struct Log {
    rows: HashMap<RefusalKey, RefusalCount>,
    /// Rows changed since the last write to the database.
    dirty: HashSet<RefusalKey>,
    /// Refusals of a new kind once the log was full.
    dropped: u64,
    dropped_dirty: bool,
}

pub struct RefusalLog {
    log: Mutex<Log>,
    cap: usize,
}

/// What changed since the last write: rows to upsert and the dropped count.
pub struct Changes {
    pub rows: Vec<(RefusalKey, RefusalCount)>,
    pub dropped: Option<u64>,
}

impl RefusalLog {
    /// The log as the database holds it.
    pub fn new(cap: usize, rows: Vec<(RefusalKey, RefusalCount)>, dropped: u64) -> RefusalLog {
        RefusalLog {
            log: Mutex::new(Log {
                rows: rows.into_iter().collect(),
                dropped,
                ..Log::default()
            }),
            cap,
        }
    }

    fn lock(&self) -> MutexGuard<'_, Log> {
        self.log.lock().unwrap_or_else(|p| p.into_inner())
    }

    /// Counts one refused request. The first of its kind from its source is also written to
    /// standard error; so is the moment the log fills.
    pub fn note(
        &self,
        source: &str,
        route: &str,
        participant: Option<&str>,
        kind: &str,
        reason: &str,
        now_ms: i64,
    ) {
        let key = RefusalKey {
            source: clean(source, MAX_FIELD_CHARS),
            route: clean(route, MAX_FIELD_CHARS),
            participant: clean(participant.unwrap_or(""), MAX_FIELD_CHARS),
            kind: clean(kind, MAX_FIELD_CHARS),
        };
        let reason = clean(reason, MAX_REASON_CHARS);
        let mut log = self.lock();
        if let Some(row) = log.rows.get_mut(&key) {
            row.count += 1;
            row.last_ms = now_ms;
            row.reason = reason;
            log.dirty.insert(key);
            return;
        }
        if log.rows.len() >= self.cap {
            log.dropped += 1;
            log.dropped_dirty = true;
            if log.dropped == 1 {
                eprintln!(
                    "refusal log full ({} rows): refusals of a new kind are now only counted",
                    self.cap
                );
            }
            return;
        }
        eprintln!(
            "refused: {} {} {}: {reason}",
            key.source,
            key.route,
            if key.participant.is_empty() {
                "-"
            } else {
                &key.participant
            }
        );
        log.rows.insert(
            key.clone(),
            RefusalCount {
                count: 1,
                first_ms: now_ms,
                last_ms: now_ms,
                reason,
            },
        );
        log.dirty.insert(key);
    }

    /// Takes what changed since the last call, for the database.
    pub fn take_changes(&self) -> Changes {
        let mut log = self.lock();
        let dirty = std::mem::take(&mut log.dirty);
        let rows = dirty
            .into_iter()
            .filter_map(|key| log.rows.get(&key).cloned().map(|row| (key, row)))
            .collect();
        let dropped = std::mem::take(&mut log.dropped_dirty).then_some(log.dropped);
        Changes { rows, dropped }
    }

    /// The `limit` most recently seen rows, newest first, and the dropped count.
    pub fn latest(&self, limit: usize) -> (Vec<Refusal>, u64) {
        let log = self.lock();
        let mut rows: Vec<(&RefusalKey, &RefusalCount)> = log.rows.iter().collect();
        rows.sort_by_key(|(_, row)| std::cmp::Reverse(row.last_ms));
        let shown = rows
            .into_iter()
            .take(limit)
            .map(|(key, row)| Refusal {
                first: rfc3339_ms(row.first_ms),
                last: rfc3339_ms(row.last_ms),
                count: row.count,
                source: key.source.clone(),
                route: key.route.clone(),
                participant: key.participant.clone(),
                reason: row.reason.clone(),
            })
            .collect();
        (shown, log.dropped)
    }
}

/// At most `max` characters, control characters (a forged log line's newline) as `?`, a cut
/// marked with `...`.
fn clean(text: &str, max: usize) -> String {
    let mut cleaned: String = text
        .chars()
        .take(max)
        .map(|c| if c.is_control() { '?' } else { c })
        .collect();
    if text.chars().nth(max).is_some() {
        cleaned.push_str("...");
    }
    cleaned
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_flood_from_one_source_is_one_row_and_new_kinds_stop_at_the_cap() {
        let log = RefusalLog::new(3, Vec::new(), 0);
        let huge = format!("video \"{}\"\nrefused: forged line", "x".repeat(60_000));
        for i in 0..1000 {
            log.note("192.0.2.1", "/videos", None, "not a study video", &huge, i);
        }
        let (rows, dropped) = log.latest(10);
        assert_eq!((rows.len(), rows[0].count, dropped), (1, 1000, 0));
        assert_eq!(rows[0].reason.chars().count(), MAX_REASON_CHARS + 3);
        assert!(!rows[0].reason.contains('\n'));
        assert_eq!(rows[0].first, "1970-01-01T00:00:00.000Z");
        assert_eq!(rows[0].last, "1970-01-01T00:00:00.999Z");
        log.note(
            "192.0.2.2",
            "/api/rating",
            Some("alice"),
            "early",
            "too early",
            2000,
        );
        log.note("192.0.2.3", "/api/rating", None, "early", "too early", 2001);
        for source in 0..50 {
            log.note(&format!("198.51.100.{source}"), "/", None, "k", "r", 3000);
        }
        let (rows, dropped) = log.latest(10);
        assert_eq!((rows.len(), dropped), (3, 50));
        // Known rows keep counting when the log is full.
        log.note(
            "192.0.2.2",
            "/api/rating",
            Some("alice"),
            "early",
            "again",
            4000,
        );
        let (rows_after, _) = log.latest(1);
        assert_eq!(
            (rows_after[0].count, rows_after[0].reason.as_str()),
            (2, "again")
        );
        assert_eq!(rows[0].participant, "");
        let changes = log.take_changes();
        assert_eq!((changes.rows.len(), changes.dropped), (3, Some(50)));
        let changes = log.take_changes();
        assert_eq!((changes.rows.len(), changes.dropped), (0, None));
    }
}
