//! Where a wall has no points, the beams tell why: they crossed its line
//! up to the ceiling (an open gap: two walls, not one), crossed it only
//! lower down (an opening of the wall: a door or window), or never reached
//! it (unseen: the wall is assumed to run through, and the plan says so).

use rayon::prelude::*;

use super::openings::{Beams, Crossing};
use super::stories::Horizontal;
use super::walls::Wall;
use super::{FitInput, Params};

/// Columns along a wall, metres.
pub const COLUMN: f64 = 0.1;
/// Shorter open gaps are noise at a wall's edge, not a gap between walls.
const MIN_OPEN_GAP: f64 = 0.3;
/// Shorter unseen stretches are not reported.
const MIN_UNSEEN: f64 = 0.2;

/// What each column of a wall holds.
struct Columns {
    points: Vec<bool>,
    crossed: Vec<bool>,
    /// Crossed within `ceiling_contact` under a ceiling the wall reaches.
    crossed_high: Vec<bool>,
}

fn column(w: &Wall, u: f64, count: usize) -> usize {
    (((u - w.u[0]) / COLUMN).max(0.0) as usize).min(count - 1)
}

fn columns<'a>(
    input: &FitInput,
    w: &Wall,
    crossings: impl Iterator<Item = &'a Crossing>,
    ceilings: &[f64],
    contact: f64,
) -> Columns {
    let count = ((w.length() / COLUMN).ceil() as usize).max(1);
    let mut c = Columns {
        points: vec![false; count],
        crossed: vec![false; count],
        crossed_high: vec![false; count],
    };
    for &i in &w.inliers {
        let p = input.points[i as usize];
        c.points[column(w, w.line.u([p[0], p[1]]), count)] = true;
    }
    for x in crossings {
        let k = column(w, x.u, count);
        c.crossed[k] = true;
        c.crossed_high[k] |= ceilings
            .iter()
            .any(|z| x.z >= z - contact && x.z <= z + 0.05);
    }
    c
}

/// Runs of consecutive columns where `pred` holds: `(first, last)`.
fn runs(count: usize, pred: impl Fn(usize) -> bool) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = None;
    for k in 0..=count {
        match (k < count && pred(k), start) {
            (true, None) => start = Some(k),
            (false, Some(s)) => {
                out.push((s, k - 1));
                start = None;
            }
            _ => {}
        }
    }
    out
}

/// Cuts walls where beams crossed their line up to a ceiling along most
/// of a stretch with no points; pieces too small to be walls are dropped.
/// The crossings are renumbered to the pieces.
pub fn split_open(
    input: &FitInput,
    params: &Params,
    walls: Vec<Wall>,
    beams: Beams,
    h: &Horizontal,
) -> (Vec<Wall>, Beams) {
    let by_wall = beams.by_wall(walls.len());
    let split: Vec<Vec<Wall>> = walls
        .into_par_iter()
        .zip(by_wall)
        .map(|(w, crossings)| split_wall(input, params, w, crossings, h))
        .collect();
    // For each input wall: the index of its first piece, and the pieces' u ranges.
    let mut first = 0;
    let pieces_of: Vec<(usize, Vec<[f64; 2]>)> = split
        .iter()
        .map(|pieces| {
            first += pieces.len();
            (first - pieces.len(), pieces.iter().map(|p| p.u).collect())
        })
        .collect();
    let crossings = beams
        .crossings
        .into_iter()
        .filter_map(|c| {
            let (first, ranges) = &pieces_of[c.wall as usize];
            let j = ranges.iter().position(|r| c.u >= r[0] && c.u <= r[1])?;
            Some(Crossing {
                wall: (first + j) as u32,
                ..c
            })
        })
        .collect();
    (
        split.into_iter().flatten().collect(),
        Beams { crossings, ..beams },
    )
}

/// One wall cut where beams crossed it high along most of a stretch with
/// no points, without the pieces too small to be walls.
fn split_wall(
    input: &FitInput,
    params: &Params,
    w: Wall,
    crossings: Vec<&Crossing>,
    h: &Horizontal,
) -> Vec<Wall> {
    let ceilings: Vec<f64> = w.stories.iter().map(|&s| h.stories[s].ceiling_z).collect();
    let cols = columns(
        input,
        &w,
        crossings.into_iter(),
        &ceilings,
        params.ceiling_contact,
    );
    let cuts: Vec<(usize, usize)> = runs(cols.points.len(), |i| !cols.points[i])
        .into_iter()
        .filter(|&(a, b)| {
            // Crossed high along most of it: a few stray beams (mirror
            // ghosts through glass) do not open a wall.
            let high = (a..=b).filter(|&i| cols.crossed_high[i]).count();
            (b + 1 - a) as f64 * COLUMN >= MIN_OPEN_GAP && 2 * high >= b + 1 - a
        })
        .collect();
    if cuts.is_empty() {
        return vec![w];
    }
    let bounds: Vec<f64> = cuts
        .iter()
        .map(|&(a, b)| w.u[0] + (a + b + 1) as f64 * COLUMN / 2.0)
        .collect();
    let mut parts: Vec<Vec<u32>> = vec![Vec::new(); bounds.len() + 1];
    for &i in &w.inliers {
        let p = input.points[i as usize];
        let u = w.line.u([p[0], p[1]]);
        parts[bounds.iter().filter(|b| u > **b).count()].push(i);
    }
    parts
        .into_iter()
        .filter_map(|inliers| super::walls::whole(input, w.line, inliers, w.rms))
        .filter(|piece| {
            piece.length() >= params.min_wall_length
                && piece
                    .runs
                    .iter()
                    .any(|r| r[1] - r[0] >= params.min_wall_height)
        })
        .map(|piece| Wall {
            stories: w.stories.clone(),
            ..piece
        })
        .collect()
}

/// Each wall's stretches with neither points nor beams through them,
/// from its start.
/// `crossings`: each wall's ([`Beams::by_wall`]).
pub fn mark_unseen(input: &FitInput, walls: &mut [Wall], crossings: &[Vec<&Crossing>]) {
    walls
        .par_iter_mut()
        .zip(crossings)
        .for_each(|(w, crossings)| {
            let cols = columns(input, w, crossings.iter().copied(), &[], 0.0);
            let count = cols.points.len();
            let length = w.length();
            w.unseen = runs(count, |i| !cols.points[i] && !cols.crossed[i])
                .into_iter()
                .filter(|&(a, b)| (b + 1 - a) as f64 * COLUMN >= MIN_UNSEEN)
                .map(|(a, b)| [a as f64 * COLUMN, ((b + 1) as f64 * COLUMN).min(length)])
                .collect();
        });
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn runs_are_the_maximal_stretches_where_the_test_holds() {
        let v = [true, true, false, true, false, false, true];
        assert_eq!(runs(v.len(), |i| v[i]), vec![(0, 1), (3, 3), (6, 6)]);
        assert_eq!(runs(v.len(), |i| !v[i]), vec![(2, 2), (4, 5)]);
    }
}
