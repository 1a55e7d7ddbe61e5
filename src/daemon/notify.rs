//! systemd's notification protocol (sd_notify(3)) without libsystemd: one
//! datagram to the socket named by `$NOTIFY_SOCKET`. READY=1 when the
//! listeners are up, STATUS= with the scanner's state and rate, and
//! WATCHDOG=1 from the fitting loop (a stuck loop stops it, and systemd
//! restarts the service). Without `$NOTIFY_SOCKET` every call does nothing.

use std::os::unix::net::{SocketAddr, UnixDatagram};
use std::sync::OnceLock;
use std::time::Duration;

struct Notifier {
    socket: UnixDatagram,
    address: SocketAddr,
}

fn notifier() -> Option<&'static Notifier> {
    static NOTIFIER: OnceLock<Option<Notifier>> = OnceLock::new();
    NOTIFIER
        .get_or_init(|| {
            let path = std::env::var("NOTIFY_SOCKET").ok()?;
            let address = match path.strip_prefix('@') {
                // An abstract socket (Linux).
                Some(name) => {
                    use std::os::linux::net::SocketAddrExt;
                    SocketAddr::from_abstract_name(name.as_bytes()).ok()?
                }
                None => SocketAddr::from_pathname(&path).ok()?,
            };
            let socket = UnixDatagram::unbound().ok()?;
            Some(Notifier { socket, address })
        })
        .as_ref()
}

/// Sends `state` (`READY=1`, `STATUS=...`, `WATCHDOG=1`) if systemd asked.
pub fn notify(state: &str) {
    if let Some(n) = notifier()
        && let Err(e) = n.socket.send_to_addr(state.as_bytes(), &n.address)
    {
        tracing::debug!("sd_notify {state:?}: {e}");
    }
}

/// How often to send WATCHDOG=1: half the interval systemd set for this
/// process, or `None` when it set none.
pub fn watchdog_interval() -> Option<Duration> {
    let usec: u64 = std::env::var("WATCHDOG_USEC").ok()?.parse().ok()?;
    if let Some(pid) = std::env::var("WATCHDOG_PID").ok()
        && pid.parse::<u32>().ok() != Some(std::process::id())
    {
        return None;
    }
    Some(Duration::from_micros(usec / 2))
}
