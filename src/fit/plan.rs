//! The plan `fenestra fit` produces (protocol/plan.md): stories, walls with
//! openings, ceilings, how many points were explained, and how it was made.

use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanStory {
    pub index: usize,
    /// The fitted ceiling when `ceiling_source` is `seen`, else the middle
    /// of `ceiling_range`.
    pub ceiling_z: f64,
    /// `inferred`: no beam reached this story's ceiling (protocol/plan.md).
    #[serde(default = "seen")]
    pub ceiling_source: FloorSource,
    /// `[lo, hi]`, for an inferred ceiling: where the evidence puts it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ceiling_range: Option<[f64; 2]>,
    /// The fitted floor when `floor_source` is `seen`, else the middle of
    /// `floor_range`.
    pub floor_z: f64,
    pub floor_source: FloorSource,
    /// `[lo, hi]`: where the evidence puts the floor (protocol/plan.md).
    pub floor_range: [f64; 2],
}

fn seen() -> FloorSource {
    FloorSource::Seen
}

impl PlanStory {
    /// Where the ceiling is: `[z, z]` when it was seen.
    pub fn ceiling_range(&self) -> [f64; 2] {
        self.ceiling_range.unwrap_or([self.ceiling_z; 2])
    }
}

/// Whether a floor or ceiling was fitted to points or inferred.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FloorSource {
    /// Floor points were fitted.
    Seen,
    /// No floor was seen: `floor_range` is what the evidence allows.
    Inferred,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Opening {
    pub kind: OpeningKind,
    /// Along the wall from its `start`, metres.
    pub u_start: f64,
    pub u_end: f64,
    pub start: [f64; 2],
    pub end: [f64; 2],
    pub z_min: f64,
    pub z_max: f64,
    /// The wall was seen just under the opening, so `z_min` is its sill or
    /// threshold; otherwise `z_min` is where the view through it ended and
    /// the opening may reach lower.
    #[serde(default)]
    pub bottom_seen: bool,
    /// The wall was seen just over it, so `z_max` is its head; otherwise
    /// `z_max` is where the view through it ended and it may reach higher.
    #[serde(default)]
    pub head_seen: bool,
}

#[cfg(test)]
impl PlanStory {
    /// A story whose ceiling at `ceiling_z` was seen, its floor inferred
    /// 3 m under it.
    pub(crate) fn seen_ceiling(index: usize, ceiling_z: f64) -> PlanStory {
        PlanStory {
            index,
            ceiling_z,
            ceiling_source: FloorSource::Seen,
            ceiling_range: None,
            floor_z: ceiling_z - 3.0,
            floor_source: FloorSource::Inferred,
            floor_range: [ceiling_z - 3.3, ceiling_z - 2.7],
        }
    }
}

