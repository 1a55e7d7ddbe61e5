//! Walls as DXF LINE entities, one layer per story (`story-N`), openings
//! on `openings-N`, rooms on `rooms-N` as closed polylines with their area
//! as text, through the `dxf` crate.

use std::path::Path;

use dxf::LwPolylineVertex;
use dxf::entities::{Entity, EntityType, Line, LwPolyline, Text};
use dxf::enums::{AcadVersion, HorizontalTextJustification, VerticalTextJustification};
use dxf::tables::Layer;
use dxf::{Drawing, Point};

use super::ExportError;
use crate::fit::{Plan, PlanRoom};

/// Room labels' height, metres on paper at 1:1.
const TEXT_HEIGHT: f64 = 0.25;

fn line(a: [f64; 2], b: [f64; 2], z: f64, layer: &str) -> Entity {
    on_layer(
        EntityType::Line(Line::new(
            Point::new(a[0], a[1], z),
            Point::new(b[0], b[1], z),
        )),
        layer,
    )
}

fn on_layer(specific: EntityType, layer: &str) -> Entity {
    let mut e = Entity::new(specific);
    e.common.layer = layer.to_string();
    e
}

/// The room's outline, closed, and its area centred inside it.
fn room(r: &PlanRoom, z: f64, layer: &str) -> [Entity; 2] {
    let mut outline = LwPolyline {
        vertices: r
            .polygon
            .iter()
            .map(|p| LwPolylineVertex {
                x: p[0],
                y: p[1],
                ..Default::default()
            })
            .collect(),
        ..Default::default()
    };
    outline.set_is_closed(true);
    let mut outline = on_layer(EntityType::LwPolyline(outline), layer);
    outline.common.elevation = z;
    let [x, y] = r.label_point();
    let at = Point::new(x, y, z);
    let text = Text {
        location: at.clone(),
        second_alignment_point: at,
        text_height: TEXT_HEIGHT,
        value: r.area_label(),
        horizontal_text_justification: HorizontalTextJustification::Center,
        vertical_text_justification: VerticalTextJustification::Middle,
        ..Default::default()
    };
    [outline, on_layer(EntityType::Text(text), layer)]
}

pub fn write(plan: &Plan, path: &Path) -> Result<(), ExportError> {
    let bytes = render(plan).map_err(|message| ExportError::Encode {
        path: path.display().to_string(),
        message,
    })?;
    std::fs::write(path, bytes).map_err(super::io_err(path))
}

/// The DXF file's bytes.
pub fn render(plan: &Plan) -> Result<Vec<u8>, String> {
    let mut drawing = Drawing::new();
    // R2000: the oldest version with LWPOLYLINE, which every CAD tool reads.
    drawing.header.version = AcadVersion::R2000;
    for story in &plan.stories {
        for name in [
            format!("story-{}", story.index),
            format!("openings-{}", story.index),
            format!("rooms-{}", story.index),
        ] {
            drawing.add_layer(Layer {
                name,
                ..Default::default()
            });
        }
        for w in plan.walls_of(story.index) {
            drawing.add_entity(line(
                w.start,
                w.end,
                story.ceiling_z,
                &format!("story-{}", story.index),
            ));
            for o in &w.openings {
                drawing.add_entity(line(
                    o.start,
                    o.end,
                    story.ceiling_z,
                    &format!("openings-{}", story.index),
                ));
            }
        }
        for r in plan.rooms_of(story.index) {
            for e in room(r, story.ceiling_z, &format!("rooms-{}", story.index)) {
                drawing.add_entity(e);
            }
        }
    }
    let mut out = Vec::new();
    drawing.save(&mut out).map_err(|e| e.to_string())?;
    Ok(out)
}
