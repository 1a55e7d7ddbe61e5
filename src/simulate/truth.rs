//! The ground truth of a simulated scan (schema in protocol/truth.md):
//! stories, every wall face per story with how many returns hit it, and
//! returns counted by surface class.

use std::collections::BTreeMap;

use super::{Label, SetupSweep, Simulation};
use crate::building::rooms::ModelRoom;
use crate::building::{SurfaceClass, TruthFace, TruthOpening};
use crate::rooms::shape::{Catchment, polygon};

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TruthStory {
    pub index: usize,
    pub floor_z: f64,
    pub ceiling_z: f64,
}

/// A wall face of the geometry with how many returns hit it; the JSON
/// holds the face's fields inline.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TruthWall {
    #[serde(flatten)]
    pub face: TruthFace,
    /// Returns that hit this face (its visibility).
    pub returns: u64,
    pub seen: bool,
}

/// A room of the model with how many returns fell in it (its walls'
/// faces included; its windows' reveals, panes and blinds not).
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TruthRoom {
    #[serde(flatten)]
    pub room: ModelRoom,
    pub returns: u64,
}

/// A window or door with how many beams passed through it.
#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TruthOpeningSeen {
    #[serde(flatten)]
    pub opening: TruthOpening,
    /// Returns whose beam crossed the opening's middle plane.
    pub beams: u64,
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct TruthSetup {
    pub id: u32,
    /// Where the scanner stood.
    pub position: [f64; 3],
    pub heading_deg: f64,
    /// The pose the scan file records (with registration error).
    pub recorded_position: [f64; 3],
    pub recorded_heading_deg: f64,
    pub columns: usize,
    pub rows: usize,
    pub points: u64,
    pub missing: u64,
}

#[derive(Debug, Clone, serde::Serialize, serde::Deserialize)]
pub struct Truth {
    pub building: String,
    pub seed: u64,
    pub step_scale: f64,
    pub stories: Vec<TruthStory>,
    pub walls: Vec<TruthWall>,
    /// Windows and doors (absent in truth files written before them).
    #[serde(default)]
    pub openings: Vec<TruthOpeningSeen>,
    /// The model's rooms (absent in truth files written before them).
    #[serde(default)]
    pub rooms: Vec<TruthRoom>,
    /// Returns per surface class, and `outlier`.
    pub returns: BTreeMap<String, u64>,
    pub points: u64,
    pub setups: Vec<TruthSetup>,
}

fn heading_deg(pose: &crate::cloud::Pose) -> f64 {
    pose.rotation[(1, 0)]
        .atan2(pose.rotation[(0, 0)])
        .to_degrees()
}

/// What the returns hit, counted return by return.
struct Counts {
    /// Returns per wall face.
    per_face: Vec<u64>,
    /// Returns per surface class, and `outlier`.
    by_class: BTreeMap<String, u64>,
    /// Beams through each opening.
    beams: Vec<u64>,
    /// Returns in each room's catchment.
    in_room: Vec<u64>,
}

/// The jambs, panes and blinds of a room's windows show the opening, not
/// the room behind it.
fn shows_room(class: Option<SurfaceClass>) -> bool {
    !matches!(
        class,
        Some(
            SurfaceClass::Reveal
                | SurfaceClass::Glass
                | SurfaceClass::Facade
                | SurfaceClass::Blinds
        )
    )
}

impl Counts {
    fn new(sim: &Simulation, rooms: usize) -> Counts {
        Counts {
            per_face: vec![0; sim.geometry.faces.len()],
            by_class: SurfaceClass::ALL
                .iter()
                .map(|c| (c.name().to_string(), 0))
                .chain([("outlier".to_string(), 0)])
                .collect(),
            beams: vec![0; sim.geometry.openings.len()],
            in_room: vec![0; rooms],
        }
    }

