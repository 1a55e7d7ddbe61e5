//! Stories of the default method, from horizontal evidence only: points
//! inside the building that no wall explains, split by whether their
//! scanner looked up at them
//! (ceilings, which face down) or down (floors, sills, furniture tops,
//! ground, which face up). The z-histogram counts distinct plan cells, not
//! points, so a patch near the scanner does not outweigh a ceiling far
//! away; peaks closer than a story height are one story (the strongest
//! wins, so window heads and furniture tops do not become stories).

use std::ops::Range;

use rayon::prelude::*;

use super::buckets::by_bucket;
use super::floors::{Evidence, Level, ROOM_HEIGHT, SLAB};
use super::line::Line;
use super::order_stats::median;
use super::plan::{PlanCeiling, PlanStory};
use super::walls::Wall;
use super::{FitInput, Params};

const Z_BIN: f64 = 0.02;
const AREA_CELL: f64 = 0.25;
/// A ceiling holds this many returns per plan cell of its minimum area.
const MIN_RETURNS_PER_CELL: usize = 2;
/// Points this far above (below) their scanner can be ceilings (floors).
const LOOK_MARGIN: f64 = 0.3;

#[derive(Debug, Clone, Default)]
pub struct Horizontal {
    pub stories: Vec<PlanStory>,
    pub ceilings: Vec<PlanCeiling>,
    /// Heights of every horizontal plane found (ceilings and seen floors).
    pub planes: Vec<f64>,
}

/// Heights where at least `min_cells` distinct plan cells hold points,
/// strongest first, each at least `separation` from the stronger ones.
fn peaks(points: &[[f64; 3]], min_cells: usize, separation: f64) -> Vec<f64> {
    if points.is_empty() {
        return Vec::new();
    }
    let z0 = points.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
    let bin_of = |p: &[f64; 3]| ((p[2] - z0) / Z_BIN) as usize;
    let bins = points.iter().map(bin_of).max().map_or(0, |b| b + 1);
    // The points' plan cells by height bin (a counting sort), then the
    // distinct cells of each bin.
    let (starts, mut cells) = by_bucket(points.iter(), bins, bin_of, |p| {
        (
            (p[0] / AREA_CELL).floor() as i64,
            (p[1] / AREA_CELL).floor() as i64,
        )
    });
    // Two empty bins each side, so a peak in the first or last bin is a
    // local maximum like any other.
    let mut hist = vec![0usize; bins + 4];
    let mut rest = cells.as_mut_slice();
    for b in 0..bins {
        let (of_bin, tail) = rest.split_at_mut(starts[b + 1] - starts[b]);
        rest = tail;
        of_bin.sort_unstable();
        hist[b + 2] = of_bin.chunk_by(|a, b| a == b).count();
    }
    let smooth: Vec<usize> = (0..hist.len())
        .map(|b| {
            hist[b] + if b > 0 { hist[b - 1] } else { 0 } + hist.get(b + 1).copied().unwrap_or(0)
        })
        .collect();
    let mut candidates: Vec<(usize, usize)> = (1..smooth.len().saturating_sub(1))
        .filter(|&b| {
            smooth[b] >= min_cells && smooth[b] >= smooth[b - 1] && smooth[b] > smooth[b + 1]
        })
        .map(|b| (smooth[b], b))
        .collect();
    candidates.sort_by(|a, b| b.cmp(a));
    let mut out: Vec<f64> = Vec::new();
    for (_, b) in candidates {
        let z = z0 + (b as f64 - 1.5) * Z_BIN;
        if out.iter().all(|o| (o - z).abs() >= separation) {
            out.push(z);
        }
    }
    out
}

