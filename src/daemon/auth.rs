//! Who may do what. Loopback listeners and the Unix socket are trusted
//! (the machine's own users; the socket file's permissions guard it). A
//! listener on any other address takes a token: a watch token to read
//! plans and status, or a control token that may also stop and start the
//! scanner. Tokens come from the config, or from files in the state
//! directory, generated on the first start that needs them.

use std::io::Write;
use std::net::SocketAddr;
use std::path::{Path, PathBuf};

use rand::RngExt;

use super::config::AuthConfig;
use subtle::ConstantTimeEq;

/// What a client may do, in increasing order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum Access {
    /// Nothing until it shows a token.
    None,
    Watch,
    Control,
}

#[derive(Debug, thiserror::Error)]
pub enum AuthError {
    #[error(
        "listening on {address} (not loopback) needs tokens: set [auth] watch_token and \
         control_token in the config, or a state directory to keep generated ones"
    )]
    NoPlaceForTokens { address: String },
    #[error("token file {path}: {source}")]
    File {
        path: PathBuf,
        source: std::io::Error,
    },
    #[error("token file {path} is empty")]
    Empty { path: PathBuf },
}

/// Why a watch token cannot stop or start the scanner (HTTP 403).
pub const WATCH_ONLY: &str =
    "this token may only watch; the control token may stop and start the scanner";

/// The two tokens.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Tokens {
    pub watch: String,
    pub control: String,
}

impl Tokens {
    /// What `presented` allows. Compared in constant time, so the answer's
    /// timing tells nothing about how much of a guess was right.
    pub fn access(&self, presented: &str) -> Access {
        let same = |t: &str| bool::from(t.as_bytes().ct_eq(presented.as_bytes()));
        if same(&self.control) {
            Access::Control
        } else if same(&self.watch) {
            Access::Watch
        } else {
            Access::None
        }
    }
}

/// The access a listener grants before any token is shown.
pub fn listener_access(address: &SocketAddr) -> Access {
    if address.ip().is_loopback() {
        Access::Control
    } else {
        Access::None
    }
}

/// Tokens for a daemon with a non-loopback listener: from the config when
/// it sets them, else from `state_dir`, creating the files on first use.
/// Returns the tokens and whether they were just generated (to be printed
/// this once).
/// Token files in the state directory.
pub const WATCH_FILE: &str = "watch-token";
pub const CONTROL_FILE: &str = "control-token";

pub fn load(
    configured: &AuthConfig,
    state_dir: Option<&Path>,
    address: &SocketAddr,
) -> Result<(Tokens, bool), AuthError> {
    let mut generated = false;
    let mut token = |given: Option<&str>, file: &str| -> Result<String, AuthError> {
        if let Some(t) = given {
            return Ok(t.to_string());
        }
        let dir = state_dir.ok_or_else(|| AuthError::NoPlaceForTokens {
            address: address.to_string(),
        })?;
        let path = dir.join(file);
        let (t, new) = read_or_create(&path)?;
        generated |= new;
        Ok(t)
    };
    let tokens = Tokens {
        watch: token(configured.watch_token.as_deref(), WATCH_FILE)?,
        control: token(configured.control_token.as_deref(), CONTROL_FILE)?,
    };
    Ok((tokens, generated))
}

/// A token file's line, or a new random token written to it (mode 0600).
fn read_or_create(path: &Path) -> Result<(String, bool), AuthError> {
    let file_error = |source| AuthError::File {
        path: path.to_path_buf(),
        source,
    };
    match std::fs::read_to_string(path) {
        Ok(text) => {
            let t = text.trim();
            if t.is_empty() {
                return Err(AuthError::Empty {
                    path: path.to_path_buf(),
                });
            }
            Ok((t.to_string(), false))
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            use std::os::unix::fs::OpenOptionsExt;
            let bytes: [u8; 32] = rand::rng().random();
            let t: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
            let mut f = std::fs::OpenOptions::new()
                .write(true)
                .create_new(true)
                .mode(0o600)
                .open(path)
                .map_err(file_error)?;
            writeln!(f, "{t}").map_err(file_error)?;
            f.sync_all().map_err(file_error)?;
            // The new name too, or a power cut can leave no file.
            if let Some(dir) = path.parent() {
                super::journal::sync_dir(dir).map_err(file_error)?;
            }
            Ok((t, true))
        }
        Err(e) => Err(file_error(e)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_control_token_may_do_more_than_the_watch_token() {
        let t = Tokens {
            watch: "w".into(),
            control: "c".into(),
        };
        assert_eq!(t.access("c"), Access::Control);
        assert_eq!(t.access("w"), Access::Watch);
        assert_eq!(t.access(""), Access::None);
        assert_eq!(t.access("ww"), Access::None);
        assert!(Access::Control > Access::Watch && Access::Watch > Access::None);
    }

    #[test]
    fn only_loopback_is_trusted() {
        let at = |s: &str| listener_access(&s.parse().unwrap());
        assert_eq!(at("127.0.0.1:1"), Access::Control);
        assert_eq!(at("[::1]:1"), Access::Control);
        assert_eq!(at("0.0.0.0:1"), Access::None);
        assert_eq!(at("192.168.1.5:1"), Access::None);
    }

    #[test]
    fn tokens_are_generated_once_then_read_back() {
        let dir = tempfile::tempdir().unwrap();
        let any: SocketAddr = "0.0.0.0:2949".parse().unwrap();
        let none = AuthConfig::default();
        let (first, new) = load(&none, Some(dir.path()), &any).unwrap();
        assert!(new);
        assert_eq!(first.watch.len(), 64);
        assert_ne!(first.watch, first.control);
        let (again, new) = load(&none, Some(dir.path()), &any).unwrap();
        assert!(!new);
        assert_eq!(again, first);
        let watch_only = AuthConfig {
            watch_token: Some("a".into()),
            control_token: None,
        };
        let (given, _) = load(&watch_only, Some(dir.path()), &any).unwrap();
        assert_eq!((given.watch.as_str(), given.control), ("a", first.control));
    }

    #[test]
    fn without_config_or_state_dir_there_is_no_token_to_give() {
        let any: SocketAddr = "0.0.0.0:2949".parse().unwrap();
        let e = load(&AuthConfig::default(), None, &any)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("0.0.0.0:2949") && e.contains("watch_token"),
            "{e}"
        );
    }
}
