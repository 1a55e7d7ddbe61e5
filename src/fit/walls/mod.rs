//! Walls of the default method: Hough proposals refined by least squares on
//! the points, split where unseen stretches are too long, cut into height
//! runs at slabs, merged when collinear, and kept only when they behave
//! like building structure.

mod collinear;
mod growth;
mod noise;
mod steps;

use fixedbitset::FixedBitSet;
use rayon::prelude::*;

use super::buckets::sort_by_position;
use super::cells::Grid;
use super::laps::Laps;
use super::line::Line;
use super::plan::{Opening, PlanWall};
use super::{FitInput, Params};
use collinear::join_collinear;
use noise::{measured_noise, robust_sigma};

/// A line where a wall may be, and the span along it to look in.
type Proposal = (Line, [f64; 2]);

/// Beyond the inlier band, up to this far in front of a wall, a plane has
/// free space; a tree crown or a bush has more foliage.
const FLANK: f64 = 0.3;

/// Fewer points do not make a wall (a few stray returns along a line).
const MIN_INLIERS: usize = 50;

/// Gaps in height longer than this separate runs (a slab between stories).
const SLAB_GAP: f64 = 0.4;
const Z_STEP: f64 = 0.1;

#[derive(Debug, Clone)]
pub struct Wall {
    pub line: Line,
    pub u: [f64; 2],
    /// Height runs with points, lowest first.
    pub runs: Vec<[f64; 2]>,
    pub inliers: Vec<u32>,
    pub rms: f64,
    pub stories: Vec<usize>,
    pub openings: Vec<Opening>,
    /// Stretches along `u` (from `u[0]`) that no beam reached.
    pub unseen: Vec<[f64; 2]>,
}

/// One line for the logs: where the wall is and what supports it.
impl std::fmt::Display for Wall {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "n [{:.4}, {:.4}] d {:.3} u [{:.2}, {:.2}] runs {:?} inliers {} rms {:.4}",
            self.line.n[0],
            self.line.n[1],
            self.line.d,
            self.u[0],
            self.u[1],
            self.runs,
            self.inliers.len(),
            self.rms
        )
    }
}

#[cfg(test)]
impl Wall {
    /// A wall on `line` over `u` with height `runs` and no points yet.
    pub(crate) fn bare(line: Line, u: [f64; 2], runs: Vec<[f64; 2]>) -> Wall {
        Wall {
            line,
            u,
            runs,
            inliers: Vec::new(),
            rms: 0.0,
            stories: Vec::new(),
            openings: Vec::new(),
            unseen: Vec::new(),
        }
    }

    /// A wall from `a` to `b`, 3 m high, with no points yet.
    pub(crate) fn between(a: [f64; 2], b: [f64; 2]) -> Wall {
        let line = Line::fit([a, b].into_iter(), &Line::from_angle(0.0, 0.0))
            .unwrap()
            .0;
        let (ua, ub) = (line.u(a), line.u(b));
        Wall::bare(line, [ua.min(ub), ua.max(ub)], vec![[0.0, 3.0]])
    }
}

impl Wall {
    pub fn z_min(&self) -> f64 {
        self.runs.first().map_or(0.0, |r| r[0])
    }

    pub fn z_max(&self) -> f64 {
        self.runs.last().map_or(0.0, |r| r[1])
    }

    pub fn length(&self) -> f64 {
        self.u[1] - self.u[0]
    }

    /// Where the line from `s` through `p`, at parameter `t` (1 at `p`),
    /// meets this wall's plane: `(t, u, z)`.
    pub fn meets(&self, s: [f64; 3], p: [f64; 3]) -> Option<(f64, f64, f64)> {
        let (ds, dp) = (self.line.dist([s[0], s[1]]), self.line.dist([p[0], p[1]]));
        if (ds - dp).abs() < 1e-12 {
            return None;
        }
        let t = ds / (ds - dp);
        let at = |k: usize| s[k] + t * (p[k] - s[k]);
        Some((t, self.line.u([at(0), at(1)]), at(2)))
    }

