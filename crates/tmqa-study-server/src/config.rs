//! The study's settings, read from a TOML file; every value left out takes the paper's
//! default (paper sections 4.3 and 4.4).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::ServerError;

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StudyConfig {
    /// Valid completions each playlist collects before it is no longer assigned. The paper
    /// kept the ratings of 45 participants per playlist after screening (section 4.4).
    pub completions_per_playlist: u32,
    /// A session without a request for this long no longer counts as "in progress" when
    /// playlists are balanced; its participant can still come back and resume.
    pub idle_minutes: u32,
    pub timings: Timings,
    pub scale: Scale,
    pub checks: Checks,
    pub limits: Limits,
    pub connections: Connections,
    pub proxy: Proxy,
}

/// How long each part of a pair is shown (paper section 4.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Timings {
    /// The videos' length: a rating arriving sooner after its trial started is refused.
    pub play_seconds: f64,
    /// How long a training pair's scale stays up with the expected answer highlighted.
    pub training_scale_seconds: f64,
}

/// The 5-level DSIS impairment scale (ITU-R BT.500), best first.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scale {
    /// The labels of scores 5, 4, 3, 2, 1.
    pub labels: [String; 5],
}

/// The device checks every participant passes before a playlist is assigned (paper
/// section 4.3: a screen of at least 1920 x 1080 at 100% zoom, in full screen). What they
/// protect is that each video is shown pixel for pixel: the page sizes a video at its width
/// divided by `devicePixelRatio` CSS pixels, so a Retina screen or 125-200% OS scaling passes
/// while a browser zoom does not.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Checks {
    /// The screen's size in device pixels (CSS size times devicePixelRatio).
    pub min_screen_width: u32,
    pub min_screen_height: u32,
    /// The browser's own zoom must be 100% (the window's outer width over its inner width),
    /// and the videos must come out at their native size in device pixels.
    pub require_zoom_100: bool,
    /// Full screen must be entered, and leaving it pauses the test until it is restored.
    pub require_fullscreen: bool,
}

/// Bounds on what a client may send.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Limits {
    /// Largest accepted request body.
    pub max_body_bytes: usize,
    /// Requests one participant session may make per minute. A whole study takes about 150
    /// (80 API calls, the rest the preloaded videos), most of them in its first minute, and
    /// a reload preloads again.
    pub requests_per_minute_per_session: u32,
    /// Requests per minute from one address that carry no valid session (arrivals, admin,
    /// videos, bad tokens).
    pub requests_per_minute_per_address: u32,
    /// Distinct (source, route, participant, reason) rows the refusal log keeps; refusals
    /// of a new kind beyond them are only counted, so a flood cannot fill the disk.
    pub max_refusal_sources: usize,
}

/// Bounds on connections, so that slow, stalled or half-open clients cannot hold the server
/// or its shutdown.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Connections {
    /// Connections served at once; further ones wait in the kernel's queue. Lowered at start
    /// to what the open-file limit allows (two files a connection: its socket and a video).
    pub max_connections: usize,
    /// Connections at once from one address (a browser opens about 6); a trusted proxy's
    /// are not bounded by it.
    pub max_connections_per_address: usize,
    /// From the moment the server waits for a request (a new connection, or a kept-alive
    /// one between requests) to the end of its headers.
    pub header_seconds: f64,
    /// To receive a request's body.
    pub body_seconds: f64,
    /// A connection on which no byte moved either way for this long is closed (a client
    /// that stopped reading a video).
    pub idle_seconds: f64,
    /// On Ctrl-C or SIGTERM, how long requests in flight may take to finish.
    pub shutdown_grace_seconds: f64,
}

/// Reverse proxies in front of the server (the TLS terminator): only a request whose peer is
/// one of them has its client address taken from `Forwarded` or `X-Forwarded-For`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Proxy {
    /// Addresses (`127.0.0.1`) or networks (`10.0.0.0/8`, `fd00::/8`).
    pub trusted: Vec<String>,
}

impl Default for StudyConfig {
    fn default() -> Self {
        StudyConfig {
            completions_per_playlist: 45,
            idle_minutes: 60,
            timings: Timings::default(),
            scale: Scale::default(),
            checks: Checks::default(),
            limits: Limits::default(),
            connections: Connections::default(),
            proxy: Proxy::default(),
        }
    }
}

impl Default for Timings {
    fn default() -> Self {
        // Paper section 4.3: 8 s turntable videos; the training scale shown for 5 s.
        Timings {
            play_seconds: 8.0,
            training_scale_seconds: 5.0,
        }
    }
}

