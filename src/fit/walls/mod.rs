//! Walls of the default method: Hough proposals refined by least squares on
//! the points, taken apart at a step, run on past their ends, split where
//! unseen stretches are too long, cut into height runs at slabs, merged
//! when collinear, and kept only when they behave like building structure.

mod collinear;
mod face;
mod growth;
mod judge;
mod noise;
mod pieces;
mod refine;
#[cfg(test)]
mod scenes;
mod steps;
mod wall;

use rayon::prelude::*;

use super::cells::Grid;
use super::laps::Laps;
use super::line::Line;
use super::{FitInput, Params};
use collinear::join_collinear;
use judge::{judged, on_own_points, planar_parts};
use noise::measured_noise;
pub(super) use pieces::whole;
use pieces::{MIN_PIECE, pieces};
use refine::refine;
pub use wall::Wall;

/// A line where a wall may be, and the span along it to look in.
type Proposal = (Line, [f64; 2]);

/// Fewer points do not make a wall (a few stray returns along a line).
const MIN_INLIERS: usize = 50;

/// Wall candidates, and the parameters with `noise` raised to what the
/// scan measures.
pub fn candidates(input: &FitInput, params: &Params, laps: &Laps) -> Option<(Vec<Wall>, Params)> {
    let grid = Grid::build(&input.points, params.cell);
    laps.done("grid")?;
    let proposals: Vec<Proposal> = grid
        .hough(params)
        .into_iter()
        .map(|(line, u)| (line, [u[0] - 2.0 * params.cell, u[1] + 2.0 * params.cell]))
        .collect();
    laps.done("hough")?;
    for (line, u) in &proposals {
        tracing::trace!("proposal n {:?} d {:.3} u {:?}", line.n, line.d, u);
    }
    let params = &Params {
        noise: measured_noise(input, &grid, params, &proposals, laps),
        ..params.clone()
    };
    laps.done("noise")?;
    // Each proposal on its own core; the walls come back in proposal
    // order, then those of the stretches found past their ends.
    let (walls, onward): (Vec<Vec<Wall>>, Vec<Vec<Proposal>>) = proposals
        .par_iter()
        .filter(|_| !laps.halted())
        .map(|&p| proposal_pieces(input, &grid, params, p))
        .unzip();
    let onward: Vec<Vec<Wall>> = onward
        .into_par_iter()
        .flatten()
        .filter(|_| !laps.halted())
        .map(|p| proposal_pieces(input, &grid, params, p).0)
        .collect();
    let mut walls: Vec<Wall> = walls.into_iter().chain(onward).flatten().collect();
    laps.done("refined pieces")?;
    for w in &mut walls {
        w.face_observers(input);
    }
    let joined = join_collinear(input, params, walls);
    for (w, _) in &joined {
        tracing::trace!("piece {w}");
    }
    let walls = judged(input, &grid, params, joined, laps);
    laps.done("merged and filtered")?;
    // Planar parts first: what a stronger wall has that is not planar (a
    // crown, cars in front) is no reason for a weaker wall to go.
    let parts: Vec<(Wall, f64)> = walls
        .into_par_iter()
        .flat_map_iter(|(w, band)| {
            planar_parts(input, &grid, params, w, band)
                .into_iter()
                .map(move |p| (p, band))
        })
        .collect();
    let walls = on_own_points(input, params, parts)
        .into_iter()
        .map(|(w, _)| w)
        .collect();
    laps.done("free space")?;
    Some((walls, params.clone()))
}

/// The pieces of wall a proposal finds (refined, taken apart at a step,
/// run on past its ends), and the stretches past its ends that its line
/// does not fit, as proposals.
fn proposal_pieces(
    input: &FitInput,
    grid: &Grid,
    params: &Params,
    (line, u): Proposal,
) -> (Vec<Wall>, Vec<Proposal>) {
    let band = 3.0 * params.noise;
    let bands = [2.0 * params.cell, 2.0 * band, band];
    let Some((line, inliers, rms)) = refine(input, grid, params, line, u, &bands) else {
        tracing::trace!("no points near proposal n {:?} d {:.3}", line.n, line.d);
        return (Vec::new(), Vec::new());
    };
    tracing::trace!(
        "refined n {:?} d {:.3}: {} inliers",
        line.n,
        line.d,
        inliers.len()
    );
    let refined = match steps::sides(input, &line, &inliers, params.noise) {
        None => vec![(line, inliers, rms)],
        Some(sides) => {
            tracing::trace!("stepped n {:?} d {:.3}: sides {sides:?}", line.n, line.d);
            drop(inliers);
            sides
                .into_iter()
                .filter_map(|u| refine(input, grid, params, line, u, &bands))
                .collect()
        }
    };
    let mut walls = Vec::new();
    let mut onward = Vec::new();
    for (line, mut inliers, rms) in refined {
        onward.extend(growth::grow(input, grid, params, &line, &mut inliers, band));
        walls.extend(pieces(input, line, inliers, rms, params.max_gap, MIN_PIECE));
    }
    (walls, onward)
}
