//! Walls as GeoJSON LineStrings and rooms as Polygons (closed,
//! counter-clockwise: RFC 7946's right-hand rule) in the project frame
//! (metres, no CRS: the frame is the scan's), with their properties;
//! `kind` tells the two apart.

use serde_json::{Value, json};

use crate::fit::Plan;

pub fn render(plan: &Plan) -> String {
    let walls = plan.walls.iter().map(|w| {
        json!({
            "type": "Feature",
            "geometry": { "type": "LineString", "coordinates": [w.start, w.end] },
            "properties": {
                "kind": "wall",
                "id": w.id,
                "stories": w.stories,
                "z_min": w.z_min,
                "z_max": w.z_max,
                "normal": w.normal,
                "inliers": w.inliers,
                "rms": w.rms,
                "openings": w.openings,
                "thickness": w.thickness,
                "reach": w.reach,
            },
        })
    });
    let rooms = plan.rooms.iter().map(|r| {
        let mut ring = r.polygon.clone();
        ring.extend(r.polygon.first().copied());
        json!({
            "type": "Feature",
            "geometry": { "type": "Polygon", "coordinates": [ring] },
            "properties": {
                "kind": "room",
                "id": r.id,
                "story": r.story,
                "area": r.area,
                "edges": r.edges,
                "confidence": r.confidence,
            },
        })
    });
    let features: Vec<Value> = walls.chain(rooms).collect();
    let doc = json!({ "type": "FeatureCollection", "method": plan.method, "features": features });
    let mut text = serde_json::to_string_pretty(&doc).unwrap_or_default();
    text.push('\n');
    text
}