/// The median height of the points within `band` of `z`, and how many.
/// Clutter on a floor or lights under a ceiling sit on one side of the
/// plane, so the band's median is biased by them: the median is taken
/// over the densest third of the band instead (found in 5 mm bins).
fn refine(points: &[[f64; 3]], z: f64, band: f64) -> (f64, Vec<[f64; 3]>) {
    const BIN: f64 = 0.005;
    let near: Vec<[f64; 3]> = points
        .iter()
        .filter(|p| (p[2] - z).abs() <= band)
        .copied()
        .collect();
    if near.is_empty() {
        return (z, near);
    }
    let bins = (2.0 * band / BIN).ceil() as usize + 1;
    let mut hist = vec![0usize; bins];
    for p in &near {
        hist[(((p[2] - z + band) / BIN) as usize).min(bins - 1)] += 1;
    }
    // The densest window a third of the band wide.
    let w = ((2.0 * band / 3.0) / BIN).ceil().max(1.0) as usize;
    let w = w.min(bins);
    let mut sum: usize = hist[..w].iter().sum();
    let (mut best, mut at) = (sum, 0);
    for k in w..bins {
        sum = sum + hist[k] - hist[k - w];
        if sum > best {
            (best, at) = (sum, k + 1 - w);
        }
    }
    let lo = z - band + at as f64 * BIN;
    let hi = lo + w as f64 * BIN;
    let mut zs: Vec<f64> = near
        .iter()
        .map(|p| p[2])
        .filter(|v| *v >= lo && *v < hi)
        .collect();
    zs.sort_unstable_by(f64::total_cmp);
    (zs.get(zs.len() / 2).copied().unwrap_or(z), near)
}

/// The height of an upward plane near `z`: the median of the points
/// within `band` of it, the band centred again on that median until it
/// settles, with those points. A floor is seen over metres from one
/// tripod and is seldom quite level (0.7° across the real room scan):
/// its heights spread over the band, often in two modes, and the densest
/// third of them (`refine`) jumps between the modes as the band's start
/// and width (the peak bin, the walls' noise) move with the scan's turn;
/// their median over the band, once centred, does not follow the band.
fn level_at(points: &[[f64; 3]], z: f64, band: f64) -> (f64, Vec<[f64; 3]>) {
    const SETTLED: f64 = 0.001;
    let mut z = z;
    for _ in 0..8 {
        let mut zs: Vec<f64> = points
            .iter()
            .map(|p| p[2])
            .filter(|v| (v - z).abs() <= band)
            .collect();
        let Some(m) = median(&mut zs) else {
            break;
        };
        let settled = (m - z).abs() < SETTLED;
        z = m;
        if settled {
            break;
        }
    }
    let near = points
        .iter()
        .filter(|p| (p[2] - z).abs() <= band)
        .copied()
        .collect();
    (z, near)
}

/// Points inside the building that no wall explains, which their
/// scanner looked up at (`up`) or down at.
fn looked_at(input: &FitInput, is_wall: &[bool], interior: &[bool], up: bool) -> Vec<[f64; 3]> {
    input
        .points
        .par_iter()
        .enumerate()
        // Only what the beam reached through a wall is inside the
        // building: tree crowns, car roofs and the ground are not.
        .filter(|&(i, p)| {
            let s = input.setups[input.setup_of[i] as usize];
            !is_wall[i]
                && interior[i]
                && if up {
                    p[2] > s[2] + LOOK_MARGIN
                } else {
                    p[2] < s[2] - LOOK_MARGIN
                }
        })
        .map(|(_, p)| *p)
        .collect()
}

/// Ceilings: `is_wall[i]`: point i is a wall inlier or reveal;
/// `interior[i]`: its beam passed through a wall (or its scanner stood
/// inside walls). Stories come with provisional floors; [`floor_evidence`]
/// and [`super::floors::assign`] give the real ones.
pub fn find(
    input: &FitInput,
    params: &Params,
    walls: &[Wall],
    is_wall: &[bool],
    interior: &[bool],
    in_reveal: &[bool],
) -> Horizontal {
    let up = looked_at(input, is_wall, interior, true);
    let min_cells = (params.min_ceiling_area / (AREA_CELL * AREA_CELL)).ceil() as usize;
    let band = 3.0 * params.noise;
    let inside = Inside {
        input,
        interior,
        in_reveal,
    };
    let mut ceilings: Vec<(f64, Vec<[f64; 3]>)> = peaks(&up, min_cells, params.min_story_height)
        .into_iter()
        .map(|z| refine(&up, z, band.max(Z_BIN)))
        .filter(|(z, near)| is_ceiling(*z, near, walls, min_cells))
        .filter(|(z, near)| !room_over_it(*z, near.len(), &inside, band))
        .collect();
    ceilings.sort_by(|a, b| a.0.total_cmp(&b.0));
    tracing::debug!(
        "{} points above their scanner; ceiling peaks {:?}",
        up.len(),
        ceilings.iter().map(|c| c.0).collect::<Vec<_>>(),
    );
    let zs: Vec<f64> = ceilings.iter().map(|c| c.0).collect();
    let mut h = Horizontal {
        stories: super::floors::inferred_from_ceilings(&zs),
        ..Horizontal::default()
    };
    for (k, (z, near)) in ceilings.iter().enumerate() {
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for p in near {
            for i in 0..2 {
                lo[i] = lo[i].min(p[i]);
                hi[i] = hi[i].max(p[i]);
            }
        }
        h.ceilings.push(PlanCeiling {
            story: k,
            z: *z,
            inliers: near.len() as u64,
            bbox: [lo[0], lo[1], hi[0], hi[1]],
        });
        h.planes.push(*z);
    }
    h
}

