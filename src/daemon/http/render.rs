//! The plan drawn for HTTP clients: SVG, PNG, GeoJSON, DXF and IFC. Drawing a
//! large plan takes milliseconds to tens of them, so it runs on tokio's
//! blocking threads, a few at a time ([`RENDERS`]): the async workers stay
//! free for the scanner link, whose replies have a deadline.

use std::sync::Arc;

use axum::extract::{Query, State};
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use serde::Deserialize;

use super::{HttpState, refuse, versioned};
use crate::export;
use crate::fit::Plan;

/// Renderings at once; more wait their turn.
pub const RENDERS: usize = 2;

#[derive(Deserialize)]
pub struct StoryQuery {
    story: Option<usize>,
}

/// The story asked for (the first one when none is), if the plan has it.
fn story_of(plan: &Plan, q: &StoryQuery) -> Result<usize, Response> {
    match q.story {
        Some(k) if plan.stories.iter().any(|s| s.index == k) => Ok(k),
        Some(k) => Err(refuse(
            StatusCode::NOT_FOUND,
            format!("no story {k}: the plan has {} stories", plan.stories.len()),
        )),
        None => plan
            .stories
            .first()
            .map(|s| s.index)
            .ok_or_else(|| refuse(StatusCode::NOT_FOUND, "no story found yet".into())),
    }
}

/// `draw` of the latest plan on a blocking thread, once a rendering
/// permit is free, answered as `kind` with the plan's version.
async fn rendered(
    s: &HttpState,
    kind: &'static str,
    story: Option<&StoryQuery>,
    draw: impl FnOnce(&Plan, usize) -> Result<Vec<u8>, String> + Send + 'static,
) -> Response {
    let snap = s.hub.plans.borrow().clone();
    let k = match story.map(|q| story_of(&snap.plan, q)) {
        Some(Err(r)) => return r,
        Some(Ok(k)) => k,
        None => 0,
    };
    let Ok(_permit) = s.renders.clone().acquire_owned().await else {
        return refuse(StatusCode::SERVICE_UNAVAILABLE, "shutting down".into());
    };
    let version = snap.version;
    match tokio::task::spawn_blocking(move || draw(&snap.plan, k)).await {
        Ok(Ok(bytes)) => versioned(kind, version, bytes),
        Ok(Err(e)) => (StatusCode::INTERNAL_SERVER_ERROR, e).into_response(),
        Err(e) => (StatusCode::INTERNAL_SERVER_ERROR, e.to_string()).into_response(),
    }
}

pub async fn plan_geojson(State(s): State<Arc<HttpState>>) -> Response {
    rendered(&s, "application/geo+json", None, |plan, _| {
        Ok(export::geojson::render(plan).into_bytes())
    })
    .await
}

pub async fn plan_dxf(State(s): State<Arc<HttpState>>) -> Response {
    rendered(&s, "image/vnd.dxf", None, |plan, _| {
        export::dxf::render(plan)
    })
    .await
}

pub async fn plan_ifc(State(s): State<Arc<HttpState>>) -> Response {
    rendered(&s, "application/x-step", None, |plan, _| {
        Ok(export::ifc::render(plan, "plan.ifc").into_bytes())
    })
    .await
}

pub async fn plan_svg(State(s): State<Arc<HttpState>>, Query(q): Query<StoryQuery>) -> Response {
    rendered(&s, "image/svg+xml", Some(&q), |plan, k| {
        Ok(export::svg::render(plan, k).into_bytes())
    })
    .await
}

pub async fn plan_png(State(s): State<Arc<HttpState>>, Query(q): Query<StoryQuery>) -> Response {
    rendered(&s, "image/png", Some(&q), |plan, k| {
        let mut bytes = std::io::Cursor::new(Vec::new());
        export::story_bitmap(plan, k)
            .write_to(&mut bytes, image::ImageFormat::Png)
            .map_err(|e| e.to_string())?;
        Ok(bytes.into_inner())
    })
    .await
}
