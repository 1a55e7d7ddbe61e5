//! Stories whose ceiling no beam reached. From a tripod in the street a
//! raised ground floor with deep lintels shows its walls through the
//! windows but not its ceiling: the beam that would reach the ceiling is
//! stopped by the facade above the window head. Its story still shows in
//! what was seen inside: returns through the windows of one story never
//! reach above its ceiling, nor those of the story above below its floor,
//! so the slab between them is a height band with no interior return.
//! Such a story gets an *inferred* ceiling: the range that band allows.
//! The same holds between two stories whose ceilings were seen too far
//! apart for one story: the one between them hid its ceiling.

use rayon::prelude::*;

use super::FitInput;
use super::floors::{ROOM_HEIGHT, SLAB};
use super::hull::Hull;
use super::openings::Beams;
use super::order_stats::median;
use super::plan::{FloorSource, PlanStory};
use super::stories::Horizontal;
use super::walls::Wall;

/// Fewer interior returns than this do not make a story (the score's
/// threshold for a wall that was seen).
const MIN_RETURNS: usize = 200;
/// Height bins of the interior returns, metres.
const BIN: f64 = 0.05;
/// A bin holding at most this share of the returns is empty (and see
/// [`stray_count`]).
const STRAY: f64 = 0.0005;

/// Adds a story with an inferred ceiling under the lowest seen ceiling
/// (or the only one, when none was seen), or between two seen too far
/// apart, for as long as the interior returns show one there. `noise`:
/// the scan's sigma; a return at the ceiling lies up to three of it
/// above, so the range starts that much under the highest return.
pub fn infer(input: &FitInput, walls: &[Wall], beams: &Beams, noise: f64, h: &mut Horizontal) {
    let hull = Hull::of_walls(walls);
    let inside = beams.inside_but_direct(walls);
    let mut zs: Vec<f64> = input
        .points
        .par_iter()
        .enumerate()
        .filter(|&(i, p)| inside[i] && !beams.in_reveal[i] && hull.contains([p[0], p[1]]))
        .map(|(_, p)| p[2])
        .collect();
    zs.par_sort_unstable_by(f64::total_cmp);
    // Of walls seen enough to count: a roof's edge or a gable caught in
    // a few returns reaches metres above any ceiling.
    let top_of_walls = walls
        .iter()
        .filter(|w| w.inliers.len() >= MIN_RETURNS)
        .filter_map(|w| w.runs.last().map(|r| r[1]))
        .fold(f64::NEG_INFINITY, f64::max);
    // Under the lowest story, then between two stories too far apart
    // for one (a middle story's ceiling hidden by its lintels), until no
    // band of returns is left to make one.
    while let Some((at, [lo, hi])) = next_hidden(h, &zs, top_of_walls) {
        insert_inferred(h, at, [lo - 3.0 * noise, hi]);
    }
}

/// A story with its ceiling inferred in `range`, inserted at `at`: the
/// stories from there on, and their ceilings, move up one.
pub fn insert_inferred(h: &mut Horizontal, at: usize, range: [f64; 2]) {
    tracing::debug!("a story with no ceiling in view: ceiling in {range:?}");
    let story = PlanStory {
        index: 0,
        ceiling_z: (range[0] + range[1]) / 2.0,
        ceiling_source: FloorSource::Inferred,
        ceiling_range: Some(range),
        // Provisional: the floors are assigned from the evidence later.
        floor_z: range[0] - ROOM_HEIGHT[0],
        floor_source: FloorSource::Inferred,
        floor_range: [range[0] - ROOM_HEIGHT[1], range[1] - ROOM_HEIGHT[0]],
    };
    h.stories.insert(at, story);
    for (k, s) in h.stories.iter_mut().enumerate() {
        s.index = k;
    }
    for c in &mut h.ceilings {
        if c.story >= at {
            c.story += 1;
        }
    }
}

