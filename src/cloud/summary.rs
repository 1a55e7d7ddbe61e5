//! What a scan holds, gathered batch by batch without keeping the points:
//! setups with their poses and counts, extent, intensity range.

use super::{Batch, BoundingBox, Range, Setup, SkipCounts};

#[derive(Debug, Clone, serde::Serialize)]
pub struct SetupSummary {
    pub id: u32,
    pub name: Option<String>,
    /// Scanner position in the project frame.
    pub translation: [f64; 3],
    /// Row-major 3×3 rotation, scanner frame to project frame.
    pub rotation: [[f64; 3]; 3],
    /// `[w, x, y, z]`.
    pub quaternion: [f64; 4],
    /// Rotation about z of the scanner's x axis, degrees.
    pub heading_deg: f64,
    /// The scale the file's transform applied besides the pose, when it
    /// was not rigid ([`Setup::scale`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale: Option<[f64; 3]>,
    pub points: u64,
}

impl SetupSummary {
    fn of(setup: &Setup) -> SetupSummary {
        let r = setup.pose.rotation;
        let t = setup.pose.translation;
        SetupSummary {
            id: setup.id,
            name: setup.name.clone(),
            translation: [t.x, t.y, t.z],
            rotation: [
                [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
            ],
            quaternion: setup.pose.quaternion(),
            heading_deg: r[(1, 0)].atan2(r[(0, 0)]).to_degrees(),
            scale: setup.scale,
            points: 0,
        }
    }
}

#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct Summary {
    pub setups: Vec<SetupSummary>,
    pub points: u64,
    pub skipped: SkipCounts,
    pub bbox: Option<BoundingBox>,
    pub intensity: Option<Range>,
}

impl Summary {
    pub fn add(&mut self, batch: &Batch) {
        let setup = match self.setups.iter_mut().position(|s| s.id == batch.setup.id) {
            Some(i) => &mut self.setups[i],
            None => {
                self.setups.push(SetupSummary::of(&batch.setup));
                let last = self.setups.len() - 1;
                &mut self.setups[last]
            }
        };
        setup.points += batch.points.len() as u64;
        self.points += batch.points.len() as u64;
        for p in &batch.points {
            BoundingBox::extend(&mut self.bbox, p);
            if let Some(i) = p.intensity {
                Range::extend(&mut self.intensity, f64::from(i));
            }
        }
    }

    /// Adds setups that yielded no points, and orders setups by id.
    pub fn finish(&mut self, setups: &[std::sync::Arc<Setup>], skipped: SkipCounts) {
        for s in setups {
            if !self.setups.iter().any(|x| x.id == s.id) {
                self.setups.push(SetupSummary::of(s));
            }
        }
        self.setups.sort_by_key(|s| s.id);
        self.skipped = skipped;
    }
}
