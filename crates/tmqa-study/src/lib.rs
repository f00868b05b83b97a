//! The subjective study of textured meshes (paper section 4): the files that pass between
//! its steps. A selection of stimuli becomes a playlist file ([`PlaylistFile`]), which the
//! study platform plays to participants; the platform's ratings ([`Rating`]) become MOS.
//! The formats are documented in `docs/study-formats.md`.

mod formats;

pub use formats::{
    read_playlist_file, FormatError, Playlist, PlaylistFile, Rating, TrainingPair, Trial, TrialKind, VideoSpec,
    PLAYLIST_FORMAT, PLAYLIST_FORMAT_VERSION, RATINGS_COLUMNS,
};