/// Where the next hidden story goes in `h.stories`, and its ceiling's
/// range: under the lowest story, else between the first two stories
/// whose ceilings are too far apart for one story (two rooms' heights
/// and slabs at the least).
fn next_hidden(h: &Horizontal, zs: &[f64], top_of_walls: f64) -> Option<(usize, [f64; 2])> {
    let lowest = h.stories.first().map(|s| s.ceiling_range()[0]);
    let under = zs.partition_point(|z| lowest.is_none_or(|c| *z < c));
    if let Some(range) = hidden_below(&zs[..under], lowest, top_of_walls) {
        return Some((0, range));
    }
    h.stories.windows(2).enumerate().find_map(|(k, pair)| {
        let (below, above) = (pair[0].ceiling_range()[1], pair[1].ceiling_range()[0]);
        if above - below < 2.0 * (ROOM_HEIGHT[0] + SLAB[0]) {
            return None;
        }
        let from = zs.partition_point(|z| *z <= below + SLAB[0]);
        let to = zs.partition_point(|z| *z < above);
        hidden_below(&zs[from..to], Some(above), top_of_walls).map(|range| (k + 1, range))
    })
}

/// The range of a hidden story's ceiling under the story whose ceiling is
/// at least `above` (none: the roof, under `top_of_walls`), from the
/// sorted interior heights `zs`.
fn hidden_below(zs: &[f64], above: Option<f64>, top_of_walls: f64) -> Option<[f64; 2]> {
    let first = *zs.first()?;
    // The story above has its floor no lower than this: returns below it
    // are another story's.
    let (floor_above, ceiling_max) = match above {
        Some(c) => (c - ROOM_HEIGHT[1], c - ROOM_HEIGHT[0] - SLAB[0]),
        None => (f64::INFINITY, top_of_walls - SLAB[0]),
    };
    if zs.partition_point(|z| *z < floor_above - SLAB[0]) < MIN_RETURNS {
        return None;
    }
    let Some(_) = above else {
        // No ceiling seen at all: one story, up to what the roof allows.
        let top = top_of_story(zs);
        return Some([top, ceiling_max.max(top)]);
    };
    // The widest empty band between the returns of the lower story and
    // the floor of the one above: the hidden ceiling, then the slab.
    let bins = ((ceiling_max + SLAB[0] - first) / BIN).ceil().max(0.0) as usize;
    let mut counts = vec![0usize; bins];
    for z in zs {
        let b = ((z - first) / BIN) as usize;
        if b < bins {
            counts[b] += 1;
        }
    }
    let stray = stray_count(&counts, zs.len());
    let mut runs = Vec::new();
    let mut run_start = None;
    // A full bin past the end closes the last empty run.
    for (b, &count) in counts.iter().chain([&usize::MAX]).enumerate() {
        match (count <= stray, run_start) {
            (true, None) => run_start = Some(b),
            (false, Some(s)) => {
                runs.push((s, b));
                run_start = None;
            }
            _ => {}
        }
    }
    // The widest (the first of them) with a story's returns under it, a
    // slab deep: a gap under the windows' sills is none.
    runs.into_iter()
        .filter_map(|(s, e)| {
            let below = zs.partition_point(|z| *z < first + s as f64 * BIN);
            // The ceiling is no lower than the highest return under it.
            let lo = zs[below.checked_sub(1)?];
            let hi = first + e as f64 * BIN;
            (hi - lo >= SLAB[0] && below >= MIN_RETURNS)
                .then(|| (e - s, [lo, (hi - SLAB[0]).min(ceiling_max).max(lo)]))
        })
        .min_by_key(|&(width, _)| std::cmp::Reverse(width))
        .map(|(_, range)| range)
}

/// A bin holding at most this share of the typical bin with returns is
/// empty, as is one holding [`STRAY`] of the `n` returns or two: ghosts
/// and mixed pixels put a few returns anywhere, more in a denser scan.
const STRAY_OF_BIN: f64 = 0.2;

/// How many returns a height bin of `counts` may hold and be empty.
fn stray_count(counts: &[usize], n: usize) -> usize {
    let mut held: Vec<f64> = counts
        .iter()
        .filter(|&&c| c > 0)
        .map(|&c| c as f64)
        .collect();
    let typical = median(&mut held).unwrap_or(0.0);
    ((n as f64 * STRAY) as usize)
        .max(2)
        .max((typical * STRAY_OF_BIN) as usize)
}

