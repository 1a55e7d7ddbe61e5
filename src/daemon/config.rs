//! The daemon's configuration: a TOML file (every option documented in
//! protocol/config.md), with command-line flags laid over it. Unknown keys
//! are errors, so a misspelt option never silently does nothing.

use std::path::{Path, PathBuf};
use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::scanner::grid::GridWindow;
use crate::scanner::link::LinkConfig;

/// The client protocol's TCP port (gpsd's is 2947; ours is next to it).
pub const DEFAULT_PORT: u16 = 2948;
/// The HTTP API and the field page.
pub const DEFAULT_HTTP_PORT: u16 = 2949;

#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    pub scanner: ScannerConfig,
    pub listen: ListenConfig,
    /// Where the scan journal lives; `None` keeps no journal.
    pub state_dir: Option<PathBuf>,
    pub store: StoreConfig,
    pub fit: FitConfig,
    pub clients: ClientsConfig,
    pub http: HttpConfig,
    pub auth: AuthConfig,
    pub log: LogConfig,
}

/// The HTTP listener's limits and the names it answers to (http/).
#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct HttpConfig {
    /// Names besides `localhost` and the listener's addresses that a
    /// request's `Host` may carry (a reverse proxy's, a DNS name on site).
    pub allowed_hosts: Vec<String>,
    /// A connection must send a whole request head within this, ms.
    pub header_timeout_ms: u64,
    /// A request must be answered within this, ms.
    pub request_timeout_ms: u64,
    /// Open connections at most; more wait to be accepted.
    pub max_connections: usize,
}

impl Default for HttpConfig {
    fn default() -> Self {
        HttpConfig {
            allowed_hosts: Vec::new(),
            header_timeout_ms: 10_000,
            request_timeout_ms: 30_000,
            max_connections: 256,
        }
    }
}

