//! The client protocol's messages and commands (protocol/client.md):
//! newline-delimited JSON in the manner of gpsd. Pure: text in, commands
//! out; state in, message lines out. No I/O here.

use serde::{Deserialize, Serialize};

use super::live::Snapshot;
use super::status::Status;
use crate::fit::PlanWall;
use crate::scanner::link::{Control, LinkState};

pub const PROTO_MAJOR: u32 = 1;
pub const PROTO_MINOR: u32 = 0;
/// No message the server sends is longer, bytes.
pub const MAX_MESSAGE_BYTES: usize = 16 << 20;

/// What a client asked to receive. Fields a `?WATCH` leaves out keep
/// their value, as in gpsd.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Watch {
    pub enable: bool,
    pub plan: bool,
    pub status: bool,
    /// PLAN messages after the first as deltas against the previous one.
    pub delta: bool,
    /// COVERAGE messages (points per plan cell), at most one a second.
    pub coverage: bool,
    /// SUGGEST messages whenever the suggested setups are made anew.
    pub suggest: bool,
}

impl Default for Watch {
    fn default() -> Self {
        Watch {
            enable: false,
            plan: true,
            status: true,
            delta: false,
            coverage: false,
            suggest: false,
        }
    }
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct WatchRequest {
    enable: Option<bool>,
    plan: Option<bool>,
    status: Option<bool>,
    delta: Option<bool>,
    coverage: Option<bool>,
    suggest: Option<bool>,
    /// The first delta is against this version, if the server still has it
    /// and `session` is this daemon's: versions restart with the daemon.
    since: Option<u64>,
    session: Option<String>,
    /// Required on listeners beyond loopback (auth.rs).
    token: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScannerRequest {
    action: Control,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Command {
    /// `?WATCH;` alone reports; with JSON it changes the subscription.
    Watch {
        watch: Watch,
        since: Option<u64>,
        session: Option<String>,
        token: Option<String>,
    },
    /// `?SCANNER;` reports; `?SCANNER={"action":"stop"|"start"}` controls.
    Scanner(Option<Control>),
    Poll,
    Devices,
    /// `?SUGGEST;`: the latest suggested setups, and new ones asked for.
    Suggest,
    Version,
}

/// Parses one command line against the client's current watch.
pub fn parse(line: &str, current: &Watch) -> Result<Command, String> {
    let line = line.trim();
    let line = line.strip_suffix(';').unwrap_or(line);
    let (name, json) = match line.split_once('=') {
        Some((n, j)) => (n, Some(j)),
        None => (line, None),
    };
    match name {
        "?WATCH" => {
            let mut watch = current.clone();
            let (mut since, mut session, mut token) = (None, None, None);
            if let Some(json) = json {
                let r: WatchRequest =
                    serde_json::from_str(json).map_err(|e| format!("?WATCH: {e}"))?;
                // Asking for something means watching, as gpsd does.
                watch.enable = r.enable.unwrap_or(true);
                watch.plan = r.plan.unwrap_or(watch.plan);
                watch.status = r.status.unwrap_or(watch.status);
                watch.delta = r.delta.unwrap_or(watch.delta);
                watch.coverage = r.coverage.unwrap_or(watch.coverage);
                watch.suggest = r.suggest.unwrap_or(watch.suggest);
                since = r.since;
                session = r.session;
                token = r.token;
            }
            Ok(Command::Watch {
                watch,
                since,
                session,
                token,
            })
        }
        "?SCANNER" => match json {
            None => Ok(Command::Scanner(None)),
            Some(json) => {
                let r: ScannerRequest =
                    serde_json::from_str(json).map_err(|e| format!("?SCANNER: {e}"))?;
                Ok(Command::Scanner(Some(r.action)))
            }
        },
        "?POLL" | "?DEVICES" | "?VERSION" | "?SUGGEST" if json.is_some() => {
            Err(format!("{name} takes no arguments"))
        }
        "?POLL" => Ok(Command::Poll),
        "?DEVICES" => Ok(Command::Devices),
        "?SUGGEST" => Ok(Command::Suggest),
        "?VERSION" => Ok(Command::Version),
        "" => Err("empty command".into()),
        other if !other.starts_with('?') => {
            Err(format!("commands start with '?': {}", clip(other)))
        }
        other => Err(format!("unknown command {}", clip(other))),
    }
}

fn clip(s: &str) -> String {
    s.chars().take(40).collect()
}

fn line(value: serde_json::Value) -> String {
    let mut s = value.to_string();
    s.push('\n');
    s
}

/// VERSION, with the daemon's `session`: random per start, so a client
/// can tell a restarted daemon (whose plan versions start again) apart.
pub fn version(session: &str) -> String {
    line(serde_json::json!({
        "class": "VERSION",
        "release": env!("CARGO_PKG_VERSION"),
        "proto_major": PROTO_MAJOR,
        "proto_minor": PROTO_MINOR,
        "session": session,
    }))
}

/// A new session id: 64 random bits in hex.
pub fn new_session() -> String {
    use rand::RngExt;
    format!("{:016x}", rand::rng().random::<u64>())
}

pub fn watch(w: &Watch) -> String {
    let mut v = serde_json::to_value(w).unwrap_or_default();
    v["class"] = "WATCH".into();
    line(v)
}

/// The suggested setups as JSON (protocol/client.md, SUGGEST; also
/// `GET /api/suggest`): from `points` stored points, `pending` until the
/// first are made.
pub fn suggestions(s: &super::live::Suggested) -> String {
    if s.points == 0 {
        return "{\"pending\":true,\"points\":0,\"suggestions\":[]}".into();
    }
    let rest = s.json.strip_prefix('{').unwrap_or(&s.json);
    format!("{{\"pending\":false,\"points\":{},{rest}", s.points)
}

/// SUGGEST: [`suggestions`] as a message.
pub fn suggest(s: &super::live::Suggested) -> String {
    let body = suggestions(s);
    format!("{{\"class\":\"SUGGEST\",{}\n", &body[1..])
}

pub fn error(message: &str) -> String {
    line(serde_json::json!({ "class": "ERROR", "message": message }))
}

/// An ERROR for a command the client may not give: `code` 401 (no valid
/// token) or 403 (a watch token asking for control), as in HTTP.
pub fn refused(code: u16, message: &str) -> String {
    line(serde_json::json!({ "class": "ERROR", "code": code, "message": message }))
}

/// What the crew asked of the scanner, and where the link stands.
pub fn scanner(control: Control, state: LinkState) -> String {
    line(serde_json::json!({ "class": "SCANNER", "action": control, "state": state }))
}

/// Points per plan cell of every story, built by hand around the JSON
/// serialised once.
pub fn coverage(s: &Snapshot) -> String {
    format!(
        "{{\"class\":\"COVERAGE\",\"version\":{},\"stories\":{}}}\n",
        s.coverage_version, s.coverage_json
    )
}

pub fn status(s: &Status) -> String {
    let mut v = serde_json::to_value(s).unwrap_or_default();
    v["class"] = "STATUS".into();
    line(v)
}

fn unix_seconds(t: std::time::SystemTime) -> f64 {
    t.duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs_f64())
}

/// The whole plan. Built by hand around the JSON serialised once.
pub fn plan(s: &Snapshot, session: &str, skipped: u64) -> String {
    format!(
        "{{\"class\":\"PLAN\",\"session\":\"{session}\",\"version\":{},\"time\":{:.3},\"complete\":{},\"skipped\":{},\"plan\":{}}}\n",
        s.version,
        unix_seconds(s.time),
        s.complete,
        skipped,
        s.json
    )
}

/// The walls added, changed and removed since `before`, with everything
/// else of the plan (small) in full.
pub fn delta(s: &Snapshot, before: &Snapshot, session: &str, skipped: u64) -> String {
    let old: rustc_hash::FxHashMap<u32, &PlanWall> =
        before.plan.walls.iter().map(|w| (w.id, w)).collect();
    let ids: rustc_hash::FxHashSet<u32> = s.plan.walls.iter().map(|w| w.id).collect();
    let added: Vec<&PlanWall> = s
        .plan
        .walls
        .iter()
        .filter(|w| !old.contains_key(&w.id))
        .collect();
    let changed: Vec<&PlanWall> = s
        .plan
        .walls
        .iter()
        .filter(|w| old.get(&w.id).is_some_and(|o| *o != *w))
        .collect();
    let mut removed: Vec<u32> = old.keys().filter(|id| !ids.contains(id)).copied().collect();
    removed.sort_unstable();
    let p = &s.plan;
    line(serde_json::json!({
        "class": "PLAN",
        "delta": true,
        "session": session,
        "version": s.version,
        "since": before.version,
        "time": (unix_seconds(s.time) * 1e3).round() / 1e3,
        "complete": s.complete,
        "skipped": skipped,
        "added": added,
        "changed": changed,
        "removed": removed,
        "method": p.method,
        "parameters": p.parameters,
        "stories": p.stories,
        "ceilings": p.ceilings,
        "points": p.points,
        "setups": p.setups,
        "extent": p.extent,
        "rooms": p.rooms,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn watch_changes_only_what_it_names() {
        let w = Watch::default();
        let Ok(Command::Watch {
            watch,
            since,
            token,
            ..
        }) = parse("?WATCH={\"status\":false};", &w)
        else {
            panic!()
        };
        assert!(watch.enable && watch.plan && !watch.status && !watch.delta && !watch.coverage);
        assert_eq!((since, token), (None, None));
        let Ok(Command::Watch { watch: again, .. }) = parse("?WATCH;", &watch) else {
            panic!()
        };
        assert_eq!(again, watch);
    }

    #[test]
    fn the_token_rides_in_watch_and_is_not_part_of_it() {
        let Ok(Command::Watch { watch, token, .. }) = parse(
            "?WATCH={\"token\":\"abc\",\"coverage\":true}",
            &Watch::default(),
        ) else {
            panic!()
        };
        assert_eq!(token.as_deref(), Some("abc"));
        assert!(watch.coverage);
        assert!(!self::watch(&watch).contains("abc"));
    }

    #[test]
    fn scanner_commands_name_an_action() {
        let w = Watch::default();
        assert_eq!(parse("?SCANNER;", &w), Ok(Command::Scanner(None)));
        assert_eq!(
            parse("?SCANNER={\"action\":\"stop\"};", &w),
            Ok(Command::Scanner(Some(Control::Stop)))
        );
        assert_eq!(
            parse("?SCANNER={\"action\":\"start\"}", &w),
            Ok(Command::Scanner(Some(Control::Start)))
        );
        assert!(
            parse("?SCANNER={\"action\":\"explode\"}", &w)
                .unwrap_err()
                .contains("explode")
        );
    }

    #[test]
    fn the_semicolon_is_optional_and_whitespace_ignored() {
        let w = Watch::default();
        assert_eq!(parse(" ?POLL\r", &w), Ok(Command::Poll));
        assert_eq!(parse("?DEVICES;", &w), Ok(Command::Devices));
    }

    #[test]
    fn bad_commands_say_what_was_wrong() {
        let w = Watch::default();
        assert!(
            parse("?FOO;", &w)
                .unwrap_err()
                .contains("unknown command ?FOO")
        );
        assert!(parse("hello", &w).unwrap_err().contains("start with '?'"));
        assert!(
            parse("?WATCH={\"plan\":1}", &w)
                .unwrap_err()
                .contains("?WATCH")
        );
        assert!(
            parse("?WATCH={\"colour\":true}", &w)
                .unwrap_err()
                .contains("colour")
        );
        assert!(parse("?POLL={}", &w).unwrap_err().contains("no arguments"));
    }

    #[test]
    fn every_message_is_one_json_line_with_its_class() {
        for (m, class) in [
            (version("s"), "VERSION"),
            (error("x\ny"), "ERROR"),
            (watch(&Watch::default()), "WATCH"),
            (plan(&Snapshot::empty(), "s", 0), "PLAN"),
            (
                delta(&Snapshot::empty(), &Snapshot::empty(), "s", 2),
                "PLAN",
            ),
            (status(&Status::default()), "STATUS"),
            (refused(401, "no"), "ERROR"),
            (scanner(Control::Stop, LinkState::Stopped), "SCANNER"),
            (coverage(&Snapshot::empty()), "COVERAGE"),
        ] {
            assert_eq!(m.matches('\n').count(), 1, "{m}");
            let v: serde_json::Value = serde_json::from_str(&m).unwrap();
            assert_eq!(v["class"], class);
        }
    }
}
