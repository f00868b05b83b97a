//! The crowdsourcing DSIS study platform behind `tmqa study serve` (paper section 4.3): one
//! process serving the participant's pages (embedded in the binary), the study's videos and
//! a JSON API, with every rating stored durably in SQLite; and the export of those ratings
//! as the ratings CSV that `tmqa mos` reads. The playlist and ratings formats come from
//! `tmqa-study`.

mod clock;
mod config;
mod order;
mod server;
mod store;

pub use config::{Checks, Limits, Scale, StudyConfig, Timings};
pub use order::trial_order;
pub use server::{serve, Listening, Study};
pub use store::{export_ratings, ExportScope};

#[derive(Debug, thiserror::Error)]
pub enum ServerError {
    /// A bad input file: the config, the playlist file, a missing video, a foreign database.
    #[error("{0}")]
    Input(String),
    #[error("database {path}: {source}")]
    Database {
        path: String,
        source: rusqlite::Error,
    },
    #[error("{0}")]
    Io(#[from] std::io::Error),
}

impl ServerError {
    /// Whether the error is the user's input data (exit code 3) rather than a failure while working.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, ServerError::Input(_))
    }
}