/// Whether the room goes on over a level at `z` that `near` returns
/// make: a ceiling has its slab over it (0.2 m at the thinnest), where
/// nothing inside the building returns. More returns there than the
/// level's own are walls seen on up, and the level is something under
/// the ceiling: the strip of window heads' soffits and mixed pixels
/// behind a facade whose ceiling no beam reached (generated 120: 74
/// returns at 2.11 m, 534 over them on the walls up to 2.32 m, the
/// ceiling at 2.61 m). Over true ceilings, on generated 1 to 120, there
/// are at most a quarter as many as the ceiling's own.
fn room_over_it(z: f64, near: usize, inside: &Inside, band: f64) -> bool {
    let over = inside.between(z + band, z + SLAB[0]);
    let goes_on = over > near;
    if goes_on {
        tracing::debug!("not a ceiling, {over} returns over its {near}: {z:.3}");
    }
    goes_on
}

/// The returns inside the building (their beam crossed a wall, or their
/// scanner stood inside walls), the reveals aside.
struct Inside<'a> {
    input: &'a FitInput,
    interior: &'a [bool],
    in_reveal: &'a [bool],
}

impl Inside<'_> {
    /// How many lie between heights `lo` and `hi` (asked for a few
    /// levels only: one pass over the points each).
    fn between(&self, lo: f64, hi: f64) -> usize {
        self.input
            .points
            .par_iter()
            .enumerate()
            .filter(|&(i, p)| p[2] > lo && p[2] < hi && self.interior[i] && !self.in_reveal[i])
            .count()
    }
}

/// Whether the returns `near` height `z`, over `min_cells` plan cells at
/// least, are a ceiling: a patch, or a strip seen over window heads, of
/// a surface the scanner sampled. Mixed pixels at window heads lie
/// scattered along their beams, one to a cell, in a thin band at the
/// heads' height; a surface has rows of returns across its cells.
fn is_ceiling(z: f64, near: &[[f64; 3]], walls: &[Wall], min_cells: usize) -> bool {
    if near.len() < MIN_RETURNS_PER_CELL * min_cells {
        tracing::debug!("not a ceiling, scattered returns: {z:.3}");
        return false;
    }
    let ceiling = is_patch(near) || behind_a_head(near, walls);
    if !ceiling {
        tracing::debug!("not a ceiling, a line: {z:.3}");
    }
    ceiling
}

/// Narrower than this (the standard deviation across the points' main
/// direction), a level is a line, not a patch of ceiling: one scan row
/// across the top of a wall seen through a window.
const MIN_PATCH_SPREAD: f64 = 0.15;
/// A strip of ceiling seen over the window heads runs along the facade,
/// this near its line (the wall's thickness and a little more).
const HEAD_REACH: f64 = 1.5;

/// The total least squares line through the points in the plan and the
/// RMS across it (how wide they spread).
fn plan_line(points: &[[f64; 3]]) -> Option<(Line, f64)> {
    if points.len() < 3 {
        return None;
    }
    Line::fit(
        points.iter().map(|p| [p[0], p[1]]),
        &Line::from_angle(0.0, 0.0),
    )
}

/// A line of returns along a wall, close behind it: the strip of ceiling
/// seen over its window heads, not a wall top seen across a room.
fn behind_a_head(points: &[[f64; 3]], walls: &[Wall]) -> bool {
    let Some((line, _)) = plan_line(points) else {
        return false;
    };
    let n = points.len() as f64;
    let mid = points
        .iter()
        .fold([0.0, 0.0], |m, p| [m[0] + p[0] / n, m[1] + p[1] / n]);
    walls.iter().any(|w| {
        let parallel =
            (w.line.n[0] * line.n[1] - w.line.n[1] * line.n[0]).abs() < 10f64.to_radians().sin();
        let u = w.line.u(mid);
        parallel && w.line.dist(mid).abs() <= HEAD_REACH && u >= w.u[0] && u <= w.u[1]
    })
}

