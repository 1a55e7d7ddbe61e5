//! Which candidates behave like building structure: long and tall
//! enough, a plane's points gathered at the plane, a direction the points
//! fix, most of its points its own, and free space in front of it.

use fixedbitset::FixedBitSet;
use rayon::prelude::*;

use super::noise::robust_sigma;
use super::pieces::{MIN_PIECE, whole};
use super::refine::refine;
use super::{MIN_INLIERS, Wall};
use crate::fit::cells::Grid;
use crate::fit::laps::Laps;
use crate::fit::{FitInput, Params};

/// Beyond the inlier band, up to this far in front of a wall, a plane has
/// free space; a tree crown or a bush has more foliage.
const FLANK: f64 = 0.3;

/// A wall's own sigma may exceed the scan's by this factor: a wall that
/// bows or leans strays from one plane by a centimetre or two (noise
/// across a wall does not grow at grazing incidence: it runs along the
/// beam). Foliage strays by far more.
const MAX_WIDENING: f64 = 2.0;

/// The inlier band of a wall: three of its own sigma, between the scan's
/// noise and [`MAX_WIDENING`] times it.
fn band_of(input: &FitInput, params: &Params, w: &Wall) -> f64 {
    let sigma = robust_sigma(input, &w.line, &w.inliers);
    3.0 * sigma.clamp(params.noise, MAX_WIDENING * params.noise)
}

/// The wall refitted in its own band when that is wider than the scan's,
/// and that band.
fn widen_band(input: &FitInput, grid: &Grid, params: &Params, w: Wall) -> (Wall, f64) {
    let mut w = w;
    let mut band = band_of(input, params, &w);
    // Twice: the first sigma is of points clipped to the narrower band.
    for _ in 0..2 {
        if band <= 3.0 * params.noise * 1.05 {
            break;
        }
        let Some((line, inliers, rms)) = refine(input, grid, params, w.line, w.u, &[band]) else {
            break;
        };
        let Some(piece) = whole(input, line, inliers, rms) else {
            break;
        };
        w = piece;
        band = band_of(input, params, &w);
    }
    (w, band)
}

/// Long and tall enough, with enough points to fit a plane to, gathered
/// at the plane as a wall's are.
fn is_wall_like(input: &FitInput, params: &Params, w: &Wall, band: f64) -> bool {
    w.length() >= params.min_wall_length
        && w.runs.iter().any(|r| r[1] - r[0] >= params.min_wall_height)
        && w.inliers.len() >= MIN_INLIERS
        && direction_measured(input, w)
        && concentrated(input, w, band)
        && !through_a_scanner(input, w)
}

/// No wall's line runs closer than this past a scanner's centre, metres:
/// the scanner's head is that wide. (A wall may stand nearer than a
/// partition that no beam saw may be put, `rooms::free_space`: a wall
/// fitted 0.3 m from a scanner was seen there.)
const SCANNER: f64 = 0.2;

/// Whether the wall's line runs through a scanner that stood within its
/// extent and its heights. A plane through the scanner is seen edge on:
/// what lies on it are the scanner's own columns, one azimuth from floor
/// to ceiling, not a wall.
fn through_a_scanner(input: &FitInput, w: &Wall) -> bool {
    input.setups.iter().any(|s| {
        let (u, d) = (w.line.u([s[0], s[1]]), w.line.dist([s[0], s[1]]));
        d.abs() < SCANNER
            && (w.u[0]..=w.u[1]).contains(&u)
            && (w.z_min()..=w.z_max()).contains(&s[2])
    })
}

/// Inliers closer than this along a wall belong to one station: a scanner
/// column, spread along the wall by range noise at grazing incidence, or
/// a stretch seen whole.
const STATION_GAP: f64 = 0.05;

/// Whether the points fix the wall's direction: a line can be put through
/// any two narrow clusters (a column of a wall's end and one of the wall
/// round the corner), so it takes three stations along it, or one at
/// least [`MIN_PIECE`] long whose own spread sets the direction. Stations
/// are runs of [`STATION_GAP`] bins along the wall that hold inliers.
fn direction_measured(input: &FitInput, w: &Wall) -> bool {
    let bins = ((w.u[1] - w.u[0]) / STATION_GAP).max(0.0) as usize + 1;
    let mut held = vec![false; bins];
    for &i in &w.inliers {
        let u = w
            .line
            .u([input.points[i as usize][0], input.points[i as usize][1]]);
        held[(((u - w.u[0]) / STATION_GAP).max(0.0) as usize).min(bins - 1)] = true;
    }
    let long = (MIN_PIECE / STATION_GAP).ceil() as usize + 1;
    let (mut stations, mut run) = (0, 0);
    for &h in held.iter().chain([&false]) {
        if h {
            run += 1;
            if run >= long {
                return true;
            }
        } else if run > 0 {
            stations += 1;
            run = 0;
        }
    }
    stations >= 3
}

