//! Openings just past a wall's fitted end. A partition seen through a
//! window is often fitted up to the near jamb of its door: the face ends
//! there, and the beams through the door cross its line beyond the end,
//! where [`super::beams`] does not look. Between such an end and the
//! wall its line runs into, beams across the line show an opening in it;
//! the wall is taken on over the opening. A wall whose line runs into no
//! wall nearby may end free in a room, so it gets none.

use rayon::prelude::*;

use super::beams::{BEAM_CHUNK, crossed_over};
use super::patches::patches;
use super::{Beams, Crossing, MIN_OPENING, SLIT, opening};
use crate::fit::FitInput;
use crate::fit::walls::Wall;

/// The wall a line runs into stands at most this far past its end,
/// metres: a door's width (0.8 to 1.0 m) and the wall beside it.
const REACH: f64 = 2.5;
/// A wall may be fitted this much short of its true end, metres: the
/// line it runs into meets its segment this far past its ends.
const SHORT: f64 = 0.5;
/// Walls whose directions differ by less than this sine do not meet.
const MIN_SINE: f64 = 0.5;
/// A patch that reaches this near a wall's top, metres, has no head: it
/// is where the wall ends, not a door or window in it.
const HEADLESS: f64 = 0.2;

/// A stretch of a wall's line past one of its ends, up to the wall that
/// line runs into.
struct Reach {
    wall: usize,
    /// Along the wall's line, as the wall's `u`.
    u: [f64; 2],
}

/// Openings past the ends of the walls that are not `facades` (a
/// facade's line runs on outside past the building's corner), the walls
/// taken on over them. Returns the crossings of those openings, for the
/// unseen stretches ([`crate::fit::gaps::mark_unseen`]).
pub fn attach(
    input: &FitInput,
    walls: &mut [Wall],
    beams: &Beams,
    facades: &[bool],
    max_samples: usize,
) -> Vec<Crossing> {
    let reaches = reaches(walls, facades, beams.band);
    if reaches.is_empty() {
        return Vec::new();
    }
    let crossings = crossings(input, walls, &reaches, beams, max_samples);
    let mut kept = Vec::new();
    for (r, crossings) in reaches.iter().zip(crossings) {
        let w = &mut walls[r.wall];
        let refs: Vec<&Crossing> = crossings.iter().collect();
        let found = opening_in_line(w, r.u, &refs);
        tracing::debug!(
            "past an end of wall {} over u {:.2} to {:.2}: {} crossings, opening {found:?}",
            r.wall,
            r.u[0],
            r.u[1],
            refs.len()
        );
        let Some(e) = found else {
            continue;
        };
        take_on(w, e);
        kept.extend(crossings.into_iter().filter(|c| c.u >= e[0] && c.u <= e[1]));
    }
    kept
}

/// The stretches past the ends of the walls not `facades`, up to the
/// nearest wall their line runs into (its segment, [`SHORT`] longer each
/// way, at a sine of [`MIN_SINE`] or more, over shared heights), where
/// that lies within [`REACH`]: the nearer `band` of it left out.
fn reaches(walls: &[Wall], facades: &[bool], band: f64) -> Vec<Reach> {
    let mut out = Vec::new();
    for (k, w) in walls.iter().enumerate() {
        if facades[k] {
            continue;
        }
        for end in 0..2 {
            let from = w.line.at(w.u[end]);
            let out_dir = {
                let d = w.line.dir();
                let s = if end == 1 { 1.0 } else { -1.0 };
                [s * d[0], s * d[1]]
            };
            let nearest = walls
                .iter()
                .enumerate()
                .filter(|&(j, v)| j != k && v.z_min() < w.z_max() && v.z_max() > w.z_min())
                .filter_map(|(_, v)| {
                    let cos = v.line.n[0] * out_dir[0] + v.line.n[1] * out_dir[1];
                    if cos.abs() < MIN_SINE {
                        return None;
                    }
                    let t = -v.line.dist(from) / cos;
                    let at = v
                        .line
                        .u([from[0] + t * out_dir[0], from[1] + t * out_dir[1]]);
                    (t > 0.0 && at >= v.u[0] - SHORT && at <= v.u[1] + SHORT).then_some(t)
                })
                .min_by(f64::total_cmp);
            let Some(t) = nearest.filter(|&t| t <= REACH && t - band >= MIN_OPENING) else {
                continue;
            };
            let u = if end == 1 {
                [w.u[1], w.u[1] + t - band]
            } else {
                [w.u[0] - t + band, w.u[0]]
            };
            out.push(Reach { wall: k, u });
        }
    }
    out
}