    /// Counts the return of `label` at `hit`, from a scanner at `origin`.
    fn add(
        &mut self,
        sim: &Simulation,
        catchments: &[Catchment],
        origin: [f64; 3],
        hit: [f64; 3],
        label: Label,
    ) {
        for (o, b) in sim.geometry.openings.iter().zip(self.beams.iter_mut()) {
            *b += u64::from(crosses(o, origin, hit));
        }
        let class = match label {
            Label::Outlier => None,
            Label::Surface(s) => {
                let info = sim.geometry.surfaces[s as usize];
                if let Some(f) = info.face {
                    self.per_face[f as usize] += 1;
                }
                Some(info.class)
            }
        };
        if shows_room(class) {
            for (c, n) in catchments.iter().zip(self.in_room.iter_mut()) {
                *n += u64::from(c.holds(hit));
            }
        }
        let class = class.map_or("outlier", |c| c.name());
        *self.by_class.entry(class.to_string()).or_default() += 1;
    }
}

impl TruthSetup {
    /// Of the setup of `sweep`, which gave `points` returns.
    fn of(sweep: &SetupSweep, points: u64) -> TruthSetup {
        let s = &sweep.setup;
        let t = s.recorded_pose.translation;
        TruthSetup {
            id: s.index as u32,
            position: s.config.position,
            heading_deg: s.config.heading,
            recorded_position: [t.x, t.y, t.z],
            recorded_heading_deg: heading_deg(&s.recorded_pose),
            columns: s.columns,
            rows: s.rows,
            points,
            missing: s.cells() as u64 - points,
        }
    }
}

impl Truth {
    pub fn of(sim: &Simulation, sweeps: &[SetupSweep]) -> Truth {
        let rooms = sim.building.rooms();
        let catchments: Vec<Catchment> = rooms
            .iter()
            .map(|r| {
                let s = &sim.building.stories[r.story];
                Catchment::new(&polygon(&r.polygon), [s.floor - 0.1, s.ceiling + 0.1])
            })
            .collect();
        let mut counts = Counts::new(sim, rooms.len());
        let mut setups = Vec::new();
        for sweep in sweeps {
            let mut points = 0;
            for r in sweep.returns() {
                points += 1;
                let hit = sweep.setup.true_pose.apply(r.local);
                counts.add(sim, &catchments, sweep.setup.config.position, hit, r.label);
            }
            setups.push(TruthSetup::of(sweep, points));
        }
        Truth {
            building: sim.building.name.clone(),
            seed: sim.seed,
            step_scale: sim.step_scale(),
            stories: stories(sim),
            openings: (sim.geometry.openings.iter().zip(&counts.beams))
                .map(|(o, &beams)| TruthOpeningSeen {
                    opening: o.clone(),
                    beams,
                })
                .collect(),
            walls: (sim.geometry.faces.iter().zip(&counts.per_face))
                .map(|(f, &n)| TruthWall {
                    face: f.clone(),
                    returns: n,
                    seen: n > 0,
                })
                .collect(),
            rooms: (rooms.into_iter().zip(counts.in_room))
                .map(|(room, returns)| TruthRoom { room, returns })
                .collect(),
            returns: counts.by_class,
            points: setups.iter().map(|s| s.points).sum(),
            setups,
        }
    }
}

fn stories(sim: &Simulation) -> Vec<TruthStory> {
    (sim.building.stories.iter().enumerate())
        .map(|(index, s)| TruthStory {
            index,
            floor_z: s.floor,
            ceiling_z: s.ceiling,
        })
        .collect()
}

/// The segment from `a` to `b` crosses the opening's middle plane inside it.
fn crosses(o: &TruthOpening, a: [f64; 3], b: [f64; 3]) -> bool {
    let n = o.inward;
    let mid = [
        o.start[0] + n[0] * o.thickness / 2.0,
        o.start[1] + n[1] * o.thickness / 2.0,
    ];
    let side = |p: [f64; 3]| (p[0] - mid[0]) * n[0] + (p[1] - mid[1]) * n[1];
    let (da, db) = (side(a), side(b));
    if da.signum() == db.signum() {
        return false;
    }
    let t = da / (da - db);
    let c = [
        a[0] + t * (b[0] - a[0]),
        a[1] + t * (b[1] - a[1]),
        a[2] + t * (b[2] - a[2]),
    ];
    let dir = [o.end[0] - o.start[0], o.end[1] - o.start[1]];
    let len2 = dir[0] * dir[0] + dir[1] * dir[1];
    let u = ((c[0] - o.start[0]) * dir[0] + (c[1] - o.start[1]) * dir[1]) / len2;
    (0.0..=1.0).contains(&u) && c[2] >= o.z_min && c[2] <= o.z_max
}