#[cfg(test)]
impl Opening {
    /// A window seen whole, over `u` and `z`, in a wall that runs from the
    /// origin along +x.
    pub(crate) fn window_along_x(u: [f64; 2], z: [f64; 2]) -> Opening {
        Opening {
            kind: OpeningKind::Window,
            u_start: u[0],
            u_end: u[1],
            start: [u[0], 0.0],
            end: [u[1], 0.0],
            z_min: z[0],
            z_max: z[1],
            bottom_seen: true,
            head_seen: true,
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OpeningKind {
    Window,
    Door,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanWall {
    pub id: u32,
    /// Indices of the stories the wall spans.
    pub stories: Vec<usize>,
    pub start: [f64; 2],
    pub end: [f64; 2],
    pub z_min: f64,
    pub z_max: f64,
    /// Unit, horizontal, towards the side the wall was seen from.
    pub normal: [f64; 2],
    pub inliers: u64,
    /// RMS distance of the inliers to the wall plane, metres.
    pub rms: f64,
    pub openings: Vec<Opening>,
    /// `[u_start, u_end]` stretches (metres from `start`) that no beam
    /// reached: the wall is assumed to run through them.
    pub unseen: Vec<[f64; 2]>,
    /// How thick the wall is behind its face, as the rooms take it (absent
    /// in plans written before them, and where no room was closed).
    #[serde(default)]
    pub thickness: Option<Thickness>,
    /// Per story, where the rooms take the wall to run: to the walls it
    /// meets. Past the fitted `start` and `end` this is inferred.
    #[serde(default)]
    pub reach: Vec<Reach>,
}

/// A wall's run on one story as the rooms close it, project frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Reach {
    pub story: usize,
    pub start: [f64; 2],
    pub end: [f64; 2],
}

impl PlanWall {
    /// Unit, from `start` to `end`, and the length between them; None
    /// for a wall of no length.
    pub fn along(&self) -> Option<([f64; 2], f64)> {
        let (dx, dy) = (self.end[0] - self.start[0], self.end[1] - self.start[1]);
        let length = dx.hypot(dy);
        (length >= 1e-6).then(|| ([dx / length, dy / length], length))
    }
}

#[cfg(test)]
impl PlanWall {
    /// For tests: a wall of story 0, 3 m high, 1000 inliers, nothing else.
    pub(crate) fn plain(id: u32, start: [f64; 2], end: [f64; 2], normal: [f64; 2]) -> PlanWall {
        PlanWall {
            id,
            stories: vec![0],
            start,
            end,
            z_min: 0.0,
            z_max: 3.0,
            normal,
            inliers: 1000,
            rms: 0.01,
            openings: Vec::new(),
            unseen: Vec::new(),
            thickness: None,
            reach: Vec::new(),
        }
    }
}

/// A wall's body behind its face (protocol/plan.md, "Rooms").
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Thickness {
    /// Metres from the face to the other face.
    pub value: f64,
    pub source: ThicknessSource,
    /// The plan wall that is this wall's other face, when it was seen.
    pub other_face: Option<u32>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ThicknessSource {
    /// The distance to the other face, seen behind this one.
    Measured,
    /// A stated default: exterior or partition (protocol/plan.md).
    Assumed,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanCeiling {
    pub story: usize,
    pub z: f64,
    pub inliers: u64,
    /// Extent of its points: `[x_min, y_min, x_max, y_max]`.
    pub bbox: [f64; 4],
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct PointCounts {
    pub total: u64,
    /// Assigned to a wall (with its reveals), a ceiling, a seen floor or
    /// the ground in front.
    pub explained: u64,
    /// Far outside the scan's robust extent (stray records): not fitted.
    #[serde(default)]
    pub outliers: u64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlanSetup {
    pub id: u32,
    pub position: [f64; 3],
    /// How the position is known.
    #[serde(default)]
    pub position_from: PositionFrom,
}

/// How a setup's position is known: recorded with the points, or told
/// from them where the file records none (protocol/formats.md, "Where
/// the scanner stood").
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PositionFrom {
    /// The file's pose, or the scanner's own over the link.
    #[default]
    Recorded,
    /// `--scanner x,y,z`.
    Given,
    /// Told by the order of the points (a scanner's columns).
    ScanOrder,
    /// Estimated from how the ground's returns thin out with range.
    GroundFalloff,
    /// Nothing told it: the origin.
    Assumed,
}

#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Plan {
    pub method: String,
    pub parameters: serde_json::Value,
    pub stories: Vec<PlanStory>,
    pub walls: Vec<PlanWall>,
    pub ceilings: Vec<PlanCeiling>,
    pub points: PointCounts,
    pub setups: Vec<PlanSetup>,
    /// The points' plan extent: `[x_min, y_min, x_max, y_max]`.
    pub extent: [f64; 4],
    /// Rooms closed from the walls, story by story (absent in plans
    /// written before them).
    #[serde(default)]
    pub rooms: Vec<PlanRoom>,
}

impl Plan {
    /// Walls that span story `index`.
    pub fn walls_of(&self, index: usize) -> impl Iterator<Item = &PlanWall> {
        self.walls
            .iter()
            .filter(move |w| w.stories.contains(&index))
    }

    /// The rooms of story `index`.
    pub fn rooms_of(&self, index: usize) -> impl Iterator<Item = &PlanRoom> {
        self.rooms.iter().filter(move |r| r.story == index)
    }
}

/// A room of one story: a closed polygon and which of its sides were seen
/// (protocol/plan.md, "Rooms").
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PlanRoom {
    pub id: u32,
    pub story: usize,
    /// Counter-clockwise, metres, project frame; not closed (the last
    /// vertex is not the first again).
    pub polygon: Vec<[f64; 2]>,
    /// m².
    pub area: f64,
    /// One per side of `polygon`, side k from vertex k to k + 1.
    pub edges: Vec<RoomEdge>,
    /// The share of the perimeter that runs along wall seen there.
    pub confidence: f64,
    /// Returns inside the room, its walls' faces included.
    pub points: u64,
}

impl PlanRoom {
    /// Where its label goes: a point inside it, also for an L-shaped room
    /// whose centroid lies outside.
    pub fn label_point(&self) -> [f64; 2] {
        use geo::InteriorPoint;
        crate::rooms::shape::polygon(&self.polygon)
            .interior_point()
            .map(|p| [p.x(), p.y()])
            .unwrap_or_else(|| self.polygon.first().copied().unwrap_or([0.0, 0.0]))
    }

    /// "12.3 m²".
    pub fn area_label(&self) -> String {
        format!("{:.1} m²", self.area)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RoomEdge {
    /// The plan wall this side runs along (its face, or the back of it at
    /// an assumed thickness); null where the side was inferred.
    pub wall: Option<u32>,
    /// The wall's face was seen along most of this side.
    pub seen: bool,
}