/// A plane's points gather at its middle: over half lie in the inner
/// third of the band (68 % for Gaussian noise), and their RMS is at most
/// 1.25 of its sigma; points spread evenly over it, as foliage tangent to
/// a line is, put a third there with an RMS of √3 sigma. A wall that
/// leans or bows spreads its points over the band too (a lean over two
/// stories spans its width): they gather about the lean and bow that fit
/// them, where those are a wall's and take most of the spread.
fn concentrated(input: &FitInput, w: &Wall, band: f64) -> bool {
    let xy = |i: u32| [input.points[i as usize][0], input.points[i as usize][1]];
    if concentrated_offsets(w.inliers.iter().map(|&i| w.line.dist(xy(i))), band) {
        return true;
    }
    // Most walls stop above: only those that fail are fitted a lean.
    let samples: Vec<[f64; 3]> = w
        .inliers
        .iter()
        .map(|&i| {
            let p = input.points[i as usize];
            [w.line.dist([p[0], p[1]]), w.line.u([p[0], p[1]]), p[2]]
        })
        .filter(|s| s[0].abs() <= band)
        .collect();
    let Some(trend) = lean_and_bow(&samples, w.u) else {
        return false;
    };
    let residual = |s: &[f64; 3]| s[0] - trend(s[1], s[2]);
    let raw: f64 = samples.iter().map(|s| s[0] * s[0]).sum();
    let left: f64 = samples.iter().map(|s| residual(s).powi(2)).sum();
    // Half the variance at least: else the lean and bow are the noise's.
    2.0 * left <= raw && concentrated_offsets(samples.iter().map(residual), band)
}

/// Walls stand out of plumb by a degree at the most (tolerances ask for
/// a fifth of that; old masonry reaches it).
const MAX_LEAN: f64 = 0.0175;
/// And bow from a straight line by 5 mm over a metre and 1.5 mm more a
/// metre on (flatness tolerances of unfinished walls: 10 mm over 4 m,
/// 20 mm over 10 m).
const MAX_BOW: [f64; 2] = [0.0035, 0.0015];

/// The offset from the wall's line that a lean (with height) and a bow
/// (along `u`, over the span `[u0, u1]`) put at `(u, z)`, fitted to
/// `samples` (`[offset, u, z]`) by least squares, about the points' mean
/// offset (a line off its points is no lean); None where the fit is no
/// wall's (a slope, a curved surface) or the points do not fix it.
fn lean_and_bow(samples: &[[f64; 3]], [u0, u1]: [f64; 2]) -> Option<impl Fn(f64, f64) -> f64> {
    let (mid, half) = (0.5 * (u0 + u1), 0.5 * (u1 - u0));
    if half <= 0.0 {
        return None;
    }
    // Centred and scaled, for a well-conditioned fit: t in [-1, 1].
    let z0 = samples.iter().map(|s| s[2]).sum::<f64>() / samples.len().max(1) as f64;
    let terms = move |u: f64, z: f64| {
        let t = (u - mid) / half;
        nalgebra::Vector4::new(1.0, z - z0, t, t * t)
    };
    let (mut normal, mut rhs) = (nalgebra::Matrix4::zeros(), nalgebra::Vector4::zeros());
    for s in samples {
        let x = terms(s[1], s[2]);
        normal += x * x.transpose();
        rhs += x * s[0];
    }
    let c = normal.cholesky()?.solve(&rhs);
    let bow = MAX_BOW[0] + MAX_BOW[1] * 2.0 * half;
    (c[1].abs() <= MAX_LEAN && c[2].abs() <= bow && c[3].abs() <= bow)
        .then_some(move |u: f64, z: f64| terms(u, z).dot(&c) - c[0])
}

