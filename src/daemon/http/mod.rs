//! The daemon over HTTP (protocol/http.md), on axum: the field page at `/`
//! (compiled in: the field has no internet), the plan as JSON, SVG, PNG,
//! GeoJSON and DXF, the status, Prometheus metrics, and `/ws`, a
//! WebSocket that carries the client protocol's messages: each WebSocket
//! is bridged to an ordinary client task, so it gets the same commands,
//! the same latest-wins plans and the same limits as a TCP client.
//!
//! Every request passes [`guard`] first: size limits, a cap on requests
//! in flight, and on a listener beyond loopback a token (auth.rs); only
//! the page's own files are served without one, so it can ask for it.

use std::net::SocketAddr;
use std::sync::Arc;

use axum::extract::ws::{Message, WebSocket, WebSocketUpgrade};
use axum::extract::{Extension, Path, Query, Request, State};
use axum::http::{Method, StatusCode, header};
use axum::middleware::{self, Next};
use axum::response::{IntoResponse, Response};
use axum::routing::{get, post};
use axum::{Json, Router};
use futures_util::{SinkExt, StreamExt};
use serde::Deserialize;
use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};

use tokio::sync::Semaphore;

mod metrics;
mod origin;
mod render;
pub mod server;

use super::auth::{Access, WATCH_ONLY};
use super::clients::{self, Hub};
use super::live::FitCounters;
use super::protocol;
use crate::scanner::link::{Control, LinkState};

pub struct HttpState {
    hub: Arc<Hub>,
    fit: Arc<FitCounters>,
    /// What a request may do without a token (the listener's access).
    open: Access,
    /// Where this listener is bound, and the other names a `Host` may carry.
    listener: SocketAddr,
    allowed_hosts: Vec<String>,
    max_request_bytes: usize,
    /// Requests being answered, at most the hub's `max_clients` (a
    /// WebSocket only while it is upgraded; then it counts among the
    /// hub's clients).
    in_flight: Arc<Semaphore>,
    /// Plans being drawn ([`render::RENDERS`] at once).
    renders: Arc<Semaphore>,
}

impl HttpState {
    pub fn new(
        hub: Arc<Hub>,
        fit: Arc<FitCounters>,
        listener: SocketAddr,
        allowed_hosts: Vec<String>,
        max_request_bytes: usize,
    ) -> Self {
        HttpState {
            in_flight: Arc::new(Semaphore::new(hub.slots.max_clients)),
            renders: Arc::new(Semaphore::new(render::RENDERS)),
            hub,
            fit,
            open: super::auth::listener_access(&listener),
            listener,
            allowed_hosts,
            max_request_bytes,
        }
    }
}

pub fn router(state: Arc<HttpState>) -> Router {
    Router::new()
        .route(
            "/",
            get(|| async { page("text/html; charset=utf-8", include_str!("page/index.html")) }),
        )
        .route(
            "/app.js",
            get(|| async {
                page(
                    "text/javascript; charset=utf-8",
                    include_str!("page/app.js"),
                )
            }),
        )
        .route("/api/plan", get(plan_json))
        .route("/api/plan.svg", get(render::plan_svg))
        .route("/api/plan.png", get(render::plan_png))
        .route("/api/plan.geojson", get(render::plan_geojson))
        .route("/api/plan.dxf", get(render::plan_dxf))
        .route("/api/plan.ifc", get(render::plan_ifc))
        .route("/api/coverage", get(coverage))
        .route("/api/suggest", get(suggest))
        .route("/api/status", get(status))
        .route("/api/access", get(access))
        .route("/api/scanner", get(scanner))
        .route("/api/scanner/{action}", post(control))
        .route("/metrics", get(metrics::metrics))
        .route("/ws", get(websocket))
        .layer(middleware::from_fn_with_state(state.clone(), guard))
        .with_state(state)
}

/// Files anyone may fetch: the page, which then asks for the token.
const PUBLIC: [&str; 2] = ["/", "/app.js"];

#[derive(Deserialize)]
struct TokenQuery {
    token: Option<String>,
}

/// A plain-text answer with its status.
fn refuse(code: StatusCode, message: String) -> Response {
    (code, message + "\n").into_response()
}