    /// Orients the normal towards the scanners that saw the wall.
    pub fn face_observers(&mut self, input: &FitInput) {
        let side: f64 = self
            .inliers
            .iter()
            .map(|&i| {
                let s = input.setups[input.setup_of[i as usize] as usize];
                self.line.dist([s[0], s[1]])
            })
            .sum();
        if side < 0.0 {
            self.line = self.line.flipped();
            self.u = [-self.u[1], -self.u[0]];
        }
    }

    pub fn to_plan(&self) -> PlanWall {
        let w = self;
        PlanWall {
            id: 0,
            stories: w.stories.clone(),
            start: w.line.at(w.u[0]),
            end: w.line.at(w.u[1]),
            z_min: w.z_min(),
            z_max: w.z_max(),
            normal: w.line.n,
            inliers: w.inliers.len() as u64,
            rms: w.rms,
            openings: w.openings.clone(),
            unseen: w.unseen.clone(),
            thickness: None,
            reach: Vec::new(),
        }
    }
}

/// One refinement step turns a proposal by at most this much (the Hough
/// sweep's step is 0.5°).
const MAX_TURN: f64 = 0.0873; // 5 degrees

/// Least squares on the points near `line`, the band shrinking from a few
/// cells to `band`.
fn refine(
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
fn refine_every(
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
    for &b in bands {
        let b = b.max(band).min(widest);
        widest = b;
        inliers = grid.near_line_every(pts, &line, u, b, params.cell, every);
        // Onto the densest offset first: least squares alone settles
        // between two planes that share the band (a wall and blinds or a
        // pane a few centimetres in front of it).
        line.d += densest_offset(inliers.iter().map(|&i| line.dist(xy(i))), b, params.noise);
        inliers.retain(|&i| line.dist(xy(i)).abs() <= b);
        one_side(input, &line, &mut inliers);
        let (l, r) = Line::fit(inliers.iter().map(|&i| xy(i)), &line)?;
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
/// a line is, put a third there with an RMS of √3 sigma.
fn concentrated(input: &FitInput, w: &Wall, band: f64) -> bool {
    let xy = |i: u32| [input.points[i as usize][0], input.points[i as usize][1]];
    concentrated_offsets(w.inliers.iter().map(|&i| w.line.dist(xy(i))), band)
}

/// [`concentrated`], of points at `offsets` from a line.
fn concentrated_offsets(offsets: impl Iterator<Item = f64>, band: f64) -> bool {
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

/// Shorter pieces are not kept before joining: a stripe seen through a
/// narrow window is a piece; a few returns on a line are not.
const MIN_PIECE: f64 = 0.2;

/// The wall on `line` over all of `inliers`, whatever the gaps between
/// them; None without any.
pub(super) fn whole(input: &FitInput, line: Line, inliers: Vec<u32>, rms: f64) -> Option<Wall> {
    pieces(input, line, inliers, rms, f64::INFINITY, 0.0)
        .into_iter()
        .next()
}

/// Splits inliers along the wall at gaps longer than `max_gap`, and each
/// piece's heights into runs; pieces shorter than `min_length` are dropped.
pub(super) fn pieces(
    input: &FitInput,
    line: Line,
    inliers: Vec<u32>,
    rms: f64,
    max_gap: f64,
    min_length: f64,
) -> Vec<Wall> {
    let pts = &input.points;
    let u_of = |i: u32| line.u([pts[i as usize][0], pts[i as usize][1]]);
    // Positions from the first inlier's as f32 (microns along a wall of
    // a hundred metres): a facade's million inliers, sorted, are the
    // refit's peak of memory.
    let from = inliers.first().map_or(0.0, |&i| u_of(i));
    let mut by_u: Vec<(f32, u32)> = inliers
        .iter()
        .map(|&i| ((u_of(i) - from) as f32, i))
        .collect();
    drop(inliers);
    sort_by_position(
        &mut by_u,
        |t| f64::from(t.0),
        |a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)),
    );
    let gap = max_gap as f32;
    let mut out = Vec::new();
    let mut start = 0;
    for k in 0..by_u.len() {
        if k + 1 == by_u.len() || by_u[k + 1].0 - by_u[k].0 > gap {
            let members: Vec<u32> = by_u[start..=k].iter().map(|x| x.1).collect();
            let u = [u_of(by_u[start].1), u_of(by_u[k].1)];
            start = k + 1;
            if u[1] - u[0] < min_length {
                continue;
            }
            let runs = height_runs(members.iter().map(|&i| pts[i as usize][2]));
            out.push(Wall {
                line,
                u,
                runs,
                inliers: members,
                rms,
                stories: Vec::new(),
                openings: Vec::new(),
                unseen: Vec::new(),
            });
        }
    }
    out
}

/// Height runs of a wall's points: 10 cm bins, split at empty spans over
/// `SLAB_GAP`; runs thinner than two bins are stray points, not wall.
pub(super) fn height_runs(zs: impl Iterator<Item = f64> + Clone) -> Vec<[f64; 2]> {
    // Heights in bins half a slab gap tall: no gap within a bin splits a
    // run, so the bins' lowest, highest and counts give the runs that a
    // sort of every height would. Two passes, no copy of the heights.
    let (lo, hi) = zs
        .clone()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), z| {
            (lo.min(z), hi.max(z))
        });
    if lo > hi {
        return Vec::new();
    }
    let bin_height = SLAB_GAP / 2.0;
    let n = ((hi - lo) / bin_height) as usize + 1;
    let mut bins = vec![(f64::INFINITY, f64::NEG_INFINITY, 0usize); n];
    for z in zs {
        let b = &mut bins[(((z - lo) / bin_height) as usize).min(n - 1)];
        *b = (b.0.min(z), b.1.max(z), b.2 + 1);
    }
    let mut runs = Vec::new();
    let mut close = |run: (f64, f64, usize)| {
        if run.1 - run.0 >= 2.0 * Z_STEP && run.2 >= 10 {
            runs.push([run.0, run.1]);
        }
    };
    let mut run: Option<(f64, f64, usize)> = None;
    for b in bins.into_iter().filter(|b| b.2 > 0) {
        run = Some(match run {
            Some(r) if b.0 - r.1 <= SLAB_GAP => (r.0, b.1, r.2 + b.2),
            Some(r) => {
                close(r);
                b
            }
            None => b,
        });
    }
    run.into_iter().for_each(&mut close);
    runs
}

