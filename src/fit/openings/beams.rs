//! Where beams crossed walls: a beam whose return lies beyond a wall on
//! its far side passed through it, so its point is interior and the
//! crossing marks an opening; a scanner that walls surround stands inside.

use rayon::prelude::*;

use crate::fit::walls::Wall;
use crate::fit::{FitInput, Params};

/// Reveals reach this deep behind a wall's face.
pub(super) const REVEAL_DEPTH: f64 = 0.6;
/// Directions tried when asking whether a scanner stands inside walls.
const ENCLOSURE_RAYS: usize = 72;

pub struct Crossing {
    pub wall: u32,
    pub u: f64,
    pub z: f64,
    /// How far behind the wall the beam's return lies.
    pub depth: f32,
    /// The return's own height: on a head's soffit or a sill's top,
    /// where the beam ended in the reveal, the opening's edge.
    pub end_z: f32,
}

pub struct Beams {
    /// The beam of point i crossed a wall, or its scanner stood inside walls.
    pub interior: Vec<bool>,
    /// Point i lies just behind a wall it was seen through: a reveal
    /// (jamb, sill, head), not a ceiling or floor.
    pub in_reveal: Vec<bool>,
    /// Where beams crossed walls (sampled for large scans).
    pub crossings: Vec<Crossing>,
    /// A return this far behind a wall is past it (3 sigma of the noise).
    pub band: f64,
}

impl Beams {
    /// The crossings of each of `walls` walls.
    pub fn by_wall(&self, walls: usize) -> Vec<Vec<&Crossing>> {
        let mut out: Vec<Vec<&Crossing>> = vec![Vec::new(); walls];
        for c in &self.crossings {
            out[c.wall as usize].push(c);
        }
        out
    }

    /// `interior`, less the points of walls seen directly (most of their
    /// points' beams crossed no wall): a facade is not inside, not even
    /// where the beams to it crossed something in front or grazed past
    /// the end of another wall's line.
    pub fn inside_but_direct(&self, walls: &[Wall]) -> Vec<bool> {
        let mut inside = self.interior.clone();
        for w in walls {
            let through = w
                .inliers
                .iter()
                .filter(|&&i| self.interior[i as usize])
                .count();
            if 2 * through < w.inliers.len() {
                for &i in &w.inliers {
                    inside[i as usize] = false;
                }
            }
        }
        inside
    }
}

/// A wall's segment crossed by the 2D ray from `s` along `d` (unit):
/// distance to the crossing.
fn ray_hits(w: &Wall, s: [f64; 2], d: [f64; 2]) -> Option<f64> {
    let denom = w.line.n[0] * d[0] + w.line.n[1] * d[1];
    if denom.abs() < 1e-12 {
        return None;
    }
    let t = -w.line.dist(s) / denom;
    let u = w.line.u([s[0] + t * d[0], s[1] + t * d[1]]);
    (t > 0.0 && u >= w.u[0] && u <= w.u[1]).then_some(t)
}

/// A scanner stands inside when walls surround it over two thirds of the
/// directions (doors, windows and unseen stretches leave the rest); one
/// outside has a building in front of it, over half of them at most.
pub(in crate::fit) fn enclosed(walls: &[Wall], s: [f64; 3]) -> bool {
    let surrounded = (0..ENCLOSURE_RAYS)
        .filter(|k| {
            let a = std::f64::consts::TAU * *k as f64 / ENCLOSURE_RAYS as f64;
            walls
                .iter()
                .any(|w| ray_hits(w, [s[0], s[1]], [a.cos(), a.sin()]).is_some_and(|t| t < 60.0))
        })
        .count();
    3 * surrounded >= 2 * ENCLOSURE_RAYS
}

/// Points per parallel task of [`beams`].
pub(super) const BEAM_CHUNK: usize = 1 << 15;

