//! Walls as DXF LINE entities, one layer per story (`story-N`), openings
//! on `openings-N`, through the `dxf` crate.

use std::path::Path;

use dxf::entities::{Entity, EntityType, Line};
use dxf::tables::Layer;
use dxf::{Drawing, Point};

use super::ExportError;
use crate::fit::Plan;

fn line(a: [f64; 2], b: [f64; 2], z: f64, layer: &str) -> Entity {
    let mut e = Entity::new(EntityType::Line(Line::new(
        Point::new(a[0], a[1], z),
        Point::new(b[0], b[1], z),
    )));
    e.common.layer = layer.to_string();
    e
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
    for story in &plan.stories {
        for name in [
            format!("story-{}", story.index),
            format!("openings-{}", story.index),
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
    }
    let mut out = Vec::new();
    drawing.save(&mut out).map_err(|e| e.to_string())?;
    Ok(out)
}