/// The beams that cross each reach's stretch within its wall's heights
/// and end past its noise on the far side: points whose beams crossed no
/// wall came in through none, so only `beams.interior` ones are tried.
/// Sampled as [`super::beams`] samples, in point order.
fn crossings(
    input: &FitInput,
    walls: &[Wall],
    reaches: &[Reach],
    beams: &Beams,
    max_samples: usize,
) -> Vec<Vec<Crossing>> {
    let stride = input.points.len().div_ceil(max_samples.max(1)).max(1);
    let found: Vec<(usize, Crossing)> = (0..input.points.len().div_ceil(BEAM_CHUNK))
        .into_par_iter()
        .flat_map_iter(|c| {
            let mut found = Vec::new();
            let end = ((c + 1) * BEAM_CHUNK).min(input.points.len());
            // Every stride-th point of the scan, as `beams` takes them.
            for i in ((c * BEAM_CHUNK).next_multiple_of(stride)..end).step_by(stride) {
                if !beams.interior[i] {
                    continue;
                }
                let (s, p) = (input.setups[input.setup_of[i] as usize], input.points[i]);
                for (k, r) in reaches.iter().enumerate() {
                    if let Some(x) = crossing(&walls[r.wall], r, s, p, beams.band) {
                        found.push((k, x));
                    }
                }
            }
            found
        })
        .collect();
    let mut out: Vec<Vec<Crossing>> = reaches.iter().map(|_| Vec::new()).collect();
    for (k, x) in found {
        out[k].push(x);
    }
    out
}

/// Where the beam from `s` to `p` crosses reach `r` of wall `w`, ending
/// more than twice `band` beyond it: the wall's own face seen past its
/// fitted end lies nearer, where the line's angle error has moved it
/// (a tenth of a degree is 0.4 cm over the reach).
fn crossing(w: &Wall, r: &Reach, s: [f64; 3], p: [f64; 3], band: f64) -> Option<Crossing> {
    let (u, z, depth) = crossed_over(w, r.u, s, p, 2.0 * band)?;
    Some(Crossing {
        wall: r.wall as u32,
        u,
        z,
        depth: depth as f32,
        end_z: p[2] as f32,
    })
}

/// The opening in `w`'s line over `u` past one of its ends that
/// `crossings` show: the patches a slit's height ([`SLIT`]) or more with
/// a head (the wall over them not crossed: else the wall ends there), as
/// one `[u_min, u_max, z_min, z_max]`. Beams through one door at a slant
/// cross it as stripes farther apart than stripes join, and a reach is
/// too short for two. Where they leave less than [`MIN_OPENING`] on
/// either side of them uncrossed, no wall need stand there: the wall
/// ends at a corner, and the space runs on to the wall its line meets.
fn opening_in_line(w: &Wall, u: [f64; 2], crossings: &[&Crossing]) -> Option<[f64; 4]> {
    let headed = |e: &[f64; 4]| {
        let top = w
            .runs
            .iter()
            .find(|h| e[3] >= h[0] && e[3] <= h[1])
            .map_or(w.z_max(), |h| h[1]);
        e[3] <= top - HEADLESS
    };
    patches(w, u, crossings)
        .into_iter()
        .map(|p| p.extent)
        .filter(|e| e[3] - e[2] >= SLIT && headed(e))
        .reduce(|a, b| {
            [
                a[0].min(b[0]),
                a[1].max(b[1]),
                a[2].min(b[2]),
                a[3].max(b[3]),
            ]
        })
        .filter(|e| (e[0] - u[0]).max(u[1] - e[1]) >= MIN_OPENING)
}

