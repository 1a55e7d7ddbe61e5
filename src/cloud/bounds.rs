//! Running extents: the bounding box of points and the range of a value.

use super::Point;

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Range {
    pub min: f64,
    pub max: f64,
}

impl Range {
    pub fn of(value: f64) -> Range {
        Range {
            min: value,
            max: value,
        }
    }

    pub fn include(&mut self, value: f64) {
        self.min = self.min.min(value);
        self.max = self.max.max(value);
    }

    /// Grows `range` (or starts it) to include `value`.
    pub fn extend(range: &mut Option<Range>, value: f64) {
        match range {
            Some(r) => r.include(value),
            None => *range = Some(Range::of(value)),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct BoundingBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

impl BoundingBox {
    pub fn extend(bbox: &mut Option<BoundingBox>, p: &Point) {
        let xyz = p.xyz();
        match bbox {
            Some(b) => {
                for (i, v) in xyz.into_iter().enumerate() {
                    b.min[i] = b.min[i].min(v);
                    b.max[i] = b.max[i].max(v);
                }
            }
            None => *bbox = Some(BoundingBox { min: xyz, max: xyz }),
        }
    }

    pub fn of<'a>(points: impl IntoIterator<Item = &'a Point>) -> Option<BoundingBox> {
        let mut bbox = None;
        for p in points {
            BoundingBox::extend(&mut bbox, p);
        }
        bbox
    }

    pub fn size(&self) -> [f64; 3] {
        [
            self.max[0] - self.min[0],
            self.max[1] - self.min[1],
            self.max[2] - self.min[2],
        ]
    }
}
