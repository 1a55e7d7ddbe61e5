//! The face line of the points near a proposed line: least squares with
//! the band shrinking to the wall's own, onto the densest offset before
//! each fit, on the points seen from the face's own side; the face line
//! in the wall's own band.

use super::face::face_line;
use crate::fit::cells::Grid;
use crate::fit::line::Line;
use crate::fit::{FitInput, Params};

/// One refinement step turns a proposal by at most this much (the Hough
/// sweep's step is 0.5°).
const MAX_TURN: f64 = 0.0873; // 5 degrees

/// The face line of the points near `line`, the band shrinking from a few
/// cells to `band` (least squares before the last).
pub(super) fn refine(
    input: &FitInput,
    grid: &Grid,
    params: &Params,
    line: Line,
    u: [f64; 2],
    bands: &[f64],
) -> Option<(Line, Vec<u32>, f64)> {
    refine_every(input, grid, params, line, u, bands, 1)
}

/// [`refine`] on the points whose index is a multiple of `every`.
pub(super) fn refine_every(
    input: &FitInput,
    grid: &Grid,
    params: &Params,
    line: Line,
    u: [f64; 2],
    bands: &[f64],
    every: u32,
) -> Option<(Line, Vec<u32>, f64)> {
    let pts = &input.points;
    let (mut line, mut u) = (line, u);
    let mut inliers = Vec::new();
    let mut rms = 0.0;
    let xy = |i: u32| [pts[i as usize][0], pts[i as usize][1]];
    let band = bands.last().copied().unwrap_or(3.0 * params.noise);
    // The band never widens from one step to the next: where the scan's
    // noise is as wide as a few cells, twice its band takes in a recess or
    // a reveal behind the face (the real room's 12 cm one), and least
    // squares turns the line to run through both.
    let mut widest = f64::INFINITY;
    for (k, &b) in bands.iter().enumerate() {
        let b = b.max(band).min(widest);
        widest = b;
        inliers = grid.near_line_every(pts, &line, u, b, params.cell, every);
        // Onto the densest offset first: least squares alone settles
        // between two planes that share the band (a wall and blinds or a
        // pane a few centimetres in front of it).
        line.d += densest_offset(inliers.iter().map(|&i| line.dist(xy(i))), b, params.noise);
        inliers.retain(|&i| line.dist(xy(i)).abs() <= b);
        one_side(input, &line, &mut inliers);
        // Least squares while the band is wider than the wall's own: the
        // stretches' medians of a band holding both faces of a partition
        // (10 cm apart, each seen over its own stretches) lie on one face
        // here and the other there, and their slopes tilt the line.
        let near = inliers.iter().map(|&i| xy(i));
        let (l, r) = if k + 1 == bands.len() {
            face_line(near, &line, params.noise)?
        } else {
            Line::fit(near, &line)?
        };
        // A short face with a jamb or an end cap in its band: the points
        // form an L, and their principal direction can swing towards the
        // perpendicular. Such a turn is not taken; the band narrows first.
        if l.n[0] * line.n[0] + l.n[1] * line.n[1] >= MAX_TURN.cos() {
            // The same stretch of wall on the turned line: positions
            // along a line are measured from the origin, and far from it
            // (a site 100 m or 100 km off) a turn of a tenth of a degree
            // moves them by metres.
            let (a, b) = (l.u(line.at(u[0])), l.u(line.at(u[1])));
            u = [a.min(b), a.max(b)];
            line = l;
        }
        rms = r;
    }
    inliers.retain(|&i| line.dist(xy(i)).abs() <= band);
    one_side(input, &line, &mut inliers);
    Some((line, inliers, rms))
}

/// The points of `inliers` seen from the side of `line` that most were
/// seen from: a face is seen from its own side only, and the points seen
/// from the other are the other face of a wall thinner than the band
/// (a partition's two faces 12 cm apart, one setup each side).
fn one_side(input: &FitInput, line: &Line, inliers: &mut Vec<u32>) {
    let front: Vec<bool> = input
        .setups
        .iter()
        .map(|s| line.dist([s[0], s[1]]) > 0.0)
        .collect();
    let seen_from_front = |i: u32| front[input.setup_of[i as usize] as usize];
    let n_front = inliers.iter().filter(|&&i| seen_from_front(i)).count();
    let keep = 2 * n_front >= inliers.len();
    if n_front != 0 && n_front != inliers.len() {
        inliers.retain(|&i| seen_from_front(i) == keep);
    }
}

/// The offset within `±band` where the most distances gather: bins of one
/// sigma, smoothed over three, the middle winning ties.
fn densest_offset(dists: impl Iterator<Item = f64>, band: f64, sigma: f64) -> f64 {
    let bin = sigma.max(0.002);
    let n = (2.0 * band / bin).ceil() as usize + 1;
    let mut hist = vec![0u32; n + 2];
    for d in dists {
        if d.abs() <= band {
            hist[((d + band) / bin) as usize + 1] += 1;
        }
    }
    let middle = n / 2 + 1;
    let best = (1..=n)
        .max_by_key(|&k| {
            (
                hist[k - 1] + 2 * hist[k] + hist[k + 1],
                std::cmp::Reverse(k.abs_diff(middle)),
            )
        })
        .unwrap_or(middle);
    (best as f64 - 0.5) * bin - band
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::walls::scenes::{OFFSETS, gridded};

    #[test]
    fn a_partitions_two_faces_seen_from_their_own_sides_do_not_turn_its_line() {
        // Faces 12 cm apart: y = +0.06 seen from a setup on that side
        // over x in [0, 1.5] (through one window), y = -0.06 from the
        // other side over [1, 3]. The proposal runs between them, 1.7°
        // off: a fit of both faces' points turns the line towards the
        // other face.
        let mut input = FitInput {
            setups: vec![[0.5, 8.0, 1.5], [2.0, -8.0, 1.5]],
            ..FitInput::default()
        };
        for k in 0..1500 {
            let (x, z) = ((k / 10) as f64 * 0.01, (k % 10) as f64 * 0.3);
            let y = 0.06 + OFFSETS[k % OFFSETS.len()] * 0.003;
            input.points.push([x, y, z]);
            input.setup_of.push(0);
        }
        for k in 0..1000 {
            let (x, z) = (1.0 + (k / 10) as f64 * 0.02, (k % 10) as f64 * 0.3);
            let y = -0.06 + OFFSETS[k % OFFSETS.len()] * 0.003;
            input.points.push([x, y, z]);
            input.setup_of.push(1);
        }
        let (input, params, grid) = gridded(input, 0.02);
        let slope: f64 = -0.03;
        let n = [-slope.sin(), slope.cos()];
        let proposal = Line { n, d: 0.0 };
        let band = 3.0 * params.noise;
        let (a, b) = (proposal.u([-0.2, 0.0]), proposal.u([3.2, 0.0]));
        let (line, inliers, _) = refine(
            &input,
            &grid,
            &params,
            proposal,
            [a.min(b), a.max(b)],
            &[2.0 * params.cell, 2.0 * band, band],
        )
        .expect("a line");
        let turn = line.n[0].atan2(line.n[1]).to_degrees();
        assert!(turn.abs() < 0.3, "turned {turn:.2}°");
        assert!((line.d - 0.06).abs() < 0.005, "d {}", line.d);
        assert!(inliers.iter().all(|&i| input.setup_of[i as usize] == 0));
    }
}