/// [`concentrated`], of points at `offsets` from a line.
pub(super) fn concentrated_offsets(offsets: impl Iterator<Item = f64>, band: f64) -> bool {
    let inner = band / 3.0;
    // Over the band only: panes set back in the reveals, blinds and the
    // jambs beside a face are inliers of a wider refit but not the face.
    let (mut n, mut squares, mut near) = (0usize, 0.0, 0usize);
    for d in offsets.filter(|d| d.abs() <= band) {
        n += 1;
        squares += d * d;
        near += usize::from(d.abs() <= inner);
    }
    if n == 0 {
        return false;
    }
    let rms = (squares / n as f64).sqrt();
    rms <= 1.25 * inner && 2 * near >= n
}

/// The walls among joined pieces (each with the pieces it joined), with
/// their bands. A join that is no wall may have joined a wall to what is
/// none (foliage on its line out past the facade): its pieces are judged
/// alone.
pub(super) fn judged(
    input: &FitInput,
    grid: &Grid,
    params: &Params,
    joined: Vec<(Wall, Vec<Wall>)>,
    laps: &Laps,
) -> Vec<(Wall, f64)> {
    let judge = |w: Wall| {
        let (w, band) = widen_band(input, grid, params, w);
        let keep = is_wall_like(input, params, &w, band);
        if !keep && w.inliers.len() >= MIN_INLIERS {
            tracing::debug!("not a wall: {w}");
        }
        keep.then_some((w, band))
    };
    joined
        .into_par_iter()
        .filter(|_| !laps.halted())
        .flat_map_iter(|(w, parts)| match judge(w) {
            Some(kept) => vec![kept],
            None => parts.into_iter().filter_map(judge).collect(),
        })
        .collect()
}

/// The walls that stand on points no stronger wall has taken, strongest
/// first: most of a wall's points are its own, and they alone are wall
/// enough. A chord through a pane set back in its reveal and the facade
/// beside it has the facade's points, and the pane alone is no wall.
pub(super) fn on_own_points(
    input: &FitInput,
    params: &Params,
    walls: Vec<(Wall, f64)>,
) -> Vec<(Wall, f64)> {
    let mut order: Vec<usize> = (0..walls.len()).collect();
    order.sort_by_key(|&k| std::cmp::Reverse(walls[k].0.inliers.len()));
    let mut taken = FixedBitSet::with_capacity(input.points.len());
    let mut stands = vec![false; walls.len()];
    for k in order {
        let (w, band) = &walls[k];
        let own: Vec<u32> = w
            .inliers
            .iter()
            .copied()
            .filter(|&i| !taken.contains(i as usize))
            .collect();
        stands[k] = own.len() == w.inliers.len()
            || (2 * own.len() > w.inliers.len()
                && whole(input, w.line, own, w.rms)
                    .is_some_and(|p| is_wall_like(input, params, &p, *band)));
        if stands[k] {
            taken.extend(w.inliers.iter().map(|&i| i as usize));
        } else {
            tracing::debug!("on a stronger wall's points: {w}");
        }
    }
    walls
        .into_iter()
        .zip(stands)
        .filter_map(|(w, s)| s.then_some(w))
        .collect()
}

/// Stretches of the planarity test, metres along the wall.
const PLANAR_BIN: f64 = 0.5;

