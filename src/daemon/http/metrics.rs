//! `GET /metrics`: the daemon's counters in Prometheus's text format.

use std::sync::Arc;

use axum::extract::State;
use axum::http::header;
use axum::response::{IntoResponse, Response};

use super::HttpState;
use crate::daemon::live::FitCounters;
use crate::daemon::stages::Stage;
use crate::daemon::status::Status;

/// Prometheus text exposition format, version 0.0.4.
pub async fn metrics(State(s): State<Arc<HttpState>>) -> Response {
    let st = s.hub.status.borrow().clone();
    let mut out = status_metrics(&st);
    fitting_metrics(&s.fit, &mut out);
    ([(header::CONTENT_TYPE, "text/plain; version=0.0.4")], out).into_response()
}

/// The status's counters and gauges: points, frames, links, clients,
/// the journal and the plan.
fn status_metrics(st: &Status) -> String {
    let mut out = String::new();
    let mut metric = |name: &str, kind: &str, help: &str, value: f64| {
        out += &format!("# HELP fenestra_{name} {help}\n# TYPE fenestra_{name} {kind}\n");
        out += &format!("fenestra_{name} {value}\n");
    };
    metric(
        "points_received_total",
        "counter",
        "Points received from the scanner, each once.",
        st.points_received as f64,
    );
    metric(
        "points_stored",
        "gauge",
        "Points in the voxel store and on disk.",
        st.points_stored as f64,
    );
    metric(
        "points_per_second",
        "gauge",
        "Points received per second, recently.",
        st.points_per_second,
    );
    metric(
        "frames_total",
        "counter",
        "Point frames received.",
        st.frames as f64,
    );
    metric(
        "frames_resent_total",
        "counter",
        "Frames asked for again.",
        st.frames_resent as f64,
    );
    metric(
        "frames_lost_total",
        "counter",
        "Frames damaged or missing before a resend.",
        st.frames_lost as f64,
    );
    metric(
        "reconnects_total",
        "counter",
        "Scanner connections re-established.",
        st.reconnects as f64,
    );
    metric("clients", "gauge", "Clients connected.", st.clients as f64);
    let failed = st.journal == crate::daemon::status::JournalState::Failed;
    metric(
        "journal_failed",
        "gauge",
        "1 while the journal cannot write or sync (points since are not stored).",
        f64::from(u8::from(failed)),
    );
    metric(
        "journal_errors_total",
        "counter",
        "Journal writes and syncs that failed.",
        st.journal_errors as f64,
    );
    metric(
        "plan_version",
        "gauge",
        "Version of the latest plan.",
        st.plan_version as f64,
    );
    out
}

/// The fitting's time per stage, and its refits' and plans' histograms.
fn fitting_metrics(fit: &FitCounters, out: &mut String) {
    let name = "fenestra_stage_seconds_total";
    *out += &format!(
        "# HELP {name} Time the fitting stage spent per step since the start.\n# TYPE {name} counter\n"
    );
    for stage in Stage::ALL {
        let seconds = fit.stages.seconds(stage);
        *out += &format!("{name}{{stage=\"{}\"}} {seconds}\n", stage.name());
    }
    fit.refit_seconds.render(
        "fenestra_refit_duration_seconds",
        "Duration of full refits.",
        out,
    );
    fit.plan_latency.render(
        "fenestra_plan_latency_seconds",
        "From a batch's arrival to the first plan that includes it.",
        out,
    );
}