/// Tokens for listeners beyond loopback (auth.rs). Unset ones are kept in
/// the state directory, generated on the first start that needs them.
#[derive(Debug, Clone, Default, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct AuthConfig {
    /// Reads plans and status.
    pub watch_token: Option<String>,
    /// Also stops and starts the scanner.
    pub control_token: Option<String>,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ScannerConfig {
    /// `tcp://HOST:PORT` or `serial:///dev/ttyUSB0?baud=115200`.
    pub address: String,
    /// A request unanswered this long ends the connection, ms.
    pub reply_timeout_ms: u64,
    /// No data for this long: ask the scanner for its status, ms.
    pub idle_ms: u64,
    /// The longest wait between reconnection attempts, ms.
    pub max_backoff_ms: u64,
    /// Consecutive failed connections before the link gives up.
    pub max_attempts: u32,
    /// A plain GeoCOM instrument (no streaming extension) measures this
    /// window point by point; without it such an instrument is an error.
    pub grid: Option<GridWindow>,
    /// `dir://PATH`: a file not renamed into the folder is taken once its
    /// size and time have not changed for this long, ms.
    pub settle_ms: u64,
    /// `dir://PATH`: the folder is listed this often, ms (inotify tells of
    /// renames at once; on a network mount listing is all there is).
    pub poll_ms: u64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ListenConfig {
    /// The client protocol over TCP; empty for none.
    pub tcp: String,
    /// The client protocol over a Unix socket.
    pub unix: Option<PathBuf>,
    /// The field page and the HTTP API (protocol/http.md); empty for none.
    pub http: String,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct StoreConfig {
    /// Edge of the deduplication voxel, m: one point is kept per voxel.
    pub voxel: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct FitConfig {
    /// The shortest time between two plan versions, ms.
    pub publish_interval_ms: u64,
    /// A full refit starts when the points stored have grown by this
    /// fraction since the last one...
    pub refit_growth: f64,
    /// ...or when this fraction of the new points is near no known wall...
    pub refit_unexplained: f64,
    /// ...or when new points have waited this long, ms (a total station's
    /// few points a second), while refits called by time alone stay
    /// within a tenth of a core.
    pub refit_interval_ms: u64,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ClientsConfig {
    /// At most this many clients at once; more are told so and closed.
    pub max_clients: usize,
    /// A longer command is answered with ERROR and discarded, bytes.
    pub max_command_bytes: usize,
    /// A client that has not taken a message for this long is dropped, ms.
    pub write_timeout_ms: u64,
    /// STATUS messages while scanning, ms apart.
    pub status_interval_ms: u64,
    /// The kernel's send buffer per client, bytes: small, so a slow client
    /// skips to the latest plan instead of reading old ones from a deep
    /// queue.
    pub send_buffer_bytes: usize,
    /// An HTTP request's line and headers, and its body, at most, bytes.
    pub max_request_bytes: usize,
    /// Connections still to show a token (beyond loopback), at most.
    pub max_pending: usize,
    /// Such a connection is closed when it has shown none this long, ms.
    pub token_timeout_ms: u64,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq, Eq, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum LogFormat {
    Text,
    Json,
}

#[derive(Debug, Clone, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct LogConfig {
    pub format: LogFormat,
}

impl Default for ScannerConfig {
    fn default() -> Self {
        ScannerConfig {
            address: String::new(),
            reply_timeout_ms: 3000,
            idle_ms: 200,
            max_backoff_ms: 2000,
            max_attempts: 20,
            grid: None,
            settle_ms: 2000,
            poll_ms: 1000,
        }
    }
}

impl Default for ListenConfig {
    fn default() -> Self {
        ListenConfig {
            tcp: format!("127.0.0.1:{DEFAULT_PORT}"),
            unix: None,
            http: format!("127.0.0.1:{DEFAULT_HTTP_PORT}"),
        }
    }
}

impl Default for StoreConfig {
    fn default() -> Self {
        StoreConfig { voxel: 0.01 }
    }
}

impl Default for FitConfig {
    fn default() -> Self {
        FitConfig {
            publish_interval_ms: 50,
            refit_growth: 0.25,
            refit_unexplained: 0.05,
            refit_interval_ms: 10_000,
        }
    }
}

impl Default for ClientsConfig {
    fn default() -> Self {
        ClientsConfig {
            max_clients: 64,
            max_command_bytes: 4096,
            write_timeout_ms: 10_000,
            status_interval_ms: 1000,
            send_buffer_bytes: 256 << 10,
            max_request_bytes: 16 << 10,
            max_pending: 16,
            token_timeout_ms: 10_000,
        }
    }
}

impl Default for LogConfig {
    fn default() -> Self {
        LogConfig {
            format: LogFormat::Text,
        }
    }
}

#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    #[error("{path}: {source}")]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("{path}: {message}")]
    Parse { path: PathBuf, message: String },
    #[error("{field}: {message}")]
    Invalid {
        field: &'static str,
        message: String,
    },
}

impl Config {
    pub fn load(path: &Path) -> Result<Config, ConfigError> {
        let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Read {
            path: path.to_path_buf(),
            source,
        })?;
        // toml's message names the line and column.
        toml::from_str(&text).map_err(|e| ConfigError::Parse {
            path: path.to_path_buf(),
            message: e.to_string(),
        })
    }

    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).unwrap_or_default()
    }

    pub fn validate(&self) -> Result<(), ConfigError> {
        let invalid = |field, message: &str| {
            Err(ConfigError::Invalid {
                field,
                message: message.into(),
            })
        };
        if self.scanner.address.is_empty() {
            return invalid("scanner.address", "no scanner address (--scanner URL)");
        }
        self.check_ranges()?;
        if let Some(Err(e)) = self.scanner.grid.map(|w| w.grid()) {
            return invalid("scanner.grid", &e.0);
        }
        let (w, c) = (&self.auth.watch_token, &self.auth.control_token);
        for (field, token) in [("auth.watch_token", w), ("auth.control_token", c)] {
            if token.as_ref().is_some_and(|t| t.trim().len() < 16) {
                return invalid(field, "a token needs at least 16 characters");
            }
        }
        if w.is_some() && w == c {
            return invalid("auth.control_token", "must differ from the watch token");
        }
        Ok(())
    }

    pub fn http_limits(&self) -> crate::daemon::http::server::Limits {
        let h = &self.http;
        crate::daemon::http::server::Limits {
            header_timeout: Duration::from_millis(h.header_timeout_ms),
            request_timeout: Duration::from_millis(h.request_timeout_ms),
            max_connections: h.max_connections,
            send_buffer: self.clients.send_buffer_bytes,
        }
    }

    /// Every interval, limit and size within its sane range (zero
    /// intervals would spin or panic, huge limits would exhaust memory).
    fn check_ranges(&self) -> Result<(), ConfigError> {
        const HOUR_MS: u64 = 3_600_000;
        let (s, c, f, h) = (&self.scanner, &self.clients, &self.fit, &self.http);
        let whole: [(&'static str, u64, u64, u64); 20] = [
            ("scanner.reply_timeout_ms", s.reply_timeout_ms, 10, HOUR_MS),
            ("scanner.idle_ms", s.idle_ms, 1, HOUR_MS),
            ("scanner.max_backoff_ms", s.max_backoff_ms, 1, HOUR_MS),
            ("scanner.settle_ms", s.settle_ms, 10, HOUR_MS),
            ("scanner.poll_ms", s.poll_ms, 10, HOUR_MS),
            (
                "scanner.max_attempts",
                u64::from(s.max_attempts),
                1,
                1_000_000,
            ),
            ("fit.publish_interval_ms", f.publish_interval_ms, 10, 60_000),
            ("fit.refit_interval_ms", f.refit_interval_ms, 100, HOUR_MS),
            ("clients.max_clients", c.max_clients as u64, 1, 10_000),
            (
                "clients.max_command_bytes",
                c.max_command_bytes as u64,
                16,
                1 << 20,
            ),
            ("clients.write_timeout_ms", c.write_timeout_ms, 100, HOUR_MS),
            (
                "clients.status_interval_ms",
                c.status_interval_ms,
                10,
                HOUR_MS,
            ),
            (
                "clients.send_buffer_bytes",
                c.send_buffer_bytes as u64,
                4096,
                64 << 20,
            ),
            (
                "clients.max_request_bytes",
                c.max_request_bytes as u64,
                1024,
                16 << 20,
            ),
            ("clients.max_pending", c.max_pending as u64, 1, 10_000),
            ("clients.token_timeout_ms", c.token_timeout_ms, 100, HOUR_MS),
            ("http.header_timeout_ms", h.header_timeout_ms, 100, HOUR_MS),
            (
                "http.request_timeout_ms",
                h.request_timeout_ms,
                100,
                HOUR_MS,
            ),
            ("http.max_connections", h.max_connections as u64, 1, 100_000),
            ("http.allowed_hosts", h.allowed_hosts.len() as u64, 0, 1000),
        ];
        for (field, value, lo, hi) in whole {
            within(field, value, lo, hi)?;
        }
        let real: [(&'static str, f64, f64, f64); 3] = [
            ("store.voxel", self.store.voxel, 0.001, 1.0),
            ("fit.refit_growth", f.refit_growth, 0.001, 100.0),
            ("fit.refit_unexplained", f.refit_unexplained, 0.0001, 1.0),
        ];
        for (field, value, lo, hi) in real {
            within(field, value, lo, hi)?;
        }
        Ok(())
    }

    /// The watched folder of a `dir://PATH` address.
    pub fn folder(&self) -> Option<crate::daemon::folder::FolderConfig> {
        let s = &self.scanner;
        let path = crate::daemon::folder::folder_address(&s.address)?;
        Some(crate::daemon::folder::FolderConfig {
            path,
            settle: Duration::from_millis(s.settle_ms),
            poll: Duration::from_millis(s.poll_ms),
        })
    }

    pub fn link(&self) -> LinkConfig {
        let s = &self.scanner;
        LinkConfig {
            reply_timeout: Duration::from_millis(s.reply_timeout_ms),
            idle: Duration::from_millis(s.idle_ms),
            max_backoff: Duration::from_millis(s.max_backoff_ms),
            max_attempts: s.max_attempts,
            grid: s.grid.and_then(|w| w.grid().ok()),
            ..LinkConfig::new(s.address.clone())
        }
    }
}

/// `value` of `field` within `[lo, hi]`, or the error saying so.
fn within<T: PartialOrd + std::fmt::Display>(
    field: &'static str,
    value: T,
    lo: T,
    hi: T,
) -> Result<(), ConfigError> {
    if lo <= value && value <= hi {
        return Ok(());
    }
    Err(ConfigError::Invalid {
        field,
        message: format!("must be from {lo} to {hi}, found {value}"),
    })
}

/// The line (1-based) of a TOML file's text where `field` (`section.key`,
/// or a top-level `key`) is set, for an error that names it.
pub fn line_of(text: &str, field: &str) -> Option<usize> {
    let (section, key) = field.rsplit_once('.').unwrap_or(("", field));
    let mut current = "";
    for (n, line) in text.lines().enumerate() {
        let line = line.trim();
        if let Some(name) = line.strip_prefix('[').and_then(|l| l.strip_suffix(']')) {
            current = name.trim();
        } else if current == section
            && line
                .strip_prefix(key)
                .is_some_and(|rest| rest.trim_start().starts_with('='))
        {
            return Some(n + 1);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_zero_interval_is_refused_naming_its_key_and_line() {
        let text = "state_dir = \"/tmp/x\"\n\n[clients]\nmax_clients = 8\nstatus_interval_ms = 0\n";
        let mut c: Config = toml::from_str(text).unwrap();
        c.scanner.address = "tcp://127.0.0.1:1".into();
        let e = c.validate().unwrap_err();
        let ConfigError::Invalid { field, message } = &e else {
            panic!("{e}");
        };
        assert_eq!(*field, "clients.status_interval_ms");
        assert!(message.contains("found 0"), "{message}");
        assert_eq!(line_of(text, field), Some(5));
        assert_eq!(line_of(text, "state_dir"), Some(1));
        assert_eq!(line_of(text, "clients.max_pending"), None);
    }

    #[test]
    fn the_printed_config_reads_back_as_the_same() {
        let mut c = Config::default();
        c.scanner.address = "tcp://127.0.0.1:5000".into();
        c.state_dir = Some("/var/lib/fenestra".into());
        let back: Config = toml::from_str(&c.to_toml()).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn unknown_keys_are_errors_naming_the_key() {
        let e = toml::from_str::<Config>("[store]\nvoxle = 0.02\n").unwrap_err();
        assert!(e.to_string().contains("voxle"), "{e}");
    }

    #[test]
    fn the_documented_example_is_a_valid_config() {
        let doc = include_str!("../../protocol/config.md");
        let example: String = doc
            .lines()
            .filter_map(|l| l.strip_prefix("    "))
            .map(|l| format!("{l}\n"))
            .collect();
        let c: Config = toml::from_str(&example).unwrap();
        c.validate().unwrap();
        assert_eq!(
            c.listen.unix.as_deref(),
            Some("/run/fenestra/fenestra.sock".as_ref())
        );
        let defaults = Config::default();
        assert_eq!(
            (c.store, c.fit, c.clients),
            (defaults.store, defaults.fit, defaults.clients)
        );
        assert!(c.auth.watch_token.is_some() && c.auth.control_token.is_some());
    }

    #[test]
    fn partial_files_keep_the_other_defaults() {
        let c: Config = toml::from_str("[store]\nvoxel = 0.02\n").unwrap();
        assert_eq!(c.store.voxel, 0.02);
        assert_eq!(c.fit, FitConfig::default());
    }
}