/// Wall `w` taken on over the opening `e` past one of its ends, with
/// the opening there (nothing of its sill or head seen); its openings'
/// `u` kept where they were.
fn take_on(w: &mut Wall, e: [f64; 4]) {
    if e[0] < w.u[0] {
        let by = w.u[0] - e[0];
        w.u[0] = e[0];
        for o in &mut w.openings {
            o.u_start += by;
            o.u_end += by;
        }
    }
    w.u[1] = w.u[1].max(e[1]);
    w.openings.push(opening(e, w, None));
    w.openings.sort_by(|a, b| a.u_start.total_cmp(&b.u_start));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A partition along y = 0 fitted from x 0 to 3 (3 m high), with a
    /// wall across its line at x 5 when `meets`; the beams of a scanner in
    /// front cross the line over `u` (x) and `z`, and end 2 m behind it.
    /// Returns the partition after [`attach`].
    fn past_the_end(u: [f64; 2], z: [f64; 2], meets: bool) -> Wall {
        let s = [4.0, -10.0, 1.5];
        let mut input = FitInput::default();
        input.setups.push(s);
        let (nu, nz) = (
            ((u[1] - u[0]) / 0.1).round() as usize,
            ((z[1] - z[0]) / 0.08).round() as usize,
        );
        for i in 0..=nu {
            for k in 0..=nz {
                let c = [u[0] + 0.1 * i as f64, 0.0, z[0] + 0.08 * k as f64];
                input
                    .points
                    .push([0, 1, 2].map(|j| s[j] + 1.2 * (c[j] - s[j])));
            }
        }
        input.setup_of = vec![0; input.points.len()];
        let mut walls = vec![Wall::between([0.0, 0.0], [3.0, 0.0])];
        if meets {
            walls.push(Wall::between([5.0, -3.0], [5.0, 3.0]));
        }
        let beams = Beams {
            interior: vec![true; input.points.len()],
            in_reveal: Vec::new(),
            crossings: Vec::new(),
            band: 0.03,
        };
        let facades = vec![false; walls.len()];
        attach(&input, &mut walls, &beams, &facades, 1 << 20);
        walls.swap_remove(0)
    }

    /// The x of a point on y = 0.
    fn x(p: [f64; 2]) -> f64 {
        assert!(p[1].abs() < 1e-9, "{p:?}");
        p[0]
    }

    #[test]
    fn a_door_just_past_a_partitions_fitted_end_is_an_opening_the_wall_runs_over() {
        let w = past_the_end([3.5, 4.4], [0.0, 2.08], true);
        let ends = [x(w.line.at(w.u[0])), x(w.line.at(w.u[1]))];
        assert!(
            (ends[0].min(ends[1])).abs() < 1e-6 && (ends[0].max(ends[1]) - 4.4).abs() < 1e-6,
            "{ends:?}"
        );
        let [o] = w.openings.as_slice() else {
            panic!("{:?}", w.openings);
        };
        let span = [x(o.start).min(x(o.end)), x(o.start).max(x(o.end))];
        assert!(
            (span[0] - 3.5).abs() < 1e-6 && (span[1] - 4.4).abs() < 1e-6,
            "{span:?}"
        );
        assert!((o.u_end - o.u_start - 0.9).abs() < 1e-6);
        assert!((w.line.at(w.u[0] + o.u_start)[0] - o.start[0]).abs() < 1e-6);
        assert!(!o.bottom_seen && !o.head_seen);
    }

    #[test]
    fn past_an_end_beams_show_no_opening_where_the_wall_may_simply_end() {
        // No wall across the line: the partition may end free in a room.
        assert!(
            past_the_end([3.5, 4.4], [0.0, 2.08], false)
                .openings
                .is_empty()
        );
        // Crossed up to the wall's top: no head over it.
        assert!(
            past_the_end([3.5, 4.4], [0.0, 2.96], true)
                .openings
                .is_empty()
        );
        // Crossed from the end to the wall across: nowhere for a wall.
        assert!(
            past_the_end([3.1, 4.9], [0.0, 2.08], true)
                .openings
                .is_empty()
        );
        // Beams between furniture, less than a slit's height.
        assert!(
            past_the_end([3.5, 4.4], [0.5, 1.3], true)
                .openings
                .is_empty()
        );
    }
}
