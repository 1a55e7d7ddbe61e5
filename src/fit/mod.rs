//! Story and wall fitting: from points in the project frame to a [`Plan`].
//!
//! [`Method::Paper`] is Johnston & Zakhor's method as written, so its
//! results can be reproduced. [`Method::Default`] keeps its structure
//! (ceilings and story boundaries from horizontal evidence, walls as
//! vertical planes, plans from their intersection with each story) and
//! answers each way the paper breaks on exterior scans; ARCHITECTURE.md
//! says how.

pub mod buckets;
pub mod cells;
mod face;
mod floors;
pub mod footprint;
mod gaps;
mod hidden_ceilings;
pub mod hull;
mod infills;
mod laps;
pub mod line;
mod obstacles;
mod openings;
mod order_stats;
mod outliers;
mod paper;
pub mod plan;
pub mod scan_order;
mod stories;
mod structure;
mod walls;
pub mod where_scanned;
mod window_rows;

pub use plan::{
    FloorSource, Opening, OpeningKind, Plan, PlanCeiling, PlanRoom, PlanSetup, PlanStory, PlanWall,
    PointCounts, PositionFrom, Reach, RoomEdge, Thickness, ThicknessSource,
};

use std::sync::atomic::AtomicBool;

use laps::Laps;
use rayon::prelude::*;
use serde::Serialize;

/// The points to fit: project frame, each with the setup that saw it.
#[derive(Debug, Clone, Default)]
pub struct FitInput {
    pub points: Vec<[f64; 3]>,
    /// Index into `setups` for each point.
    pub setup_of: Vec<u32>,
    /// Scanner positions.
    pub setups: Vec<[f64; 3]>,
}