/// How high the sorted interior heights `zs` of one story reach: the
/// top of the band they fill without a gap, less its highest thousandth
/// (noise). Beams through the windows meet the walls at every height up
/// to the ceiling; past an empty band a slab deep, fewer than
/// [`MIN_RETURNS`] returns are strays (mirror ghosts of what stands
/// outside, a roof's edge), not the story's.
fn top_of_story(zs: &[f64]) -> f64 {
    let n = zs.len();
    let gap = zs
        .windows(2)
        .enumerate()
        .position(|(i, w)| w[1] - w[0] >= SLAB[0] && n - (i + 1) < MIN_RETURNS);
    let body = &zs[..gap.map_or(n, |i| i + 1)];
    body[body.len() - 1 - body.len() / 1000]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Heights spread evenly over `from..to`, `n` of them.
    fn band(from: f64, to: f64, n: usize) -> Vec<f64> {
        (0..n)
            .map(|k| from + (to - from) * k as f64 / n as f64)
            .collect()
    }

    #[test]
    fn a_story_seen_only_below_its_ceiling_is_found_under_the_one_above() {
        // Ground floor returns up to 2.7 m (its ceiling at 3.2 unseen), the
        // upper story's from 4.2 m, its ceiling seen at 6.9 m.
        let mut zs = band(0.6, 2.7, 3000);
        zs.extend(band(4.2, 6.9, 3000));
        let r = hidden_below(&zs, Some(6.9), 7.3).expect("a story below");
        assert!(r[0] <= 3.2 && 3.2 <= r[1], "{r:?}");
        assert!((r[0] - 2.7).abs() < 0.06, "{r:?}");
    }

    #[test]
    fn a_middle_story_whose_ceiling_no_beam_reached_is_found_between_the_two_seen() {
        // Ceilings seen at 3.0 and 9.46 m; the middle story's returns end
        // at 5.8 m, under lintels that hid its ceiling.
        let h = Horizontal {
            stories: vec![
                PlanStory::seen_ceiling(0, 3.0),
                PlanStory::seen_ceiling(1, 9.46),
            ],
            ..Horizontal::default()
        };
        let mut zs = band(0.5, 2.9, 3000);
        zs.extend(band(3.6, 5.8, 3000));
        zs.extend(band(6.8, 9.4, 3000));
        let (at, range) = next_hidden(&h, &zs, 9.8).expect("a story between");
        assert_eq!(at, 1);
        assert!(
            (range[0] - 5.8).abs() < 0.01 && (range[1] - 6.6).abs() < 0.06,
            "{range:?}"
        );
    }

    #[test]
    fn returns_all_within_the_lowest_story_make_no_story_below() {
        let zs = band(1.0, 6.8, 5000);
        assert_eq!(hidden_below(&zs, Some(6.9), 7.3), None);
    }

    #[test]
    fn without_a_ceiling_in_view_the_story_reaches_at_most_under_the_roof() {
        let zs = band(0.8, 2.6, 2000);
        let r = hidden_below(&zs, None, 4.0).expect("one story");
        assert!(
            (r[0] - 2.6).abs() < 0.01 && (r[1] - 3.8).abs() < 1e-9,
            "{r:?}"
        );
    }

    #[test]
    fn ghosts_above_a_story_with_no_ceiling_in_view_do_not_raise_it() {
        // Mirror ghosts in the windows, 1.3 m over the returns' top.
        let mut zs = band(0.8, 2.9, 7000);
        zs.extend(band(4.18, 4.27, 14));
        let r = hidden_below(&zs, None, 3.24).expect("one story");
        assert!(
            (r[0] - 2.9).abs() < 0.01 && (r[1] - 3.04).abs() < 1e-9,
            "{r:?}"
        );
    }

    #[test]
    fn strays_in_the_slab_or_a_seen_floor_do_not_hide_the_story_under_it() {
        // A ground story seen from its sills (1.5 m) to 2.4 m, its floor
        // seen by the facade, a dozen strays in the slab over its ceiling
        // (2.8 m), the story above from its sills (4.1 m) to 6.4 m.
        let mut zs = band(-0.01, 0.01, 119);
        zs.extend(band(1.5, 2.4, 400));
        zs.extend(band(2.95, 3.24, 12));
        zs.extend(band(4.1, 6.4, 3000));
        let r = hidden_below(&zs, Some(6.42), 6.9).expect("a story below");
        assert!(r[0] <= 2.8 && 2.8 <= r[1], "{r:?}");
        assert!((r[0] - 2.4).abs() < 0.06, "{r:?}");
    }

    #[test]
    fn a_few_stray_returns_make_no_story() {
        let mut zs = band(0.5, 2.0, 150);
        zs.extend(band(4.2, 6.9, 3000));
        zs.sort_unstable_by(f64::total_cmp);
        assert_eq!(hidden_below(&zs, Some(6.9), 7.3), None);
    }
}