/// The parts of a candidate that have (nearly) nothing just in front of
/// them: of the points within `FLANK` on the observed side, most lie in
/// the inlier band. Foliage tangent to a plane has as much in front as on
/// it. A partition's line carried on out through the facade meets the
/// crowns in front: the whole is not planar, its part inside is.
pub(super) fn planar_parts(
    input: &FitInput,
    grid: &Grid,
    params: &Params,
    w: Wall,
    band: f64,
) -> Vec<Wall> {
    let pts = &input.points;
    let u_of = |i: u32| w.line.u([pts[i as usize][0], pts[i as usize][1]]);
    let bins = ((w.u[1] - w.u[0]) / PLANAR_BIN).ceil().max(1.0) as usize;
    let bin = |u: f64| (((u - w.u[0]) / PLANAR_BIN) as usize).min(bins - 1);
    let mut on = vec![0usize; bins];
    for &i in &w.inliers {
        on[bin(u_of(i))] += 1;
    }
    let mut in_front = vec![0usize; bins];
    for i in grid.near_line(pts, &w.line, w.u, FLANK, params.cell) {
        let d = w.line.dist([pts[i as usize][0], pts[i as usize][1]]);
        if d > band && d <= FLANK {
            in_front[bin(u_of(i))] += 1;
        }
    }
    if in_front.iter().sum::<usize>() <= w.inliers.len() {
        return vec![w];
    }
    tracing::debug!("not planar: {w}");
    // Runs of bins with more on the plane than in front of it.
    let planar: Vec<bool> = on.iter().zip(&in_front).map(|(o, f)| o > f).collect();
    // A part is fitted again on its own stretch: the whole's line was
    // pulled by what is not planar (two blinds joined across the facade's
    // pier between them lean on it).
    let own_fit = |part: &Wall| {
        let (line, inliers, rms) = refine(input, grid, params, part.line, part.u, &[band])?;
        whole(input, line, inliers, rms).filter(|p| is_wall_like(input, params, p, band))
    };
    let mut parts = Vec::new();
    let mut k = 0;
    while k < bins {
        if !planar[k] {
            k += 1;
            continue;
        }
        let start = k;
        while k < bins && planar[k] {
            k += 1;
        }
        let (lo, hi) = (start, k);
        let members: Vec<u32> = w
            .inliers
            .iter()
            .copied()
            .filter(|&i| (lo..hi).contains(&bin(u_of(i))))
            .collect();
        if let Some(part) = whole(input, w.line, members, w.rms)
            && is_wall_like(input, params, &part, band)
        {
            let mut part = own_fit(&part).unwrap_or(part);
            part.face_observers(input);
            tracing::debug!("its planar part: {part}");
            parts.push(part);
        }
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::line::Line;
    use crate::fit::walls::collinear::join_collinear;
    use crate::fit::walls::scenes::OFFSETS;

    /// A face along y = 0 with Gaussian-like noise of `sigma`, and `panes`
    /// points 12 cm behind it, all inliers.
    fn face_with_panes(sigma: f64, panes: usize) -> (FitInput, Wall) {
        let mut input = FitInput::default();
        input.setups.push([0.0, -10.0, 1.5]);
        for k in 0..2000 {
            let y = -OFFSETS[k % OFFSETS.len()] * sigma;
            input.points.push([k as f64 * 0.005, y, 1.0]);
        }
        for k in 0..panes {
            input.points.push([k as f64 * 0.01, 0.12, 1.0]);
        }
        input.setup_of = vec![0; input.points.len()];
        // The RMS a refit reports: over every inlier.
        let rms = (input.points.iter().map(|p| p[1] * p[1]).sum::<f64>()
            / input.points.len() as f64)
            .sqrt();
        let wall = Wall {
            line: Line {
                n: [0.0, -1.0],
                d: 0.0,
            },
            u: [-10.0, 0.0],
            runs: vec![[0.0, 3.0]],
            inliers: (0..input.points.len() as u32).collect(),
            rms,
            stories: Vec::new(),
            openings: Vec::new(),
            unseen: Vec::new(),
        };
        (input, wall)
    }

    /// A face along y = 0 over x in [0, 5], and foliage on its line out
    /// past x = 7.5 (a crown that a partition's line runs into, past the
    /// facade): many more points, spread evenly across the band. Both as
    /// pieces, and the points in cell order.
    fn face_and_foliage_in_line() -> (FitInput, Vec<Wall>) {
        let mut input = FitInput::default();
        input.setups.push([2.5, -10.0, 1.5]);
        for i in 0..500 {
            for k in 0..10 {
                let y = OFFSETS[(i + k) % OFFSETS.len()] * 0.005;
                input
                    .points
                    .push([i as f64 * 0.01, y, 0.5 + k as f64 * 0.25]);
            }
        }
        for i in 0..500 {
            for k in 0..80 {
                let spread = ((i * 7 + k * 13) % 97) as f64 / 96.0;
                input.points.push([
                    7.5 + i as f64 * 0.005,
                    -0.06 + 0.12 * spread,
                    k as f64 * 0.0625,
                ]);
            }
        }
        input.setup_of = vec![0; input.points.len()];
        let input = crate::fit::cells::into_cell_order(input, Params::default().cell);
        let line = Line {
            n: [0.0, -1.0],
            d: 0.0,
        };
        let piece = |of: fn(f64) -> bool| {
            let inliers = (0..input.points.len() as u32)
                .filter(|&i| of(input.points[i as usize][0]))
                .collect();
            whole(&input, line, inliers, 0.01).unwrap()
        };
        let walls = vec![piece(|x| x < 6.0), piece(|x| x > 6.0)];
        (input, walls)
    }

    #[test]
    fn a_face_joined_to_foliage_on_its_line_is_judged_on_its_own() {
        let (input, walls) = face_and_foliage_in_line();
        let params = Params::default();
        let joined = join_collinear(&input, &params, walls);
        assert_eq!(joined.len(), 1, "one line, one join");
        assert_eq!(joined[0].1.len(), 2);
        let grid = Grid::build(&input.points, params.cell);
        let halt = std::sync::atomic::AtomicBool::new(true);
        let halted = judged(&input, &grid, &params, joined.clone(), &Laps::new(&halt));
        assert!(halted.is_empty(), "a halted fit judges nothing more");
        halt.store(false, std::sync::atomic::Ordering::Relaxed);
        let kept = judged(&input, &grid, &params, joined, &Laps::new(&halt));
        // The face, and not the foliage.
        assert_eq!(kept.len(), 1, "{kept:?}");
        let (a, b) = (
            kept[0].0.line.at(kept[0].0.u[0]),
            kept[0].0.line.at(kept[0].0.u[1]),
        );
        assert!(
            a[0].min(b[0]) < 0.1 && a[0].max(b[0]) > 4.9 && a[0].max(b[0]) < 5.1,
            "{a:?} {b:?}"
        );
    }

    /// Vertical columns of points (each 25 returns from the floor up) at
    /// these plan positions, and the wall through all of them.
    fn columns(at: &[[f64; 2]]) -> (FitInput, Wall) {
        let mut input = FitInput::default();
        input.setups.push([-4.0, 6.0, 1.4]);
        for p in at {
            for k in 0..25 {
                input.points.push([p[0], p[1], 0.1 + k as f64 * 0.1]);
            }
        }
        input.setup_of = vec![0; input.points.len()];
        let inliers = (0..input.points.len() as u32).collect();
        let xy = at.iter().copied();
        let (line, rms) = Line::fit(
            xy,
            &Line {
                n: [0.0, 1.0],
                d: 5.0,
            },
        )
        .unwrap();
        let wall = whole(&input, line, inliers, rms).unwrap();
        (input, wall)
    }

    #[test]
    fn two_columns_round_a_corner_do_not_fix_a_direction() {
        // A column of a corridor wall and one of the end wall round the
        // corner, seen down the corridor: any two clusters fit a line.
        let (input, wall) = columns(&[[28.0, 5.0], [29.7, 5.07]]);
        assert!(wall.length() > 1.6 && wall.inliers.len() >= MIN_INLIERS);
        assert!(!direction_measured(&input, &wall));
        assert!(!is_wall_like(&input, &Params::default(), &wall, 0.01));
    }

    #[test]
    fn the_scanners_own_columns_through_it_are_no_wall() {
        // A plane of points through the scanner's centre, floor to
        // ceiling: where its sweep overlapped itself. The same plane half
        // a metre away from the scanner is a wall beside it.
        let at: Vec<[f64; 2]> = (0..40).map(|k| [1.0 + k as f64 * 0.1, 5.0]).collect();
        let (mut input, wall) = columns(&at);
        assert!(!through_a_scanner(&input, &wall));
        input.setups[0] = [2.5, 5.02, 1.4];
        assert!(through_a_scanner(&input, &wall));
        input.setups[0] = [2.5, 5.5, 1.4];
        assert!(!through_a_scanner(&input, &wall));
        // Above the wall's heights: a scanner on the floor above.
        input.setups[0] = [2.5, 5.02, 4.0];
        assert!(!through_a_scanner(&input, &wall));
    }

    #[test]
    fn three_columns_on_a_line_do() {
        let (input, wall) = columns(&[[28.0, 5.0], [28.6, 5.0], [29.7, 5.0]]);
        assert!(direction_measured(&input, &wall));
    }

    #[test]
    fn one_stretch_seen_whole_does() {
        let stretch: Vec<[f64; 2]> = (0..10).map(|k| [28.0 + k as f64 * 0.03, 5.0]).collect();
        let (input, wall) = columns(&stretch);
        assert!(direction_measured(&input, &wall));
    }

    #[test]
    fn a_chord_through_a_pane_and_the_facade_beside_it_is_no_wall() {
        // A facade along y = 0 over x in [0, 10], and a pane 11 cm behind
        // it in a window at x in [8.6, 9.4], with fewer returns. A line at
        // 6 degrees through the pane's left end and the facade right of
        // the window has both in its band, and a few returns from the
        // sill's reveal between them.
        let mut input = FitInput::default();
        input.setups.push([5.0, -10.0, 1.5]);
        let (mut facade, mut chord) = (Vec::new(), Vec::new());
        let tan = 6f64.to_radians().tan();
        let chord_y = |x: f64| -0.11 + (x - 8.7) * tan;
        let mut column = |x: f64, y: f64, input: &mut FitInput| {
            for (k, o) in OFFSETS.iter().enumerate() {
                let i = input.points.len() as u32;
                input.points.push([x, y + o * 0.002, 0.2 + k as f64 * 0.25]);
                if y == 0.0 {
                    facade.push(i);
                }
                if (y - chord_y(x)).abs() <= 0.01 {
                    chord.push(i);
                }
            }
        };
        for k in 0..1000 {
            let x = k as f64 * 0.01;
            if !(8.6..9.4).contains(&x) {
                column(x, 0.0, &mut input);
            } else if k % 2 == 0 {
                column(x, -0.11, &mut input);
            }
        }
        for x in [9.0, 9.25, 9.5] {
            column(x, chord_y(x), &mut input);
        }
        input.setup_of = vec![0; input.points.len()];
        let line = |n: [f64; 2], at: [f64; 2]| Line {
            n,
            d: n[0] * at[0] + n[1] * at[1],
        };
        let facade = whole(&input, line([0.0, -1.0], [0.0, 0.0]), facade, 0.002).unwrap();
        let n = [tan, -1.0];
        let norm = (n[0] * n[0] + n[1] * n[1]).sqrt();
        let chord = whole(
            &input,
            line([n[0] / norm, n[1] / norm], [8.7, -0.11]),
            chord,
            0.003,
        )
        .unwrap();
        let params = Params::default();
        let alone = on_own_points(&input, &params, vec![(chord.clone(), 0.02)]);
        assert_eq!(alone.len(), 1, "alone it stands");
        let kept = on_own_points(&input, &params, vec![(chord, 0.02), (facade, 0.01)]);
        assert_eq!(kept.len(), 1);
        assert!(kept[0].0.inliers.len() > 9000, "the facade");
    }

    #[test]
    fn a_face_with_panes_set_back_in_its_reveals_is_concentrated() {
        let (input, wall) = face_with_panes(0.01, 100);
        assert!(concentrated(&input, &wall, 0.06));
    }

    #[test]
    fn points_spread_evenly_over_the_band_are_not() {
        let mut input = FitInput::default();
        input.setups.push([0.0, -10.0, 1.5]);
        for k in 0..2000 {
            input
                .points
                .push([k as f64 * 0.005, -0.06 + 0.12 * (k % 97) as f64 / 96.0, 1.0]);
        }
        input.setup_of = vec![0; input.points.len()];
        let (_, mut wall) = face_with_panes(0.01, 0);
        wall.inliers = (0..2000).collect();
        assert!(!concentrated(&input, &wall, 0.06));
    }

    /// A face 6 m long along y = 0, seen over two stories (0 to 6.4 m),
    /// that stands `tilt` out of plumb, with 3 mm of noise.
    fn tilted_face(tilt: f64) -> (FitInput, Wall) {
        let mut input = FitInput::default();
        input.setups.push([3.0, -10.0, 1.5]);
        for k in 0..4000 {
            let z = (k * 37 % 640) as f64 / 100.0;
            let y = (z - 3.2) * tilt - OFFSETS[k % OFFSETS.len()] * 0.003;
            input.points.push([k as f64 * 0.0015, y, z]);
        }
        input.setup_of = vec![0; input.points.len()];
        let (_, mut wall) = face_with_panes(0.01, 0);
        wall.u = [0.0, 6.0];
        wall.runs = vec![[0.0, 6.4]];
        wall.inliers = (0..4000).collect();
        (input, wall)
    }

    #[test]
    fn a_wall_that_leans_gathers_its_points_about_its_lean() {
        // Half a degree: 5.6 cm from foot to top, spread over the band.
        let (input, wall) = tilted_face(0.5_f64.to_radians().tan());
        let offsets = wall.inliers.iter().map(|&i| -input.points[i as usize][1]);
        assert!(!concentrated_offsets(offsets, 0.03), "about its line");
        assert!(concentrated(&input, &wall, 0.03), "about its lean");
    }

    #[test]
    fn a_slope_is_no_leaning_wall() {
        // Three degrees out of plumb: no wall's lean.
        let (input, wall) = tilted_face(3.0_f64.to_radians().tan());
        assert!(!concentrated(&input, &wall, 0.06));
    }
}