impl Default for Scale {
    fn default() -> Self {
        Scale {
            labels: [
                "Imperceptible",
                "Perceptible but not annoying",
                "Slightly annoying",
                "Annoying",
                "Very annoying",
            ]
            .map(String::from),
        }
    }
}

impl Default for Checks {
    fn default() -> Self {
        Checks {
            min_screen_width: 1920,
            min_screen_height: 1080,
            require_zoom_100: true,
            require_fullscreen: true,
        }
    }
}

impl Default for Limits {
    fn default() -> Self {
        Limits {
            max_body_bytes: 16 * 1024,
            requests_per_minute_per_session: 600,
            requests_per_minute_per_address: 600,
            max_refusal_sources: 10_000,
        }
    }
}

impl Default for Connections {
    fn default() -> Self {
        Connections {
            max_connections: 4096,
            max_connections_per_address: 64,
            header_seconds: 10.0,
            body_seconds: 10.0,
            idle_seconds: 30.0,
            shutdown_grace_seconds: 5.0,
        }
    }
}

impl StudyConfig {
    /// Reads a TOML config file; keys left out keep their defaults, unknown keys are errors.
    pub fn read(path: &Path) -> Result<StudyConfig, ServerError> {
        let shown = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| ServerError::Input(format!("{shown}: {e}")))?;
        let config: StudyConfig =
            toml::from_str(&text).map_err(|e| ServerError::Input(format!("{shown}: {e}")))?;
        config
            .validate()
            .map_err(|message| ServerError::Input(format!("{shown}: {message}")))?;
        Ok(config)
    }

    fn validate(&self) -> Result<(), String> {
        if self.completions_per_playlist == 0 {
            return Err("completions_per_playlist must be at least 1".into());
        }
        let Timings {
            play_seconds,
            training_scale_seconds,
        } = self.timings;
        if !(play_seconds > 0.0
            && play_seconds.is_finite()
            && training_scale_seconds >= 0.0
            && training_scale_seconds.is_finite())
        {
            return Err("timings must be finite, play_seconds above 0 and training_scale_seconds at least 0".into());
        }
        if self.limits.max_body_bytes < 256
            || self.limits.requests_per_minute_per_session == 0
            || self.limits.requests_per_minute_per_address == 0
        {
            return Err(
                "limits: max_body_bytes must be at least 256 and the request rates at least 1"
                    .into(),
            );
        }
        if self.limits.max_refusal_sources == 0 {
            return Err("limits: max_refusal_sources must be at least 1".into());
        }
        let c = &self.connections;
        let durations = [
            c.header_seconds,
            c.body_seconds,
            c.idle_seconds,
            c.shutdown_grace_seconds,
        ];
        if c.max_connections == 0
            || c.max_connections_per_address == 0
            || !durations.iter().all(|d| *d > 0.0 && *d <= 86_400.0)
        {
            return Err("connections: the bounds must be at least 1 and the durations above 0 s and at most a day".into());
        }
        for network in &self.proxy.trusted {
            crate::net::Network::parse(network).map_err(|e| format!("proxy: {e}"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_empty_file_gives_the_papers_values() {
        let config: StudyConfig = toml::from_str("").unwrap();
        assert_eq!(config.completions_per_playlist, 45);
        assert_eq!(config.timings.play_seconds, 8.0);
        assert_eq!(config.timings.training_scale_seconds, 5.0);
        assert_eq!(
            (
                config.checks.min_screen_width,
                config.checks.min_screen_height
            ),
            (1920, 1080)
        );
        assert_eq!(config.scale.labels[0], "Imperceptible");
        assert_eq!(config.scale.labels[4], "Very annoying");
    }

    #[test]
    fn keys_left_out_keep_their_defaults_and_unknown_keys_are_refused() {
        let config: StudyConfig =
            toml::from_str("completions_per_playlist = 3\n[timings]\nplay_seconds = 1.5\n")
                .unwrap();
        assert_eq!(config.completions_per_playlist, 3);
        assert_eq!(config.timings.play_seconds, 1.5);
        assert_eq!(config.timings.training_scale_seconds, 5.0);
        assert!(toml::from_str::<StudyConfig>("[timings]\nplay_secs = 1\n").is_err());
    }

    #[test]
    fn impossible_values_are_refused() {
        let mut config = StudyConfig::default();
        config.timings.play_seconds = 0.0;
        assert!(config.validate().unwrap_err().contains("play_seconds"));
        let config = StudyConfig {
            completions_per_playlist: 0,
            ..StudyConfig::default()
        };
        assert!(config
            .validate()
            .unwrap_err()
            .contains("completions_per_playlist"));
    }
}