/// The points spread both ways in the plan, not along a line only.
fn is_patch(points: &[[f64; 3]]) -> bool {
    plan_line(points).is_some_and(|(_, across)| across >= MIN_PATCH_SPREAD)
}

/// The k-th lowest of `n` heights, robust to a few stray returns below
/// the rest: fed one by one, holding only the k + 1 lowest (millions of
/// facade returns otherwise).
struct RobustLowest {
    k: usize,
    lowest: std::collections::BinaryHeap<OrderedHeight>,
}

#[derive(PartialEq)]
struct OrderedHeight(f64);

impl Eq for OrderedHeight {}

impl PartialOrd for OrderedHeight {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for OrderedHeight {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

impl RobustLowest {
    fn of(n: usize) -> RobustLowest {
        RobustLowest {
            k: (n / 2000).max(5).min(n.saturating_sub(1)),
            lowest: std::collections::BinaryHeap::new(),
        }
    }

    fn push(&mut self, z: f64) {
        if self.lowest.len() <= self.k {
            self.lowest.push(OrderedHeight(z));
        } else if self.lowest.peek().is_some_and(|top| z < top.0) {
            self.lowest.pop();
            self.lowest.push(OrderedHeight(z));
        }
    }

    /// The lowest of both: what one would hold had it been fed both's.
    fn merge(mut self, other: RobustLowest) -> RobustLowest {
        for z in other.lowest {
            self.push(z.0);
        }
        self
    }

    /// The k-th lowest, once all `n` are in.
    fn get(&self) -> Option<f64> {
        self.lowest.peek().map(|z| z.0)
    }
}

/// What the scan says about each story's floor (see [`super::floors`]):
/// upward planes inside, the lowest interior return, and the ground.
/// `interior` must come from structural walls only, or the ground behind
/// a car would count as inside.
pub fn floor_evidence(
    input: &FitInput,
    params: &Params,
    is_wall: &[bool],
    interior: &[bool],
    ceilings: &[f64],
) -> Evidence {
    let band = (3.0 * params.noise).max(Z_BIN);
    let stories = StoryOf { ceilings, band };
    let down = looked_at(input, is_wall, interior, false);
    let levels = upward_levels(&down, &stories);
    drop(down);
    let (lowest, facade) = lowest_returns(input, is_wall, interior, &stories);
    let ground_plane = ground_plane(input, params, is_wall, interior, ceilings, band);
    // Without ground in view, the facade's foot stands on it.
    let ground = ground_plane.or(facade);
    tracing::debug!("floor evidence: ground {ground:?}");
    Evidence {
        ceilings: ceilings.to_vec(),
        ceiling_ranges: vec![None; ceilings.len()],
        levels,
        lowest,
        sills: vec![Vec::new(); ceilings.len()],
        ground,
        ground_plane,
        band,
    }
}

/// Which story a height is in: story k holds (c_(k-1) + band, c_k - band).
struct StoryOf<'a> {
    ceilings: &'a [f64],
    band: f64,
}

impl StoryOf<'_> {
    fn of(&self, z: f64) -> Option<usize> {
        let c = self.ceilings;
        let k = c.iter().position(|c| z < c - self.band)?;
        (k == 0 || z > c[k - 1] + self.band).then_some(k)
    }
}

/// Each story's upward planes among the points looked down at, lowest
/// first, with the area they cover.
fn upward_levels(down: &[[f64; 3]], stories: &StoryOf) -> Vec<Vec<Level>> {
    let min_cells = (super::floors::MIN_FLOOR_AREA / (AREA_CELL * AREA_CELL)).ceil() as usize;
    let mut per_story: Vec<Vec<[f64; 3]>> = vec![Vec::new(); stories.ceilings.len()];
    for p in down {
        if let Some(k) = stories.of(p[2]) {
            per_story[k].push(*p);
        }
    }
    per_story
        .iter()
        .map(|pts| {
            let mut ls: Vec<Level> = peaks(pts, min_cells, 0.3)
                .into_iter()
                .map(|z| {
                    let (z, near) = level_at(pts, z, stories.band);
                    let mut cells: Vec<(i64, i64)> = near
                        .iter()
                        .map(|p| {
                            (
                                (p[0] / AREA_CELL).floor() as i64,
                                (p[1] / AREA_CELL).floor() as i64,
                            )
                        })
                        .collect();
                    cells.sort_unstable();
                    cells.dedup();
                    Level {
                        z,
                        area: cells.len() as f64 * AREA_CELL * AREA_CELL,
                    }
                })
                .collect();
            ls.sort_by(|a, b| a.z.total_cmp(&b.z));
            ls
        })
        .collect()
}