/// Where the beam from `s` to `p` passes through `w`, if it ends beyond
/// the wall on its far side: `(u, z, depth of p behind the wall)`.
fn crossed(w: &Wall, s: [f64; 3], p: [f64; 3], band: f64) -> Option<(f64, f64, f64)> {
    crossed_over(w, w.u, s, p, band)
}

/// [`crossed`] over `u` along `w`'s line (its own, or past an end).
pub(super) fn crossed_over(
    w: &Wall,
    u: [f64; 2],
    s: [f64; 3],
    p: [f64; 3],
    band: f64,
) -> Option<(f64, f64, f64)> {
    let (ds, dp) = (w.line.dist([s[0], s[1]]), w.line.dist([p[0], p[1]]));
    if ds.signum() == dp.signum() || dp.abs() <= band {
        return None;
    }
    let (_, at, z) = w.meets(s, p)?;
    // Within one of the wall's height runs: a beam through the gap between
    // two runs (a slab, or between a car and a crown joined on one line)
    // did not pass through the wall.
    let through = at >= u[0] && at <= u[1] && w.runs.iter().any(|r| z >= r[0] && z <= r[1]);
    through.then_some((at, z, dp.abs()))
}

/// The beams through `walls`. With `among`, only the points it marks are
/// looked at (the rest crossed none of a superset of these walls).
pub fn beams(
    input: &FitInput,
    params: &Params,
    walls: &[Wall],
    max_samples: usize,
    among: Option<&[bool]>,
) -> Beams {
    let band = 3.0 * params.noise;
    let inside: Vec<bool> = input.setups.iter().map(|s| enclosed(walls, *s)).collect();
    tracing::debug!("setups inside walls: {inside:?}");
    let stride = input.points.len().div_ceil(max_samples.max(1)).max(1);
    let mut interior = vec![false; input.points.len()];
    let mut in_reveal = vec![false; input.points.len()];
    // Chunks of points on every core; crossings come back in point order,
    // so the result does not depend on the number of threads.
    let crossings: Vec<Crossing> = interior
        .par_chunks_mut(BEAM_CHUNK)
        .zip(in_reveal.par_chunks_mut(BEAM_CHUNK))
        .enumerate()
        .flat_map_iter(|(c, (interior, in_reveal))| {
            let mut crossings = Vec::new();
            for (j, (interior, in_reveal)) in interior.iter_mut().zip(in_reveal).enumerate() {
                let i = c * BEAM_CHUNK + j;
                let si = input.setup_of[i] as usize;
                *interior = inside[si];
                if among.is_some_and(|a| !a[i]) {
                    continue;
                }
                let (s, p) = (input.setups[si], input.points[i]);
                for (k, w) in walls.iter().enumerate() {
                    let Some((u, z, depth)) = crossed(w, s, p, band) else {
                        continue;
                    };
                    *interior = true;
                    *in_reveal |= depth <= REVEAL_DEPTH;
                    if max_samples > 0 && i.is_multiple_of(stride) {
                        crossings.push(Crossing {
                            wall: k as u32,
                            u,
                            z,
                            depth: depth as f32,
                            end_z: p[2] as f32,
                        });
                    }
                }
            }
            crossings
        })
        .collect();
    Beams {
        interior,
        in_reveal,
        crossings,
        band,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_scanner_inside_a_room_with_a_door_is_enclosed_one_outside_is_not() {
        let room = [
            Wall::between([-3.0, -2.0], [8.0, -2.0]),
            Wall::between([8.0, -2.0], [8.0, 3.0]),
            Wall::between([8.0, 3.0], [1.0, 3.0]),
            Wall::between([-1.0, 3.0], [-3.0, 3.0]),
            Wall::between([-3.0, 3.0], [-3.0, -2.0]),
        ];
        assert!(enclosed(&room, [0.0, 0.0, 0.0]));
        assert!(!enclosed(&room, [2.0, -10.0, 1.6]));
    }
}