/// A request that another site's page or name sent: 421 for a `Host`
/// that is not this daemon's, 403 for a POST or WebSocket upgrade from a
/// page of another origin (origin.rs).
fn foreign(s: &HttpState, req: &Request) -> Option<Response> {
    let text = |name| req.headers().get(name).and_then(|v| v.to_str().ok());
    let host = text(header::HOST);
    if !origin::host_allowed(host, s.listener, &s.allowed_hosts) {
        let m = format!(
            "Host {:?} is not this daemon's (its address, localhost or [http] allowed_hosts)",
            host.unwrap_or_default()
        );
        return Some(refuse(StatusCode::MISDIRECTED_REQUEST, m));
    }
    let changes_state = req.method() == Method::POST || req.headers().contains_key(header::UPGRADE);
    if changes_state && origin::cross_site(text(header::ORIGIN), host) {
        let m = "a page of another site may not control this daemon".to_string();
        return Some(refuse(StatusCode::FORBIDDEN, m));
    }
    None
}

/// Limits, then access: the request goes on with an [`Access`] among its
/// extensions, or is answered here.
async fn guard(State(s): State<Arc<HttpState>>, mut req: Request, next: Next) -> Response {
    let max = s.max_request_bytes;
    let target = req.uri().path_and_query().map_or(0, |p| p.as_str().len());
    if target > max {
        let m = format!("request target of {target} bytes; at most {max}");
        return refuse(StatusCode::URI_TOO_LONG, m);
    }
    let head = target
        + req
            .headers()
            .iter()
            .map(|(k, v)| k.as_str().len() + v.len() + 4)
            .sum::<usize>();
    if head > max {
        let m = format!("request line and headers of {head} bytes; at most {max}");
        return refuse(StatusCode::REQUEST_HEADER_FIELDS_TOO_LARGE, m);
    }
    let body = req
        .headers()
        .get(header::CONTENT_LENGTH)
        .and_then(|v| v.to_str().ok()?.parse::<u64>().ok())
        .unwrap_or(0);
    if body > max as u64 {
        let m = format!("request body of {body} bytes; at most {max}");
        return refuse(StatusCode::PAYLOAD_TOO_LARGE, m);
    }
    if let Some(refused) = foreign(&s, &req) {
        return refused;
    }
    let Ok(_permit) = s.in_flight.clone().try_acquire_owned() else {
        let m = format!(
            "too many requests at once (at most {})",
            s.hub.slots.max_clients
        );
        return (
            StatusCode::SERVICE_UNAVAILABLE,
            [(header::RETRY_AFTER, "1")],
            m + "\n",
        )
            .into_response();
    };
    let bearer = req
        .headers()
        .get(header::AUTHORIZATION)
        .and_then(|v| bearer_token(v.to_str().ok()?))
        .map(str::to_string);
    let token = bearer.or_else(|| {
        Query::<TokenQuery>::try_from_uri(req.uri())
            .ok()
            .and_then(|q| q.0.token)
    });
    let access = s
        .open
        .max(token.as_deref().map_or(Access::None, |t| s.hub.access(t)));
    if access == Access::None && !PUBLIC.contains(&req.uri().path()) {
        let why = if token.is_some() {
            "wrong token"
        } else {
            "a token is required"
        };
        return (
            StatusCode::UNAUTHORIZED,
            [(header::WWW_AUTHENTICATE, "Bearer realm=\"fenestra\"")],
            format!("{why}: send Authorization: Bearer TOKEN, or ?token=TOKEN\n"),
        )
            .into_response();
    }
    req.extensions_mut().insert(access);
    next.run(req).await
}

async fn access(Extension(access): Extension<Access>) -> Response {
    let name = if access == Access::Control {
        "control"
    } else {
        "watch"
    };
    Json(serde_json::json!({ "access": name })).into_response()
}

fn scanner_json(action: Control, state: LinkState) -> Response {
    Json(serde_json::json!({ "action": action, "state": state })).into_response()
}

async fn scanner(State(s): State<Arc<HttpState>>) -> Response {
    scanner_json(*s.hub.control.borrow(), s.hub.status.borrow().scanner)
}

/// `POST /api/scanner/start` and `/api/scanner/stop`.
async fn control(
    State(s): State<Arc<HttpState>>,
    Extension(access): Extension<Access>,
    Path(action): Path<String>,
) -> Response {
    let control = match action.as_str() {
        "start" => Control::Start,
        "stop" => Control::Stop,
        other => {
            return refuse(
                StatusCode::NOT_FOUND,
                format!("no scanner action {other:?}: start or stop"),
            );
        }
    };
    if access < Access::Control {
        return refuse(StatusCode::FORBIDDEN, WATCH_ONLY.into());
    }
    match s.hub.command(control) {
        Ok(state) => scanner_json(control, state),
        Err(e) => refuse(StatusCode::CONFLICT, e),
    }
}

