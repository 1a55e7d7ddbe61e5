//! The rooms of a building model, as the truth the plan's rooms are
//! scored against: per story, the footprint's inner boundary (the
//! exterior walls' inner faces) less the partitions of that story, door
//! gaps closed (a partition counts over its whole length).

use geo::{Area, BooleanOps, MultiPolygon};

use super::Building;
use crate::rooms::shape::{polygon, ring};

/// Smaller pieces are not rooms, m².
const MIN_AREA: f64 = 1.0;
/// A partition is taken this much longer at each end, metres: it ends on
/// another wall's face, and a gap narrower than this between its end and
/// a wall is no way through (the narrowest doors are 0.6 m), so the rooms
/// either side of it are two. (A generated partition may stop 10 cm short
/// of the exterior wall it runs to.)
const REACH: f64 = 0.25;

/// One room of the model.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ModelRoom {
    pub story: usize,
    /// Counter-clockwise, not closed.
    pub polygon: Vec<[f64; 2]>,
    pub area: f64,
}

impl Building {
    /// Every story's rooms.
    pub fn rooms(&self) -> Vec<ModelRoom> {
        // The exterior walls' inner faces, as the simulated geometry has them.
        let inside = polygon(&super::geometry::inset(
            &self.footprint,
            self.exterior_thickness,
        ));
        (0..self.stories.len())
            .flat_map(|k| {
                let partitions = self
                    .interior_walls
                    .iter()
                    .filter(|w| w.stories.contains(&k))
                    .fold(MultiPolygon::new(Vec::new()), |all, w| {
                        all.union(&MultiPolygon::new(vec![polygon(&band(
                            w.start,
                            w.end,
                            w.thickness,
                        ))]))
                    });
                inside
                    .difference(&partitions)
                    .0
                    .into_iter()
                    .filter(|p| p.unsigned_area() >= MIN_AREA)
                    .map(move |p| ModelRoom {
                        story: k,
                        polygon: ring(&p),
                        area: p.unsigned_area(),
                    })
            })
            .collect()
    }
}

/// The rectangle of a wall `thickness` thick about the line `a`-`b`,
/// [`REACH`] longer at each end.
fn band(a: [f64; 2], b: [f64; 2], thickness: f64) -> [[f64; 2]; 4] {
    let len = (b[0] - a[0]).hypot(b[1] - a[1]).max(1e-9);
    let d = [(b[0] - a[0]) / len, (b[1] - a[1]) / len];
    let (a, b) = (
        [a[0] - REACH * d[0], a[1] - REACH * d[1]],
        [b[0] + REACH * d[0], b[1] + REACH * d[1]],
    );
    let h = thickness / 2.0;
    let n = [-d[1] * h, d[0] * h];
    [
        [a[0] + n[0], a[1] + n[1]],
        [b[0] + n[0], b[1] + n[1]],
        [b[0] - n[0], b[1] - n[1]],
        [a[0] - n[0], a[1] - n[1]],
    ]
}

#[cfg(test)]
mod tests {
    use crate::building::Building;

    fn load(name: &str) -> Building {
        let path = format!(
            "{}/fixtures/buildings/{name}.toml",
            env!("CARGO_MANIFEST_DIR")
        );
        Building::load(std::path::Path::new(&path)).unwrap()
    }

    /// e_obstructed's ground story, its partition (x = 9.5, from the
    /// facade's inner face) ending at `y` (the back wall's face: 11.7).
    fn ground_rooms_with_partition_ending_at(y: f64) -> usize {
        let mut b = load("e_obstructed");
        b.interior_walls[0].end = [9.5, y];
        b.rooms().iter().filter(|r| r.story == 0).count()
    }

    #[test]
    fn a_partition_stopping_short_of_a_wall_by_less_than_a_passage_parts_two_rooms() {
        assert_eq!(ground_rooms_with_partition_ending_at(11.7), 2);
        assert_eq!(
            ground_rooms_with_partition_ending_at(11.6),
            2,
            "10 cm short"
        );
        assert_eq!(
            ground_rooms_with_partition_ending_at(10.7),
            1,
            "a metre short"
        );
    }

    #[test]
    fn the_office_has_offices_a_corridor_and_back_rooms_on_every_story() {
        let b = load("a_office");
        let rooms = b.rooms();
        let inner = (40.0 - 0.7) * (16.0 - 0.7);
        for k in 0..3 {
            let story: Vec<_> = rooms.iter().filter(|r| r.story == k).collect();
            let area: f64 = story.iter().map(|r| r.area).sum();
            assert!(story.len() > 3, "story {k}: {} rooms", story.len());
            assert!(
                area < inner && area > inner * 0.9,
                "story {k}: {area} m² of {inner}"
            );
        }
    }
}
