//! `fenestra suggest`: where the tripod goes next. Candidate positions
//! stand outside the footprint on rings around it, clear of obstacles, on
//! the ground; each is scored by casting a sweep of rays through the
//! building as the plan knows it ([`model`]) and counting what it would
//! newly see: wall faces not yet seen, story by story (weighted most,
//! counted once each however large, and only by the chance of seeing
//! them: a face behind a facade nobody has seen yet counts for
//! [`model::UNSEEN_OPEN`] of one), their area, and ceiling area. The best
//! are returned with the gain they predict and one line a crew can read.
//!
//! What is predicted is inferred, not measured: the model knows only the
//! walls and openings seen so far, and takes a quarter of an unseen
//! facade to be open.

pub mod coverage;
pub mod model;
pub mod site;

use rustc_hash::FxHashMap as HashMap;

use rayon::prelude::*;
use serde::Serialize;

use crate::fit::{FitInput, Plan, footprint};
use model::{Face, Model, Seen, UNSEEN_OPEN};
use site::Site;

#[derive(Debug, Clone)]
pub struct Params {
    /// Suggestions wanted.
    pub count: usize,
    /// The scanner's horizontal field of view, degrees (360: all round).
    pub fov_deg: f64,
    /// Angular step of the predicted sweep, degrees.
    pub step_deg: f64,
    /// Elevations swept, degrees above the horizon.
    pub elevation_deg: [f64; 2],
    /// Rings of candidates this far from the footprint, metres.
    pub distances: Vec<f64>,
    /// Candidates along a ring this far apart, metres.
    pub spacing: f64,
    /// Suggestions at least this far apart, metres.
    pub separation: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            count: 3,
            fov_deg: 360.0,
            step_deg: 1.5,
            elevation_deg: [-30.0, 70.0],
            distances: vec![3.0, 6.0, 10.0, 15.0, 20.0, 25.0],
            spacing: 3.0,
            separation: 5.0,
        }
    }
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Expected {
    /// Wall faces (one per wall and story) not yet seen that this setup
    /// is expected to see under [`WELL_SEEN`] or more: the sum of each
    /// face's chance, rounded.
    pub walls: usize,
    pub wall_m2: f64,
    pub ceiling_m2: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Suggestion {
    /// The scanner's centre: on the ground there, at the current setup's
    /// height above its ground.
    pub position: [f64; 3],
    pub expected: Expected,
    pub reason: String,
}

/// What the scan has seen so far.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct SeenSoFar {
    pub wall_m2: f64,
    pub ceiling_m2: f64,
    /// The footprint's area times its stories.
    pub interior_m2: f64,
    /// The share of it whose ceiling was seen.
    pub interior_seen_fraction: f64,
}

#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct Suggestions {
    pub suggestions: Vec<Suggestion>,
    pub seen: SeenSoFar,
}

/// A candidate's predicted gain.
#[derive(Debug, Clone, Default)]
struct Gain {
    faces: HashMap<Face, f64>,
    /// Solid angle of each face in view, steradians (how many points it
    /// would get, at any angular step): through what is known to be
    /// open, and through facades not seen yet, whose openings are a guess.
    views: HashMap<Face, [f64; 2]>,
    ceiling_m2: f64,
    /// Wall area newly seen by the hull edge the rays came in through.
    through: HashMap<usize, f64>,
}

impl Gain {
    /// New faces count most, each once however large, then ceiling area.
    fn score(&self) -> f64 {
        10.0 * self.faces_expected() + self.ceiling_m2 / 10.0
    }

    /// The faces expected to be seen well: each by the chance that it
    /// is, softly by the solid angle it is seen under.
    fn faces_expected(&self) -> f64 {
        let well = |omega: f64| 1.0 - (-omega / WELL_SEEN).exp();
        self.views
            .values()
            .map(|&[known, guessed]| well(known).max(UNSEEN_OPEN * well(known + guessed)))
            .sum()
    }
}

/// A face seen under this solid angle counts as seen (16 square degrees:
/// a door 25 m away, a window's view of a wall 10 m behind it).
pub const WELL_SEEN: f64 = 0.005;

fn round(v: f64) -> f64 {
    (v * 10.0).round() / 10.0
}