async fn coverage(State(s): State<Arc<HttpState>>) -> Response {
    let snap = s.hub.plans.borrow().clone();
    let body = format!(
        "{{\"version\":{},\"stories\":{}}}",
        snap.coverage_version, snap.coverage_json
    );
    versioned("application/json", snap.version, body)
}

/// The latest suggested setups (the SUGGEST message without `class`);
/// new ones are asked for, made with the next refit.
async fn suggest(State(s): State<Arc<HttpState>>) -> Response {
    let body = protocol::suggestions(&s.hub.ask_suggestions());
    ([(header::CONTENT_TYPE, "application/json")], body).into_response()
}

fn page(kind: &'static str, body: &'static str) -> Response {
    ([(header::CONTENT_TYPE, kind)], body).into_response()
}

/// Headers every plan carries: its version, and no caching.
fn versioned(kind: &'static str, version: u64, body: impl IntoResponse) -> Response {
    (
        [
            (header::CONTENT_TYPE, kind.to_string()),
            (header::CACHE_CONTROL, "no-store".to_string()),
            (
                header::HeaderName::from_static("x-plan-version"),
                version.to_string(),
            ),
        ],
        body,
    )
        .into_response()
}

async fn plan_json(State(s): State<Arc<HttpState>>) -> Response {
    let snap = s.hub.plans.borrow().clone();
    versioned("application/json", snap.version, snap.json.clone())
}

async fn status(State(s): State<Arc<HttpState>>) -> Response {
    let st = s.hub.status.borrow().clone();
    (
        [(header::CONTENT_TYPE, "application/json")],
        serde_json::to_string(&*st).unwrap_or_default(),
    )
        .into_response()
}

async fn websocket(
    State(s): State<Arc<HttpState>>,
    Extension(access): Extension<Access>,
    ws: WebSocketUpgrade,
) -> Response {
    let hub = s.hub.clone();
    // Refused before the upgrade, so the page sees why.
    if hub.full() {
        let m = format!("too many clients (at most {})", hub.slots.max_clients);
        return refuse(StatusCode::SERVICE_UNAVAILABLE, m);
    }
    ws.max_message_size(hub.max_command_bytes)
        .on_upgrade(move |socket| bridge(socket, hub, access))
}

/// One WebSocket as one protocol client: lines to text frames and back.
/// The token it came with (in its URL) counts as shown. The bridge ends
/// with its client task, and a page that takes no frame for the client
/// write timeout is dropped, as a TCP client would be.
async fn bridge(socket: WebSocket, hub: Arc<Hub>, access: Access) {
    let (ours, theirs) = tokio::io::duplex(1 << 16);
    let write_timeout = hub.write_timeout;
    let mut client = tokio::spawn(clients::serve(theirs, hub, "websocket".into(), access));
    let (mut to_page, mut from_page) = socket.split();
    let (reader, mut writer) = tokio::io::split(ours);
    let mut lines = BufReader::new(reader).lines();
    loop {
        tokio::select! {
            _ = &mut client => break,
            line = lines.next_line() => match line {
                Ok(Some(line)) => {
                    let sent = tokio::time::timeout(write_timeout, to_page.send(Message::Text(line.into())));
                    if !matches!(sent.await, Ok(Ok(()))) {
                        tracing::info!("websocket: the page took nothing for {write_timeout:?}, dropped");
                        break;
                    }
                }
                _ => break,
            },
            msg = from_page.next() => match msg {
                Some(Ok(Message::Text(text))) => {
                    let sent = writer.write_all(text.as_bytes()).await;
                    if sent.is_err() || writer.write_all(b"\n").await.is_err() {
                        break;
                    }
                }
                Some(Ok(Message::Close(_))) | Some(Err(_)) | None => break,
                Some(Ok(_)) => {}
            },
        }
    }
    client.abort();
}

/// The token of an `Authorization: Bearer TOKEN` header; the scheme is
/// case-insensitive (RFC 9110, 11.1).
fn bearer_token(value: &str) -> Option<&str> {
    let (scheme, token) = value.trim().split_once(' ')?;
    scheme.eq_ignore_ascii_case("bearer").then(|| token.trim())
}