/// The robust lowest interior return of each story, and of the facade's
/// returns: counted, then gathered, each in a few chunks on every core
/// (a chunk's lowest are merged into the whole's).
fn lowest_returns(
    input: &FitInput,
    is_wall: &[bool],
    interior: &[bool],
    stories: &StoryOf,
) -> (Vec<Option<f64>>, Option<f64>) {
    let n = stories.ceilings.len();
    let chunks = chunks_of(input.points.len());
    // Each point's place: Some(story) inside, None on the facade.
    let in_chunk = |r: &Range<usize>, each: &mut dyn FnMut(Option<usize>, f64)| {
        for i in r.clone() {
            let z = input.points[i][2];
            if interior[i] {
                if let Some(k) = stories.of(z) {
                    each(Some(k), z);
                }
            } else if is_wall[i] {
                each(None, z);
            }
        }
    };
    let counts: Vec<(Vec<usize>, usize)> = chunks
        .par_iter()
        .map(|c| {
            let (mut inside, mut facade) = (vec![0; n], 0);
            in_chunk(c, &mut |k, _| match k {
                Some(k) => inside[k] += 1,
                None => facade += 1,
            });
            (inside, facade)
        })
        .collect();
    let inside: Vec<usize> = (0..n)
        .map(|k| counts.iter().map(|c| c.0[k]).sum())
        .collect();
    let on_facade: usize = counts.iter().map(|c| c.1).sum();
    let partial: Vec<(Vec<RobustLowest>, RobustLowest)> = chunks
        .par_iter()
        .map(|c| {
            let mut lows: Vec<RobustLowest> = inside.iter().map(|&m| RobustLowest::of(m)).collect();
            let mut facade = RobustLowest::of(on_facade);
            in_chunk(c, &mut |k, z| match k {
                Some(k) => lows[k].push(z),
                None => facade.push(z),
            });
            (lows, facade)
        })
        .collect();
    let merged = partial.into_iter().reduce(|(lows, facade), (l, f)| {
        let lows = lows.into_iter().zip(l).map(|(a, b)| a.merge(b)).collect();
        (lows, facade.merge(f))
    });
    match merged {
        Some((lows, facade)) => (lows.iter().map(RobustLowest::get).collect(), facade.get()),
        None => (vec![None; n], None),
    }
}

/// `0..n` in a few ranges per core: enough to share the work, few enough
/// that what each range gathers costs nothing to combine.
fn chunks_of(n: usize) -> Vec<Range<usize>> {
    let chunk = n.div_ceil(4 * rayon::current_num_threads()).max(1);
    (0..n.div_ceil(chunk))
        .map(|c| c * chunk..((c + 1) * chunk).min(n))
        .collect()
}

/// Every step-th of the indices in `0..n` that `keep` holds, in order,
/// with the step that leaves at most `most` of them: a serial filter and
/// `step_by`, done in chunks on every core.
fn sample_of(n: usize, most: usize, keep: impl Fn(usize) -> bool + Sync) -> (usize, Vec<usize>) {
    let chunks = chunks_of(n);
    let counts: Vec<usize> = chunks
        .par_iter()
        .map(|r| r.clone().filter(|&i| keep(i)).count())
        .collect();
    let step = counts.iter().sum::<usize>().div_ceil(most).max(1);
    let before: Vec<usize> = counts
        .iter()
        .scan(0, |sum, c| {
            let at = *sum;
            *sum += c;
            Some(at)
        })
        .collect();
    let kept: Vec<Vec<usize>> = chunks
        .par_iter()
        .zip(before)
        .map(|(r, before)| {
            let skip = (step - before % step) % step;
            r.clone()
                .filter(|&i| keep(i))
                .skip(skip)
                .step_by(step)
                .collect()
        })
        .collect();
    (step, kept.concat())
}

