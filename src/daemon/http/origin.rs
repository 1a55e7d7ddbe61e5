//! Loopback is trusted only from itself. A web page open in the field
//! laptop's browser can send requests to 127.0.0.1 too: a form POST to
//! `/api/scanner/stop`, a WebSocket with control access, or, through DNS
//! rebinding, any GET under its own name. So a request must name this
//! daemon in `Host` (421 otherwise), and a state-changing request (a POST,
//! a WebSocket upgrade) that a browser sent from another site's page, as
//! its `Origin` says, is refused (403). Clients that are not browsers send
//! no `Origin` and are unaffected.

use std::net::{IpAddr, SocketAddr};

/// The host part of a `Host` header or an origin's authority, lower case,
/// without port, brackets or a trailing dot.
fn host_of(authority: &str) -> &str {
    let a = authority.trim();
    if let Some(rest) = a.strip_prefix('[') {
        return rest.split(']').next().unwrap_or_default();
    }
    let host = match a.rsplit_once(':') {
        Some((h, port)) if port.bytes().all(|b| b.is_ascii_digit()) => h,
        _ => a,
    };
    host.strip_suffix('.').unwrap_or(host)
}

/// `Host` names this daemon: `localhost`, a name in `allowed`, or an IP
/// address it listens on (any address, for a listener on all of them).
/// An IP address cannot be rebound by DNS; a name can, so only the
/// configured ones pass.
pub fn host_allowed(host: Option<&str>, listener: SocketAddr, allowed: &[String]) -> bool {
    let Some(host) = host.map(host_of) else {
        return false;
    };
    if host.eq_ignore_ascii_case("localhost")
        || allowed.iter().any(|a| host.eq_ignore_ascii_case(a))
    {
        return true;
    }
    match host.parse::<IpAddr>() {
        Ok(ip) => listener.ip().is_unspecified() || ip == listener.ip(),
        Err(_) => false,
    }
}

/// A browser sent this from a page of another site: its `Origin` is not
/// the scheme and authority the request was sent to (`null`, from a
/// sandboxed frame or a file, included).
pub fn cross_site(origin: Option<&str>, host: Option<&str>) -> bool {
    let Some(origin) = origin.map(str::trim) else {
        return false;
    };
    let Some(authority) = origin
        .strip_prefix("http://")
        .or_else(|| origin.strip_prefix("https://"))
    else {
        return true;
    };
    !host.is_some_and(|h| h.trim().eq_ignore_ascii_case(authority))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn host_must_name_this_daemon() {
        let loopback: SocketAddr = "127.0.0.1:2949".parse().unwrap();
        let any: SocketAddr = "0.0.0.0:2949".parse().unwrap();
        let names = ["laptop.site".to_string()];
        assert!(host_allowed(Some("127.0.0.1:2949"), loopback, &[]));
        assert!(host_allowed(Some("LOCALHOST:2949"), loopback, &[]));
        assert!(host_allowed(Some("localhost."), loopback, &[]));
        assert!(!host_allowed(Some("attacker.example:2949"), loopback, &[]));
        assert!(!host_allowed(Some("192.168.0.5:2949"), loopback, &[]));
        assert!(!host_allowed(None, loopback, &[]));
        assert!(host_allowed(Some("192.168.0.5:2949"), any, &[]));
        assert!(host_allowed(Some("[fe80::1]:2949"), any, &[]));
        assert!(!host_allowed(Some("laptop.site"), any, &[]));
        assert!(host_allowed(Some("Laptop.Site:2949"), any, &names));
    }

    #[test]
    fn only_a_browser_on_another_site_is_cross_site() {
        let host = Some("127.0.0.1:2949");
        assert!(!cross_site(None, host));
        assert!(!cross_site(Some("http://127.0.0.1:2949"), host));
        assert!(cross_site(Some("http://127.0.0.1:8080"), host));
        assert!(cross_site(Some("https://attacker.example"), host));
        assert!(cross_site(Some("null"), host));
    }
}
