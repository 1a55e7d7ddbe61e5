//! Which wall candidates are building structure, and the stories each
//! spans. Structure reaches up to its story's ceiling; blinds, cars and
//! cabinets stop short of it. Seen through a window from the street, a
//! wall's visible part often ends lower: the beam that would have reached
//! higher was stopped by the solid facade above the window head. Such a
//! top is hidden, not the wall's end, and counts as reaching the ceiling.

use std::sync::OnceLock;

use rayon::prelude::*;

use super::face::FaceGrid;
use super::stories::Horizontal;
use super::walls::Wall;
use super::{FitInput, Params};

/// A run this tall touching a story's ceiling puts a wall that is
/// structure elsewhere into that story too (a stacked wall seen only just
/// under the ceiling through the windows above).
const STACKED_RUN: f64 = 0.2;
/// A run this tall within a story puts a wall that is structure
/// elsewhere into that story too, though it stops short of the ceiling:
/// the same wall seen through a lower window, its top hidden by a
/// lintel that is not its own.
const TALL_RUN: f64 = 1.2;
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
///
/// A wall is structure only if it is without the points in the reveals
/// of the walls it was seen through (`in_reveal`, by point): window jambs
/// stacked story on story, joined on one line to a cabinet's side beyond,
/// are no wall, and the cabinet's side alone is judged. A wall that is
/// structure without them keeps the stories it spans with them (a side
/// wall's inner face by the facade). What stands in another's thickness
/// (a blind) is not judged again: the plan leaves it out later, and the
/// rooms do not count its returns as theirs ([`super::infills`]).
pub fn structural_mask(
    input: &FitInput,
    walls: &[Wall],
    h: &Horizontal,
    params: &Params,
    in_reveal: &[bool],
) -> Vec<Option<Vec<usize>>> {
    // An inferred ceiling is reached at the lowest it can be: the highest
    // return under it.
    let ceilings: Vec<f64> = h.stories.iter().map(|s| s.ceiling_range()[0]).collect();
    if ceilings.is_empty() {
        return vec![Some(Vec::new()); walls.len()];
    }
    let below = |k: usize| {
        if k == 0 {
            f64::NEG_INFINITY
        } else {
            ceilings[k - 1]
        }
    };
    // The tallest run under each ceiling that reaches it (with the top run
    // carried up to the ceiling when its top is hidden).
    let reach = |w: &Wall, hidden: bool| -> Vec<f64> {
        (0..ceilings.len())
            .map(|k| {
                let c = ceilings[k];
                w.runs
                    .iter()
                    .enumerate()
                    .filter_map(|(j, r)| {
                        let lifted = hidden && j + 1 == w.runs.len() && r[1] > below(k) && r[1] < c;
                        let top = if lifted { c } else { r[1] };
                        let (lo, hi) = (r[0].max(below(k)), top.min(c + params.ceiling_contact));
                        (hi >= c - params.ceiling_contact).then_some(hi - lo)
                    })
                    .fold(0.0, f64::max)
            })
            .collect()
    };
    let strong = |reach: &[f64]| {
        (0..ceilings.len()).any(|k| reach[k] >= params.min_wall_height.min(ceilings[k] - below(k)))
    };
    let solid = Solid::new(input, walls);
    // The stories `w` spans, judged in the place of wall `i`.
    let stories_of = |i: usize, w: &Wall| -> Option<Vec<usize>> {
        let mut r = reach(w, false);
        if !strong(&r) && top_hidden(input, walls, i, w, &solid) {
            r = reach(w, true);
        }
        // Within a story, the tallest part of a run.
        let tall = |k: usize| {
            w.runs
                .iter()
                .map(|r| r[1].min(ceilings[k]) - r[0].max(below(k)))
                .fold(0.0, f64::max)
                >= TALL_RUN
        };
        strong(&r).then(|| {
            (0..ceilings.len())
                .filter(|&k| r[k] >= STACKED_RUN || tall(k))
                .collect()
        })
    };
    walls
        .par_iter()
        .enumerate()
        .map(|(i, w)| {
            let stories = stories_of(i, w)?;
            if in_thickness(walls, i, w) {
                return Some(stories);
            }
            match beyond_reveals(input, w, in_reveal) {
                None => Some(stories),
                Some(rest) => {
                    let stands = rest.is_some_and(|rest| stories_of(i, &rest).is_some());
                    if !stands {
                        tracing::debug!("structure only with the points in reveals: {w}");
                    }
                    stands.then_some(stories)
                }
            }
        })
        .collect()
}