impl FitInput {
    pub fn push_scan(&mut self, scan: &crate::cloud::Scan) {
        let n: usize = scan.setups.iter().map(|s| s.points.len()).sum();
        self.points.reserve_exact(n);
        self.setup_of.reserve_exact(n);
        for s in &scan.setups {
            let t = s.setup.pose.translation;
            let id = self.setups.len() as u32;
            self.setups.push([t.x, t.y, t.z]);
            for p in &s.points {
                self.points.push(p.xyz());
                self.setup_of.push(id);
            }
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Better on every axis (the default).
    Default,
    /// Johnston & Zakhor as written.
    Paper,
}

/// Parameters of the default method, in metres: physical quantities, so
/// they carry over between buildings without tuning.
#[derive(Debug, Clone, Serialize)]
pub struct Params {
    /// Range noise (1 sigma) assumed at least; the scan's own, measured on
    /// its strongest planes, is used when larger. Points within 3 sigma of
    /// a plane are its inliers.
    pub noise: f64,
    /// Shorter vertical planes are not walls (reveals, trunks): a stripe
    /// of a wall seen through one window at a grazing angle can be as
    /// short as 0.5 m; cabinet sides, as long, stop short of the ceiling.
    pub min_wall_length: f64,
    /// Lines are proposed (Hough) along at least this much vertical
    /// evidence, half of it in votes.
    pub min_proposal_length: f64,
    /// Lower vertical planes are not walls (car bodies, sills).
    pub min_wall_height: f64,
    /// A wall's top must come this close to its story's ceiling (blinds do not).
    pub ceiling_contact: f64,
    /// The longest unseen stretch bridged within one wall.
    pub max_gap: f64,
    /// Ceilings closer than this are one story.
    pub min_story_height: f64,
    /// Smaller horizontal patches are not ceilings or floors, m².
    pub min_ceiling_area: f64,
    /// Grid cell for vertical evidence.
    pub cell: f64,
}

impl Default for Params {
    fn default() -> Self {
        Params {
            noise: 0.01,
            min_wall_length: 0.5,
            min_proposal_length: 0.8,
            min_wall_height: 0.5,
            ceiling_contact: 0.35,
            max_gap: 2.0,
            min_story_height: 2.2,
            min_ceiling_area: 1.0,
            cell: 0.05,
        }
    }
}

pub use paper::PaperParams;

pub fn fit(input: &FitInput, method: Method) -> Plan {
    match method {
        Method::Default => fit_default(input, &Params::default()),
        Method::Paper => unhalted(with_outliers(input, None, |bulk| {
            Some(paper::fit(bulk, &PaperParams::default()))
        })),
    }
}

/// The plan of a fit that nothing can halt.
fn unhalted(plan: Option<Plan>) -> Plan {
    plan.unwrap_or_else(|| unreachable!("a fit nobody can halt was halted"))
}

fn extent_of(input: &FitInput) -> [f64; 4] {
    let mut e = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for p in &input.points {
        e = [
            e[0].min(p[0]),
            e[1].min(p[1]),
            e[2].max(p[0]),
            e[3].max(p[1]),
        ];
    }
    if input.points.is_empty() { [0.0; 4] } else { e }
}

/// Scanner positions as the plan lists them, numbered in order.
pub fn plan_setups(positions: &[[f64; 3]]) -> Vec<PlanSetup> {
    positions
        .iter()
        .enumerate()
        .map(|(i, p)| PlanSetup {
            id: i as u32,
            position: *p,
            position_from: PositionFrom::Recorded,
        })
        .collect()
}

/// Beams sampled for openings: enough to outline every window.
const OPENING_SAMPLES: usize = 400_000;

/// [`fit`] of an input the caller is done with: the default method puts
/// the points in its cell order in their place, not beside them, so a
/// batch fit holds them once.
pub fn fit_owned(input: FitInput, method: Method) -> Plan {
    match method {
        Method::Default => {
            let started = std::time::Instant::now();
            let ordered = cells::into_cell_order(input, Params::default().cell);
            tracing::debug!("cell order: {:.3} s", started.elapsed().as_secs_f64());
            fit(&ordered, method)
        }
        Method::Paper => fit(&input, method),
    }
}

pub fn fit_default(input: &FitInput, params: &Params) -> Plan {
    unhalted(fit_default_unless_halted(
        input,
        params,
        &AtomicBool::new(false),
    ))
}

/// [`fit_default`], or `None` once `halt` is set (checked as each stage
/// ends).
pub fn fit_default_unless_halted(
    input: &FitInput,
    params: &Params,
    halt: &AtomicBool,
) -> Option<Plan> {
    let mut plan = with_outliers(input, Some(params.cell), |ordered| {
        let laps = Laps::new(halt);
        fit_bulk(ordered, params, &laps)
    })?;
    infills::leave_out(&mut plan);
    Some(plan)
}

/// `fit` of the points within the scan's robust extent, with the rooms its
/// walls close; the plan counts every point, and the rest as outliers.
/// With `cell_order`, the fit and the rooms take the points in that
/// plan-cell order ([`cells::in_cell_order`]).
fn with_outliers(
    input: &FitInput,
    cell_order: Option<f64>,
    fit: impl FnOnce(&FitInput) -> Option<Plan>,
) -> Option<Plan> {
    let started = std::time::Instant::now();
    let (bulk, outliers) = outliers::without_outliers(input);
    tracing::debug!("outliers: {:.3} s", started.elapsed().as_secs_f64());
    let bulk = match cell_order {
        Some(cell) => cells::in_cell_order(&bulk, cell),
        None => std::borrow::Cow::Borrowed(&*bulk),
    };
    let mut plan = fit(&bulk)?;
    let (rooms, closure) = crate::rooms::of(&plan, &bulk, cell_order);
    plan.rooms = rooms;
    for (w, c) in plan.walls.iter_mut().zip(closure) {
        w.thickness = c.thickness;
        w.reach = c.reach;
    }
    plan.points.total = input.points.len() as u64;
    plan.points.outliers = outliers;
    Some(plan)
}

fn fit_bulk(input: &FitInput, params: &Params, laps: &Laps) -> Option<Plan> {
    let (candidates, measured) = walls::candidates(input, params, laps)?;
    let params = &measured;
    // Obstacles in front of the building go first: the ground behind a
    // hedge is not inside.
    let candidates = without_obstacles(input, candidates);
    // Ceilings from what the candidates leave unexplained; the candidates
    // that reach a ceiling are structure.
    // A halted fit stops between these steps too: each takes a tenth of
    // a second or so at millions of points.
    let beams = openings::beams(input, params, &candidates, 0, None);
    laps.go_on()?;
    let is_wall = wall_mask(&candidates, &beams);
    let mut horizontal = stories::find(
        input,
        params,
        &candidates,
        &is_wall,
        &beams.interior,
        &beams.in_reveal,
    );
    drop(is_wall);
    laps.go_on()?;
    hidden_ceilings::infer(input, &candidates, &beams, params.noise, &mut horizontal);
    laps.done("ceilings")?;
    let kept = keep_structure(input, candidates, &horizontal, params, &beams.in_reveal);
    // The beams again, through structure only: a car's side is not a wall
    // the ground behind it is inside of.
    let beams = beams_again(input, params, &kept, beams);
    laps.go_on()?;
    let (kept, beams) = gaps::split_open(input, params, kept, beams, &horizontal);
    let (mut kept, beams) = without_pieces_in_front(input, params, kept, beams);
    laps.done("beams")?;
    // One opening per hole changes no wall: the crossings, grouped by
    // wall once, serve the openings and the unseen stretches, and which
    // walls are facades serves the openings and their kinds.
    let mut crossings = beams.by_wall(kept.len());
    let facades = openings::facades(&kept, &beams);
    openings::attach(input, &mut kept, &beams, &crossings, &facades);
    let past_ends = openings::attach_past_ends(input, &mut kept, &beams, &facades, OPENING_SAMPLES);
    for c in &past_ends {
        crossings[c.wall as usize].push(c);
    }
    openings::one_per_hole(&mut kept);
    window_rows::split_stories(&mut kept, &facades, &mut horizontal);
    laps.go_on()?;
    floors(input, params, &kept, &beams, &mut horizontal);
    laps.done("floors")?;
    openings::classify(&mut kept, &facades, &horizontal);
    gaps::mark_unseen(input, &mut kept, &crossings);
    let explained = openings::explained(input, params, &kept, &horizontal);
    laps.done("openings and explained points")?;
    Some(Plan {
        method: "default".into(),
        parameters: serde_json::to_value(params).unwrap_or_default(),
        stories: horizontal.stories.clone(),
        walls: numbered(kept.iter().map(|w| w.to_plan()).collect()),
        ceilings: horizontal.ceilings.clone(),
        points: PointCounts {
            total: input.points.len() as u64,
            explained,
            outliers: 0,
        },
        setups: plan_setups(&input.setups),
        extent: extent_of(input),
        rooms: Vec::new(),
    })
}

/// The candidates that are not obstacles in front of the building.
fn without_obstacles(input: &FitInput, candidates: Vec<walls::Wall>) -> Vec<walls::Wall> {
    let candidates = obstacles::cut_at_facades(input, candidates);
    let outside = obstacles::in_front(input, &candidates);
    candidates
        .into_iter()
        .zip(outside)
        .filter_map(|(w, out)| {
            if out {
                tracing::debug!("in front of the building: {w}");
            }
            (!out).then_some(w)
        })
        .collect()
}

/// `kept` less the pieces that [`gaps::split_open`] cut out of a wall and
/// that stand in front of the building (a car's end on the line of a
/// partition behind the facade), with the beams through what is left.
fn without_pieces_in_front(
    input: &FitInput,
    params: &Params,
    kept: Vec<walls::Wall>,
    beams: openings::Beams,
) -> (Vec<walls::Wall>, openings::Beams) {
    let before = kept.len();
    let kept = without_obstacles(input, kept);
    if kept.len() == before {
        return (kept, beams);
    }
    let beams = beams_again(input, params, &kept, beams);
    (kept, beams)
}

/// The beams through `walls`, a subset of the walls `before` was made
/// for: only what crossed one of those can cross one of these.
fn beams_again(
    input: &FitInput,
    params: &Params,
    walls: &[walls::Wall],
    before: openings::Beams,
) -> openings::Beams {
    let crossed: Vec<bool> = before
        .interior
        .iter()
        .zip(&before.in_reveal)
        .map(|(a, b)| *a || *b)
        .collect();
    // The first beams' flags go before the second's are made (a byte a
    // point each: the daemon's peak is during its refits).
    drop(before);
    openings::beams(input, params, walls, OPENING_SAMPLES, Some(&crossed))
}

/// Wall inliers and reveal points.
fn wall_mask(walls: &[walls::Wall], beams: &openings::Beams) -> Vec<bool> {
    let mut is_wall = beams.in_reveal.clone();
    for w in walls {
        for &i in &w.inliers {
            is_wall[i as usize] = true;
        }
    }
    is_wall
}

/// The candidates that behave like structure, with the stories they span.
fn keep_structure(
    input: &FitInput,
    candidates: Vec<walls::Wall>,
    h: &stories::Horizontal,
    params: &Params,
    in_reveal: &[bool],
) -> Vec<walls::Wall> {
    let flags = structure::structural_mask(input, &candidates, h, params, in_reveal);
    candidates
        .into_iter()
        .zip(flags)
        .filter_map(|(w, stories)| {
            tracing::debug!("candidate {w}: stories {stories:?}");
            stories.map(|stories| walls::Wall { stories, ..w })
        })
        .collect()
}

/// Inside the walls' hull by this much, metres: the outer faces are not
/// inside, even where a beam grazed past a corner (every exterior wall is
/// thicker).
const OUTER_FACE: f64 = 0.15;

/// Every story's floor, seen or inferred, from the beams through structure.
fn floors(
    input: &FitInput,
    params: &Params,
    kept: &[walls::Wall],
    beams: &openings::Beams,
    h: &mut stories::Horizontal,
) {
    let is_wall = wall_mask(kept, beams);
    // Inside the walls' hull: a beam through a window front and back ends
    // on the ground behind the building, which is not inside.
    let hull = hull::Hull::of_walls(kept);
    let interior: Vec<bool> = input
        .points
        .par_iter()
        .zip(beams.inside_but_direct(kept))
        .map(|(p, inside)| inside && hull.holds([p[0], p[1]], OUTER_FACE))
        .collect();
    let ceilings: Vec<f64> = h.stories.iter().map(|s| s.ceiling_z).collect();
    let mut evidence = stories::floor_evidence(input, params, &is_wall, &interior, &ceilings);
    evidence.ceiling_ranges = h.stories.iter().map(|s| s.ceiling_range).collect();
    evidence.sills = sills(kept, &ceilings);
    h.stories = floors::assign(&evidence);
    // Points on the ground in front are explained too: as ground.
    h.planes.extend(evidence.ground_plane);
    for s in &h.stories {
        tracing::debug!(
            "story {}: floor {:.3} {:?} {:?}",
            s.index,
            s.floor_z,
            s.floor_source,
            s.floor_range
        );
        if s.floor_source == FloorSource::Seen {
            h.planes.push(s.floor_z);
        }
    }
}

/// The bottoms of the openings under which the wall was seen, per story
/// (between the ceiling below and its own).
fn sills(walls: &[walls::Wall], ceilings: &[f64]) -> Vec<Vec<f64>> {
    let mut sills = vec![Vec::new(); ceilings.len()];
    let openings = walls.iter().flat_map(|w| &w.openings);
    for o in openings.filter(|o| o.bottom_seen) {
        if let Some(k) = ceilings.iter().position(|c| o.z_min < *c) {
            sills[k].push(o.z_min);
        }
    }
    sills
}

/// Ids in a canonical order (by direction, then position) so that the
/// same scan always numbers its walls the same way.
fn numbered(mut walls: Vec<PlanWall>) -> Vec<PlanWall> {
    walls.sort_by(|a, b| {
        let key = |w: &PlanWall| {
            (
                (w.normal[1].atan2(w.normal[0]) * 1e4).round() as i64,
                ((w.start[0] + w.end[0]) * 1e3).round() as i64,
                ((w.start[1] + w.end[1]) * 1e3).round() as i64,
            )
        };
        key(a).cmp(&key(b))
    });
    for (i, w) in walls.iter_mut().enumerate() {
        w.id = i as u32;
    }
    walls
}