/// The best next setups for a scan of `input` fitted as `plan`, the
/// current setup standing at `scanner`.
pub fn suggest(plan: &Plan, input: &FitInput, scanner: [f64; 3], params: &Params) -> Suggestions {
    let Some(hull) = footprint::footprint(plan, input) else {
        return Suggestions {
            suggestions: Vec::new(),
            seen: seen_so_far(plan, None),
        };
    };
    let site = Site::new(input, scanner, |p| footprint::contains(&hull, p));
    let models = Model::hypotheses(plan, input, hull, &site.obstacles);
    let Some(model) = models.first() else {
        return Suggestions {
            suggestions: Vec::new(),
            seen: seen_so_far(plan, None),
        };
    };
    let candidates: Vec<[f64; 3]> = rings(&model.hull, params)
        .into_iter()
        .filter(|p| site.clear(*p, 1.0) && (p[0] - scanner[0]).hypot(p[1] - scanner[1]) > 2.0)
        .map(|p| [p[0], p[1], site.ground_at(p) + site.height])
        .collect();
    let mut scored: Vec<Predicted> = candidates
        .par_iter()
        .map(|&c| predict(&models, c, params))
        .collect();
    scored.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut chosen: Vec<Predicted> = Vec::new();
    for p in scored {
        if chosen.len() == params.count {
            break;
        }
        let at = p.position;
        let apart = chosen
            .iter()
            .all(|q| (at[0] - q.position[0]).hypot(at[1] - q.position[1]) >= params.separation);
        if apart && p.score > 0.0 {
            chosen.push(p);
        }
    }
    Suggestions {
        suggestions: chosen
            .into_iter()
            .map(|p| Suggestion {
                position: p.position.map(|v| (v * 1000.0).round() / 1000.0),
                reason: reason(model, &p),
                expected: p.expected,
            })
            .collect(),
        seen: seen_so_far(plan, Some(model)),
    }
}

/// What a setup at one position is expected to add.
struct Predicted {
    position: [f64; 3],
    score: f64,
    expected: Expected,
    /// Where it comes from, on the footprint as seen.
    seen_footprint: Gain,
}

/// The gain of a setup at `c`, averaged over the footprints the scan
/// allows (`models`): on those it would stand inside, it adds nothing.
fn predict(models: &[Model], c: [f64; 3], params: &Params) -> Predicted {
    let gains: Vec<Gain> = models
        .iter()
        .map(|m| {
            if footprint::contains(&m.hull, [c[0], c[1]]) {
                Gain::default()
            } else {
                sweep(m, c, params)
            }
        })
        .collect();
    let n = gains.len().max(1) as f64;
    let mean = |f: &dyn Fn(&Gain) -> f64| gains.iter().map(f).sum::<f64>() / n;
    Predicted {
        position: c,
        score: mean(&Gain::score),
        expected: Expected {
            walls: mean(&Gain::faces_expected).round() as usize,
            wall_m2: round(mean(&|g| g.faces.values().sum())),
            ceiling_m2: round(mean(&|g| g.ceiling_m2)),
        },
        seen_footprint: gains.into_iter().next().unwrap_or_default(),
    }
}

/// Candidate spots: the footprint's sides pushed out by each distance,
/// every `spacing`, corners included.
fn rings(hull: &[[f64; 2]], params: &Params) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let n = hull.len();
    for &d in &params.distances {
        for i in 0..n {
            let (a, b) = (hull[i], hull[(i + 1) % n]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            if len < 1e-6 {
                continue;
            }
            let out_n = [(b[1] - a[1]) / len, -(b[0] - a[0]) / len];
            // Round the corner at `a` from the previous side's normal.
            let p = hull[(i + n - 1) % n];
            let plen = (a[0] - p[0]).hypot(a[1] - p[1]).max(1e-9);
            let prev_n = [(a[1] - p[1]) / plen, -(a[0] - p[0]) / plen];
            let turn = (prev_n[0] * out_n[1] - prev_n[1] * out_n[0])
                .atan2(prev_n[0] * out_n[0] + prev_n[1] * out_n[1]);
            let arc = ((turn.abs() * d / params.spacing).ceil() as usize).max(1);
            let base = prev_n[1].atan2(prev_n[0]);
            for k in 1..arc {
                let angle = base + turn * k as f64 / arc as f64;
                out.push([a[0] + d * angle.cos(), a[1] + d * angle.sin()]);
            }
            let steps = (len / params.spacing).ceil().max(1.0) as usize;
            for k in 0..=steps {
                let f = k as f64 / steps as f64;
                out.push([
                    a[0] + f * (b[0] - a[0]) + d * out_n[0],
                    a[1] + f * (b[1] - a[1]) + d * out_n[1],
                ]);
            }
        }
    }
    out
}

/// The predicted gain of a setup at `c`: a sweep of rays, each adding
/// what it newly shows.
fn sweep(model: &Model, c: [f64; 3], params: &Params) -> Gain {
    let step = params.step_deg.to_radians();
    let [e0, e1] = params.elevation_deg.map(f64::to_radians);
    let columns = ((params.fov_deg.to_radians() / step).round() as usize).max(1);
    let rows = (((e1 - e0) / step).round() as usize).max(1);
    // The field of view is centred on the building.
    let centre = {
        let n = model.hull.len() as f64;
        let (x, y) = model
            .hull
            .iter()
            .fold((0.0, 0.0), |s, v| (s.0 + v[0], s.1 + v[1]));
        (y / n - c[1]).atan2(x / n - c[0])
    };
    let first = centre - params.fov_deg.to_radians() / 2.0;
    let mut gain = Gain::default();
    let mut out = Vec::new();
    for col in 0..columns {
        let az = first + (col as f64 + 0.5) * step;
        for row in 0..rows {
            let el = e0 + (row as f64 + 0.5) * step;
            let d = [el.cos() * az.cos(), el.cos() * az.sin(), el.sin()];
            let omega = el.cos() * step * step;
            out.clear();
            model.cast(c, d, omega, (col * rows + row) as u64, &mut out);
            for &(seen, weight, entry) in &out {
                match seen {
                    Seen::Wall { face, m2 } => {
                        *gain.faces.entry(face).or_default() += m2 * weight;
                        let view = gain.views.entry(face).or_default();
                        // A weight below one: behind a facade not seen yet.
                        view[usize::from(weight < 1.0)] += omega;
                        *gain.through.entry(entry).or_default() += m2 * weight;
                    }
                    Seen::Ceiling { m2 } => gain.ceiling_m2 += m2 * weight,
                }
            }
        }
    }
    gain
}

