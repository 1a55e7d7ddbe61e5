//! Walls as GeoJSON LineStrings in the project frame (metres, no CRS: the
//! frame is the scan's), with their properties.

use serde_json::{Value, json};

use crate::fit::Plan;

pub fn render(plan: &Plan) -> String {
    let features: Vec<Value> = plan
        .walls
        .iter()
        .map(|w| {
            json!({
                "type": "Feature",
                "geometry": { "type": "LineString", "coordinates": [w.start, w.end] },
                "properties": {
                    "id": w.id,
                    "stories": w.stories,
                    "z_min": w.z_min,
                    "z_max": w.z_max,
                    "normal": w.normal,
                    "inliers": w.inliers,
                    "rms": w.rms,
                    "openings": w.openings,
                },
            })
        })
        .collect();
    let doc = json!({ "type": "FeatureCollection", "method": plan.method, "features": features });
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    text
}
