//! Which wall candidates are building structure, and the stories each
//! spans. Structure reaches up to its story's ceiling; blinds, cars and
//! cabinets stop short of it. Seen through a window from the street, a
//! wall's visible part often ends lower: the beam that would have reached
//! higher was stopped by the solid facade above the window head. Such a
//! top is hidden, not the wall's end, and counts as reaching the ceiling.

use std::collections::HashSet;

use super::stories::Horizontal;
use super::walls::Wall;
use super::{FitInput, Params};

/// A run this tall touching a story's ceiling puts a wall that is
/// structure elsewhere into that story too (a stacked wall seen only just
/// under the ceiling through the windows above).
const STACKED_RUN: f64 = 0.2;
/// Occupancy cells of the walls' faces, metres: fine enough that a beam
/// past a window's jamb is not taken for one stopped by it.
const CELL: f64 = 0.1;
/// How far above a wall's top the hidden-top test looks.
const ABOVE: f64 = 0.3;
/// Parallel walls closer behind a face than this are in its thickness:
/// blinds, panes, its own inner face.
const THICKNESS: f64 = 0.6;
/// Top points tried per wall.
const SAMPLES: usize = 60;

/// Which walls behave like building structure, and the stories each
/// spans (`None`: not structure): a run that reaches up to within
/// `ceiling_contact` of a story's ceiling, or whose top is hidden, and is
/// `min_wall_height` tall within that story. Without any ceiling, every
/// candidate stays.
pub fn structural_mask(
    input: &FitInput,
    walls: &[Wall],
    h: &Horizontal,
    params: &Params,
) -> Vec<Option<Vec<usize>>> {
    let ceilings: Vec<f64> = h.stories.iter().map(|s| s.ceiling_z).collect();
    let solid = Solid::of(input, walls);
    walls
        .iter()
        .enumerate()
        .map(|(i, w)| {
            if ceilings.is_empty() {
                return Some(Vec::new());
            }
            let hidden = top_hidden(input, walls, i, &solid);
            let below = |k: usize| {
                if k == 0 {
                    f64::NEG_INFINITY
                } else {
                    ceilings[k - 1]
                }
            };
            // The tallest run under each ceiling that reaches it.
            let reach: Vec<f64> = (0..ceilings.len())
                .map(|k| {
                    let c = ceilings[k];
                    w.runs
                        .iter()
                        .enumerate()
                        .filter_map(|(j, r)| {
                            let top_run = j + 1 == w.runs.len();
                            let top = if top_run && hidden && r[1] > below(k) && r[1] < c {
                                c
                            } else {
                                r[1]
                            };
                            let (lo, hi) =
                                (r[0].max(below(k)), top.min(c + params.ceiling_contact));
                            (hi >= c - params.ceiling_contact).then_some(hi - lo)
                        })
                        .fold(0.0, f64::max)
                })
                .collect();
            let strong = (0..ceilings.len())
                .any(|k| reach[k] >= params.min_wall_height.min(ceilings[k] - below(k)));
            strong.then(|| {
                (0..ceilings.len())
                    .filter(|&k| reach[k] >= STACKED_RUN)
                    .collect()
            })
        })
        .collect()
}

/// Where the walls' faces have points: (wall, u cell, z cell).
struct Solid(HashSet<(usize, i64, i64)>);

impl Solid {
    fn of(input: &FitInput, walls: &[Wall]) -> Solid {
        let mut cells = HashSet::new();
        for (k, w) in walls.iter().enumerate() {
            for &i in &w.inliers {
                let p = input.points[i as usize];
                let u = w.line.u([p[0], p[1]]);
                cells.insert((k, (u / CELL).floor() as i64, (p[2] / CELL).floor() as i64));
            }
        }
        Solid(cells)
    }

    /// Wall `k` has points at (u, z).
    fn at(&self, k: usize, u: f64, z: f64) -> bool {
        self.0
            .contains(&(k, (u / CELL).floor() as i64, (z / CELL).floor() as i64))
    }
}

/// Two thirds of the beams aimed just above wall `i`'s top points meet a
/// solid part of another wall first. Walls in the thickness of another (blinds, panes)
/// are never hidden: their top is the window's head.
fn top_hidden(input: &FitInput, walls: &[Wall], i: usize, solid: &Solid) -> bool {
    let w = &walls[i];
    let in_thickness = walls.iter().enumerate().any(|(j, o)| {
        let dot = o.line.n[0] * w.line.n[0] + o.line.n[1] * w.line.n[1];
        let mid = w.line.at((w.u[0] + w.u[1]) / 2.0);
        let behind = -o.line.dist(mid);
        let along = o.line.u(mid);
        j != i
            && dot.abs() > 0.99
            && behind > 0.0
            && behind < THICKNESS
            && along >= o.u[0]
            && along <= o.u[1]
    });
    if in_thickness {
        return false;
    }
    let top = w.z_max();
    let tops: Vec<u32> = w
        .inliers
        .iter()
        .copied()
        .filter(|&k| input.points[k as usize][2] >= top - 0.1)
        .collect();
    let step = tops.len().div_ceil(SAMPLES).max(1);
    let (mut tried, mut hidden) = (0, 0);
    for &k in tops.iter().step_by(step) {
        let p = input.points[k as usize];
        let s = input.setups[input.setup_of[k as usize] as usize];
        let aim = [p[0], p[1], p[2] + ABOVE];
        tried += 1;
        let blocked = walls.iter().enumerate().any(|(j, o)| {
            if j == i {
                return false;
            }
            let (ds, da) = (o.line.dist([s[0], s[1]]), o.line.dist([aim[0], aim[1]]));
            if ds.signum() == da.signum() {
                return false;
            }
            let t = ds / (ds - da);
            let c = [
                s[0] + t * (aim[0] - s[0]),
                s[1] + t * (aim[1] - s[1]),
                s[2] + t * (aim[2] - s[2]),
            ];
            let u = o.line.u([c[0], c[1]]);
            u >= o.u[0] && u <= o.u[1] && solid.at(j, u, c[2])
        });
        hidden += usize::from(blocked);
    }
    tried > 0 && 3 * hidden >= 2 * tried
}