/// The walls among joined pieces (each with the pieces it joined), with
/// their bands. A join that is no wall may have joined a wall to what is
/// none (foliage on its line out past the facade): its pieces are judged
/// alone.
fn judged(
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
fn on_own_points(input: &FitInput, params: &Params, walls: Vec<(Wall, f64)>) -> Vec<(Wall, f64)> {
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
    let walls = on_own_points(input, params, judged(input, &grid, params, joined, laps));
    laps.done("merged and filtered")?;
    let walls: Vec<Wall> = walls
        .into_par_iter()
        .flat_map_iter(|(w, band)| planar_parts(input, &grid, params, w, band))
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

/// Stretches of the planarity test, metres along the wall.
const PLANAR_BIN: f64 = 0.5;

/// The parts of a candidate that have (nearly) nothing just in front of
/// them: of the points within `FLANK` on the observed side, most lie in
/// the inlier band. Foliage tangent to a plane has as much in front as on
/// it. A partition's line carried on out through the facade meets the
/// crowns in front: the whole is not planar, its part inside is.
fn planar_parts(input: &FitInput, grid: &Grid, params: &Params, w: Wall, band: f64) -> Vec<Wall> {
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
        if let Some(mut part) = whole(input, w.line, members, w.rms)
            && is_wall_like(input, params, &part, band)
        {
            part.face_observers(input);
            tracing::debug!("its planar part: {part}");
            parts.push(part);
        }
    }
    parts
}

#[cfg(test)]
mod tests {
    use super::noise::{NOISE_SAMPLE, noise_of};
    use super::*;

    #[test]
    fn height_runs_split_where_a_sort_of_the_heights_shows_a_slab_gap() {
        // The definition: sorted heights, split at gaps over SLAB_GAP; a
        // run needs two height steps and ten points.
        let by_sorting = |zs: &[f64]| {
            let mut zs = zs.to_vec();
            zs.sort_by(f64::total_cmp);
            let mut runs = Vec::new();
            let mut start = 0;
            for k in 0..zs.len() {
                if k + 1 == zs.len() || zs[k + 1] - zs[k] > SLAB_GAP {
                    if zs[k] - zs[start] >= 2.0 * Z_STEP && k + 1 - start >= 10 {
                        runs.push([zs[start], zs[k]]);
                    }
                    start = k + 1;
                }
            }
            runs
        };
        for seed in 0..50u64 {
            // Clusters of heights with gaps around SLAB_GAP, and strays.
            let zs: Vec<f64> = (0..400u64)
                .map(|i| {
                    let h = (i * 2654435761 + seed * 40503) % 1000;
                    let cluster = (h % 5) as f64 * (SLAB_GAP + 0.02 * (seed % 5) as f64 - 0.04);
                    cluster + (h / 5) as f64 * 0.001 * (1 + seed % 3) as f64
                })
                .collect();
            assert_eq!(
                height_runs(zs.iter().copied()),
                by_sorting(&zs),
                "seed {seed}"
            );
        }
        assert!(height_runs(std::iter::empty()).is_empty());
    }

    /// `input` in cell order, the parameters with `noise`, and its grid.
    fn gridded(input: FitInput, noise: f64) -> (FitInput, Params, Grid) {
        let params = Params {
            noise,
            ..Params::default()
        };
        let input = super::super::cells::into_cell_order(input, params.cell);
        let grid = Grid::build(&input.points, params.cell);
        (input, params, grid)
    }

    /// Offsets of a unit normal's quantiles, to be scaled: a plane's
    /// points.
    const OFFSETS: [f64; 10] = [-1.6, -1.0, -0.6, -0.3, 0.0, 0.0, 0.3, 0.6, 1.0, 1.6];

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
        let input = super::super::cells::into_cell_order(input, Params::default().cell);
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

    #[test]
    fn a_large_scans_noise_measured_on_a_sample_is_the_noise_measured_on_all_of_it() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        // Four walls of a 12 x 8 m room, sigma 1, 2, 2 and 3 cm, with more
        // points than NOISE_SAMPLE: the noise is measured on a sample.
        let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(3);
        let mut input = FitInput {
            setups: vec![[6.0, -20.0, 1.5]],
            ..FitInput::default()
        };
        let walls = [
            ([0.0_f64, 0.0], [12.0_f64, 0.0], 0.01),
            ([12.0, 0.0], [12.0, 8.0], 0.02),
            ([12.0, 8.0], [0.0, 8.0], 0.02),
            ([0.0, 8.0], [0.0, 0.0], 0.03),
        ];
        for (a, b, sigma) in walls {
            let across = Normal::new(0.0, sigma).unwrap_or_else(|_| unreachable!());
            let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
            let len = dx.hypot(dy);
            let n = [-dy / len, dx / len];
            for k in 0..650_000 {
                let (t, z) = ((k % 1000) as f64 / 1000.0, (k / 1000) as f64 * 0.0045);
                let e = across.sample(&mut rng);
                input
                    .points
                    .push([a[0] + t * dx + e * n[0], a[1] + t * dy + e * n[1], z]);
                input.setup_of.push(0);
            }
        }
        let (input, params, grid) = gridded(input, 0.001);
        let proposals: Vec<Proposal> = grid.hough(&params);
        assert!(proposals.len() >= 4, "{} proposals", proposals.len());
        let halt = std::sync::atomic::AtomicBool::new(false);
        let laps = Laps::new(&halt);
        let whole = noise_of(&input, &grid, &params, &proposals, &laps, 1);
        let sampled = measured_noise(&input, &grid, &params, &proposals, &laps);
        assert!(input.points.len() > 2 * NOISE_SAMPLE, "sampled");
        // The weighted median of 1, 2, 2, 3 cm: a wall of 2 cm.
        assert!((whole - 0.02).abs() < 0.002, "whole {whole}");
        assert!(
            (sampled - whole).abs() < 0.01 * whole,
            "sampled {sampled} whole {whole}"
        );
    }
}