/// `w` without the points in reveals (`None`: it has none there), if
/// anything is left that is a wall's.
fn beyond_reveals(input: &FitInput, w: &Wall, in_reveal: &[bool]) -> Option<Option<Wall>> {
    let own: Vec<u32> = w
        .inliers
        .iter()
        .copied()
        .filter(|&k| !in_reveal[k as usize])
        .collect();
    (own.len() < w.inliers.len()).then(|| super::walls::whole(input, w.line, own, w.rms))
}

/// Where each wall's face has points, built for a wall when a beam first
/// meets it (few walls ever stand in the way).
struct Solid<'a> {
    input: &'a FitInput,
    walls: &'a [Wall],
    grids: Vec<OnceLock<FaceGrid>>,
}

impl<'a> Solid<'a> {
    fn new(input: &'a FitInput, walls: &'a [Wall]) -> Solid<'a> {
        Solid {
            input,
            walls,
            grids: walls.iter().map(|_| OnceLock::new()).collect(),
        }
    }

    /// Wall `k` has points at (u, z).
    fn at(&self, k: usize, u: f64, z: f64) -> bool {
        self.grids[k]
            .get_or_init(|| FaceGrid::of(self.input, &self.walls[k], CELL))
            .at(u, z)
    }
}

/// `w`, in the place of wall `i`, stands in the thickness of another,
/// parallel and just behind it: a blind, a pane, the other's inner face.
fn in_thickness(walls: &[Wall], i: usize, w: &Wall) -> bool {
    walls.iter().enumerate().any(|(j, o)| {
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
    })
}

/// Two thirds of the beams aimed just above the top points of `w`, in
/// the place of wall `i`, meet a solid part of another wall first. Walls
/// in the thickness of another (blinds, panes) are never hidden: their
/// top is the window's head.
fn top_hidden(input: &FitInput, walls: &[Wall], i: usize, w: &Wall, solid: &Solid) -> bool {
    if in_thickness(walls, i, w) {
        return false;
    }
    let tops = top_points(input, w);
    let step = tops.len().div_ceil(SAMPLES).max(1);
    let (mut tried, mut hidden) = (0, 0);
    for &k in tops.iter().step_by(step) {
        let p = input.points[k as usize];
        let s = input.setups[input.setup_of[k as usize] as usize];
        let aim = [p[0], p[1], p[2] + ABOVE];
        tried += 1;
        let blocked = walls.iter().enumerate().any(|(j, o)| {
            j != i
                && o.meets(s, aim).is_some_and(|(t, u, z)| {
                    (0.0..=1.0).contains(&t) && u >= o.u[0] && u <= o.u[1] && solid.at(j, u, z)
                })
        });
        hidden += usize::from(blocked);
    }
    tried > 0 && 3 * hidden >= 2 * tried
}

/// Top points of a sparsely seen wall: at least this many.
const MIN_TOPS: usize = 5;

/// The points at the top of a wall's highest run: those within 0.1 m of
/// it, or the [`MIN_TOPS`] highest in the run. Inliers strewn above the
/// runs (a few through the windows of the stories above) are not its top.
fn top_points(input: &FitInput, w: &Wall) -> Vec<u32> {
    let Some(&[low, top]) = w.runs.last() else {
        return Vec::new();
    };
    let z = |k: u32| input.points[k as usize][2];
    let run = || {
        w.inliers
            .iter()
            .copied()
            .filter(|&k| (low..=top).contains(&z(k)))
    };
    // The MIN_TOPS-th highest, without sorting the run.
    let mut heights: Vec<f64> = run().map(z).collect();
    let floor = if heights.len() >= MIN_TOPS {
        let (_, &mut h, _) = heights.select_nth_unstable_by(MIN_TOPS - 1, |a, b| b.total_cmp(a));
        h.min(top - 0.1)
    } else {
        low
    };
    run().filter(|&k| z(k) >= floor).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::line::Line;
    use crate::fit::plan::PlanStory;

    fn story(index: usize, ceiling_z: f64) -> PlanStory {
        PlanStory::seen_ceiling(index, ceiling_z)
    }

    #[test]
    fn a_wall_reaching_the_upper_ceilings_is_in_the_story_below_where_it_stands_tall() {
        // Seen to the ceiling in stories 1 and 2, and 2.5 m of it in
        // story 0 through a window whose lintel hides its top.
        let wall = Wall::bare(
            Line {
                n: [0.0, 1.0],
                d: 5.0,
            },
            [0.0, 6.0],
            vec![[0.8, 3.3], [4.6, 7.2], [8.0, 10.5]],
        );
        let h = Horizontal {
            stories: vec![story(0, 4.2), story(1, 7.2), story(2, 10.5)],
            ..Horizontal::default()
        };
        let params = Params::default();
        let mask = structural_mask(&FitInput::default(), &[wall], &h, &params, &[]);
        assert_eq!(mask, vec![Some(vec![0, 1, 2])]);
    }
}