/// Which way side `e` of the footprint faces, as a crew says it.
fn compass(hull: &[[f64; 2]], e: usize) -> &'static str {
    let (a, b) = (hull[e], hull[(e + 1) % hull.len()]);
    let angle = (-(b[0] - a[0])).atan2(b[1] - a[1]).to_degrees();
    const NAMES: [&str; 8] = [
        "east",
        "north-east",
        "north",
        "north-west",
        "west",
        "south-west",
        "south",
        "south-east",
    ];
    NAMES[((angle.rem_euclid(360.0) + 22.5) / 45.0) as usize % 8]
}

/// One line for the crew: which facades are new from there, how many
/// wall faces it should add through which sides, and the ceiling.
fn reason(model: &Model, p: &Predicted) -> String {
    let g = &p.seen_footprint;
    let mut parts = Vec::new();
    let unseen: Vec<&str> = g
        .faces
        .iter()
        .filter_map(|(f, a)| match f {
            Face::EdgeOuter(e, _) if *a >= 1.0 => Some(compass(&model.hull, *e)),
            _ => None,
        })
        .collect();
    if !unseen.is_empty() {
        parts.push(format!("the unseen {} facade", list(&unseen)));
    }
    let mut sides: Vec<(usize, f64)> = g
        .through
        .iter()
        .filter(|(_, a)| **a >= 1.0)
        .map(|(e, a)| (*e, *a))
        .collect();
    sides.sort_by(|a, b| b.1.total_cmp(&a.1));
    if p.expected.walls > 0 {
        let names: Vec<&str> = sides
            .iter()
            .take(2)
            .map(|(e, _)| compass(&model.hull, *e))
            .collect();
        parts.push(format!(
            "about {} new wall faces, through the {} side",
            p.expected.walls,
            list(&names)
        ));
    }
    if p.expected.ceiling_m2 >= 1.0 {
        parts.push(format!("{:.0} m² of ceiling", p.expected.ceiling_m2));
    }
    if parts.is_empty() {
        "little that is new from here".into()
    } else {
        parts.join("; ")
    }
}

fn list(names: &[&str]) -> String {
    let mut v: Vec<&str> = names.to_vec();
    v.sort();
    v.dedup();
    match v.len() {
        0 => String::new(),
        1 => v[0].into(),
        _ => format!("{} and {}", v[..v.len() - 1].join(", "), v[v.len() - 1]),
    }
}

fn seen_so_far(plan: &Plan, model: Option<&Model>) -> SeenSoFar {
    let wall_m2: f64 = plan
        .walls
        .iter()
        .map(|w| {
            let len = (w.end[0] - w.start[0]).hypot(w.end[1] - w.start[1]);
            let holes: f64 = w
                .openings
                .iter()
                .map(|o| (o.u_end - o.u_start) * (o.z_max - o.z_min))
                .sum();
            let unseen: f64 = w.unseen.iter().map(|u| u[1] - u[0]).sum();
            ((len - unseen) * (w.z_max - w.z_min) - holes).max(0.0)
        })
        .sum();
    let ceiling_m2 = model.map_or(0.0, |m| m.ceiling_seen_m2());
    let interior_m2 = model.map_or(0.0, |m| m.interior_m2());
    SeenSoFar {
        wall_m2: round(wall_m2),
        ceiling_m2: round(ceiling_m2),
        interior_m2: round(interior_m2),
        interior_seen_fraction: if interior_m2 > 0.0 {
            ((ceiling_m2 / interior_m2).min(1.0) * 1000.0).round() / 1000.0
        } else {
            0.0
        },
    }
}

/// A plan of one story, floor 0 and ceiling 3 m, for the tests.
#[cfg(test)]
pub(crate) fn one_story_plan(
    walls: Vec<crate::fit::plan::PlanWall>,
    ceilings: Vec<crate::fit::plan::PlanCeiling>,
) -> Plan {
    use crate::fit::plan::{FloorSource, PlanStory};
    Plan {
        method: "default".into(),
        parameters: serde_json::Value::Null,
        stories: vec![PlanStory {
            index: 0,
            ceiling_z: 3.0,
            ceiling_source: FloorSource::Seen,
            ceiling_range: None,
            floor_z: 0.0,
            floor_source: FloorSource::Seen,
            floor_range: [0.0, 0.0],
        }],
        walls,
        ceilings,
        points: Default::default(),
        setups: Vec::new(),
        extent: [0.0; 4],
        rooms: Vec::new(),
    }
}