/// The ground: the strongest upward plane outside, below the lowest
/// ceiling by a room's height at least.
fn ground_plane(
    input: &FitInput,
    params: &Params,
    is_wall: &[bool],
    interior: &[bool],
    ceilings: &[f64],
    band: f64,
) -> Option<f64> {
    let is_outside = |i: usize| {
        let s = input.setups[input.setup_of[i] as usize];
        !interior[i] && !is_wall[i] && input.points[i][2] < s[2] - LOOK_MARGIN
    };
    // The ground is the largest plane of a street scan: a sample finds it
    // (taken without holding every ground point).
    const GROUND_SAMPLE: usize = 200_000;
    let (step, sample) = sample_of(input.points.len(), GROUND_SAMPLE, is_outside);
    let outside: Vec<[f64; 3]> = sample.into_iter().map(|i| input.points[i]).collect();
    let min_ground =
        ((4.0 * params.min_ceiling_area / (AREA_CELL * AREA_CELL)) / step as f64).ceil() as usize;
    peaks(&outside, min_ground, 0.5)
        .into_iter()
        .find(|z| ceilings.first().is_some_and(|c| *z < c - ROOM_HEIGHT[0]))
        .map(|z| refine(&outside, z, band).0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robust_lowest_is_the_kth_lowest_however_the_heights_come() {
        for n in [0usize, 1, 3, 6, 7, 5000, 12_345] {
            // A fixed shuffle of heights with a few strays far below.
            let zs: Vec<f64> = (0..n)
                .map(|i| {
                    ((i * 7919) % n.max(1)) as f64 * 0.001 - if i % 997 == 0 { 50.0 } else { 0.0 }
                })
                .collect();
            let mut lowest = RobustLowest::of(n);
            zs.iter().for_each(|&z| lowest.push(z));
            let mut sorted = zs.clone();
            sorted.sort_by(f64::total_cmp);
            let k = (n / 2000).max(5).min(n.saturating_sub(1));
            assert_eq!(lowest.get(), sorted.get(k).copied(), "n = {n}");
        }
    }

    #[test]
    fn a_floor_not_quite_level_has_one_height_however_its_band_falls() {
        // 8 m of floor rising 0.7° (10 cm) along x, sampled most round
        // x = 1 and x = 5, as the real room scan's is: its heights are
        // bimodal. Where the band starts (the histogram's peak bin) and how
        // wide it is (three of the walls' sigma) move with the scanner's
        // turn; the centred median does not follow them, the densest
        // stretch jumps between the modes.
        let floor: Vec<[f64; 3]> = (0..8000)
            .filter_map(|i| {
                let x = (i % 800) as f64 * 0.01;
                let dense = (x - 1.0).abs() < 1.0 || (x - 5.0).abs() < 1.0;
                (dense || i % 4 == 0).then_some([x, 0.01 * (i / 800) as f64, 0.0125 * x])
            })
            .collect();
        let (mut centred, mut densest) = (Vec::new(), Vec::new());
        for start in [0.02, 0.05, 0.08] {
            for band in [0.078, 0.11] {
                centred.push(level_at(&floor, start, band).0);
                densest.push(refine(&floor, start, band).0);
            }
        }
        let spread = |v: &[f64]| {
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max)
                - v.iter().copied().fold(f64::INFINITY, f64::min)
        };
        assert!(spread(&centred) < 0.005, "{centred:?}");
        assert!(spread(&densest) > 0.02, "{densest:?}");
    }

    #[test]
    fn a_row_of_returns_along_a_wall_top_is_a_line_a_patch_is_not() {
        let row: Vec<[f64; 3]> = (0..40)
            .map(|k| [0.1 * k as f64, 0.05 * k as f64, 2.4])
            .collect();
        assert!(!is_patch(&row));
        let patch: Vec<[f64; 3]> = (0..40)
            .map(|k| [0.25 * (k % 8) as f64, 0.25 * (k / 8) as f64, 3.0])
            .collect();
        assert!(is_patch(&patch));
    }

    #[test]
    fn returns_scattered_one_to_a_cell_at_one_height_are_no_ceiling() {
        // Sixteen mixed pixels behind window heads, each in its own cell
        // over 10 by 26 m: as many cells as a square metre of ceiling.
        let scatter: Vec<[f64; 3]> = (0..16)
            .map(|k| [0.7 * (k % 4) as f64 * 3.0, 1.7 * k as f64, 2.19])
            .collect();
        assert!(is_patch(&scatter), "spread like a patch");
        assert!(!is_ceiling(2.19, &scatter, &[], 16));
        // A square metre sampled by the scanner: rows of returns.
        let patch: Vec<[f64; 3]> = (0..64)
            .map(|k| [0.125 * (k % 8) as f64, 0.125 * (k / 8) as f64, 3.0])
            .collect();
        assert!(is_ceiling(3.0, &patch, &[], 16));
    }

    #[test]
    fn a_strip_of_ceiling_just_behind_a_facade_is_seen_over_its_heads() {
        // The facade along y = 0 from x 0 to 10; a row of returns 0.6 m
        // behind it counts, one across the room, along x = 5, does not.
        let facade = Wall::bare(
            super::super::line::Line {
                n: [0.0, -1.0],
                d: 0.0,
            },
            [0.0, 10.0],
            vec![[0.0, 6.0]],
        );
        let strip: Vec<[f64; 3]> = (0..40).map(|k| [0.2 * k as f64, 0.6, 3.0]).collect();
        assert!(behind_a_head(&strip, std::slice::from_ref(&facade)));
        let across: Vec<[f64; 3]> = (0..40).map(|k| [5.0, 1.0 + 0.2 * k as f64, 2.4]).collect();
        assert!(!behind_a_head(&across, &[facade]));
    }

    #[test]
    fn a_level_the_walls_are_seen_on_over_is_no_ceiling() {
        // Generated 120: 74 returns at 2.11 m behind the window heads;
        // the walls inside are seen on up to 2.32 m; the ceiling (2.61 m)
        // no beam reached. A reveal's returns over the level do not count.
        let mut input = FitInput::default();
        let mut push = |z: f64| {
            input.points.push([1.0, 1.0, z]);
            input.setup_of.push(0);
        };
        (0..74).for_each(|_| push(2.11));
        (0..300).for_each(|k| push(2.15 + 0.17 * k as f64 / 300.0));
        let interior = vec![true; input.points.len()];
        let mut in_reveal = vec![false; input.points.len()];
        let inside = Inside {
            input: &input,
            interior: &interior,
            in_reveal: &in_reveal,
        };
        assert!(room_over_it(2.11, 74, &inside, 0.03));
        // Over a ceiling, the slab: nothing, but for a few strays.
        assert!(!room_over_it(2.40, 74, &inside, 0.03));
        in_reveal[74..].fill(true);
        let reveals = Inside {
            input: &input,
            interior: &interior,
            in_reveal: &in_reveal,
        };
        assert!(!room_over_it(2.11, 74, &reveals, 0.03));
    }

    #[test]
    fn a_sample_in_chunks_is_the_serial_filter_and_step() {
        let keep = |i: usize| i % 7 != 3 && !i.is_multiple_of(5);
        for (n, most) in [(0, 10), (10, 100), (100_003, 1_000), (100_003, 7)] {
            let (step, sample) = sample_of(n, most, keep);
            let all: Vec<usize> = (0..n).filter(|&i| keep(i)).collect();
            assert_eq!(step, all.len().div_ceil(most).max(1), "n {n}");
            let serial: Vec<usize> = all.into_iter().step_by(step).collect();
            assert!(serial.len() <= most);
            assert_eq!(sample, serial, "n {n} most {most}");
        }
    }

    #[test]
    fn the_lowest_of_two_merged_is_the_lowest_of_both_fed_to_one() {
        let zs: Vec<f64> = (0..30_000)
            .map(|i| ((i * 7919) % 30_011) as f64 * 0.001)
            .collect();
        let mut one = RobustLowest::of(zs.len());
        zs.iter().for_each(|&z| one.push(z));
        let (mut a, mut b) = (RobustLowest::of(zs.len()), RobustLowest::of(zs.len()));
        zs[..11_111].iter().for_each(|&z| a.push(z));
        zs[11_111..].iter().for_each(|&z| b.push(z));
        assert_eq!(a.merge(b).get(), one.get());
        assert!(one.get().is_some());
    }
}
