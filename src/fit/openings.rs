//! What the beams say about walls: a beam that ends behind a wall passed
//! through it, so it marks an opening there and its point as interior.
//! Openings are the connected open cells of a wall's (u, z) grid; the
//! points explained are wall inliers, reveals of openings, and points on
//! ceilings and floors.

#[cfg(test)]
use super::line::Line;
use super::plan::{Opening, OpeningKind};
use super::stories::Horizontal;
use super::walls::Wall;
use super::{FitInput, Params};

/// Cell of a wall's (u, z) opening grid.
const GRID: f64 = 0.1;
/// Openings smaller than this (either way) are noise.
const MIN_OPENING: f64 = 0.3;
/// Reveals reach this deep behind a wall's face.
const REVEAL_DEPTH: f64 = 0.6;
/// Directions tried when asking whether a scanner stands inside walls.
const ENCLOSURE_RAYS: usize = 72;

pub struct Crossing {
    pub wall: u32,
    pub u: f64,
    pub z: f64,
}

pub struct Beams {
    /// The beam of point i crossed a wall, or its scanner stood inside walls.
    pub interior: Vec<bool>,
    /// Point i lies just behind a wall it was seen through: a reveal
    /// (jamb, sill, head), not a ceiling or floor.
    pub in_reveal: Vec<bool>,
    /// Where beams crossed walls (sampled for large scans).
    pub crossings: Vec<Crossing>,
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
fn enclosed(walls: &[Wall], s: [f64; 3]) -> bool {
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

pub fn beams(input: &FitInput, params: &Params, walls: &[Wall], max_samples: usize) -> Beams {
    let band = 3.0 * params.noise;
    let inside: Vec<bool> = input.setups.iter().map(|s| enclosed(walls, *s)).collect();
    tracing::debug!("setups inside walls: {inside:?}");
    let stride = input.points.len().div_ceil(max_samples.max(1)).max(1);
    let mut interior = vec![false; input.points.len()];
    let mut in_reveal = vec![false; input.points.len()];
    let mut crossings = Vec::new();
    for (i, p) in input.points.iter().enumerate() {
        let si = input.setup_of[i] as usize;
        let s = input.setups[si];
        interior[i] = inside[si];
        for (k, w) in walls.iter().enumerate() {
            let (ds, dp) = (w.line.dist([s[0], s[1]]), w.line.dist([p[0], p[1]]));
            // Only beams that end beyond the wall, on the far side.
            if ds.signum() == dp.signum() || dp.abs() <= band {
                continue;
            }
            let t = ds / (ds - dp);
            let c = [s[0] + t * (p[0] - s[0]), s[1] + t * (p[1] - s[1])];
            let u = w.line.u(c);
            let z = s[2] + t * (p[2] - s[2]);
            if u < w.u[0] || u > w.u[1] || z < w.z_min() || z > w.z_max() {
                continue;
            }
            interior[i] = true;
            in_reveal[i] |= dp.abs() <= REVEAL_DEPTH;
            if max_samples > 0 && i % stride == 0 {
                crossings.push(Crossing {
                    wall: k as u32,
                    u,
                    z,
                });
            }
        }
    }
    Beams {
        interior,
        in_reveal,
        crossings,
    }
}

/// Openings of each wall from the beams that crossed it.
pub fn attach(walls: &mut [Wall], beams: &Beams, h: &Horizontal) {
    let mut grids: Vec<Vec<bool>> = Vec::with_capacity(walls.len());
    let dims: Vec<(usize, usize)> = walls
        .iter()
        .map(|w| {
            (
                ((w.length() / GRID).ceil() as usize).max(1),
                (((w.z_max() - w.z_min()) / GRID).ceil() as usize).max(1),
            )
        })
        .collect();
    for &(nu, nz) in &dims {
        grids.push(vec![false; nu * nz]);
    }
    for c in &beams.crossings {
        let w = &walls[c.wall as usize];
        let (nu, nz) = dims[c.wall as usize];
        let iu = (((c.u - w.u[0]) / GRID) as usize).min(nu - 1);
        let iz = (((c.z - w.z_min()) / GRID) as usize).min(nz - 1);
        grids[c.wall as usize][iz * nu + iu] = true;
    }
    let floors: Vec<f64> = h.stories.iter().map(|s| s.floor_range[1]).collect();
    for (k, w) in walls.iter_mut().enumerate() {
        let (nu, nz) = dims[k];
        w.openings = components(&grids[k], nu, nz)
            .into_iter()
            .filter_map(|(u0, u1, z0, z1)| {
                let (ua, ub) = (w.u[0] + u0 as f64 * GRID, w.u[0] + (u1 + 1) as f64 * GRID);
                let (za, zb) = (
                    w.z_min() + z0 as f64 * GRID,
                    w.z_min() + (z1 + 1) as f64 * GRID,
                );
                if ub - ua < MIN_OPENING || zb - za < MIN_OPENING {
                    return None;
                }
                let at_floor =
                    floors.iter().any(|f| (za - f).abs() <= 0.2) || za - w.z_min() <= 0.15;
                Some(Opening {
                    kind: if at_floor {
                        OpeningKind::Door
                    } else {
                        OpeningKind::Window
                    },
                    u_start: ua - w.u[0],
                    u_end: ub.min(w.u[1]) - w.u[0],
                    start: w.line.at(ua),
                    end: w.line.at(ub.min(w.u[1])),
                    z_min: za,
                    z_max: zb,
                })
            })
            .collect();
    }
}

/// Bounding boxes of 4-connected components of set cells.
fn components(grid: &[bool], nu: usize, nz: usize) -> Vec<(usize, usize, usize, usize)> {
    let mut seen = vec![false; grid.len()];
    let mut out = Vec::new();
    for start in 0..grid.len() {
        if !grid[start] || seen[start] {
            continue;
        }
        let mut stack = vec![start];
        seen[start] = true;
        let (mut u0, mut u1, mut z0, mut z1) = (usize::MAX, 0, usize::MAX, 0);
        while let Some(c) = stack.pop() {
            let (u, z) = (c % nu, c / nu);
            u0 = u0.min(u);
            u1 = u1.max(u);
            z0 = z0.min(z);
            z1 = z1.max(z);
            let mut push = |n: usize| {
                if grid[n] && !seen[n] {
                    seen[n] = true;
                    stack.push(n);
                }
            };
            if u > 0 {
                push(c - 1);
            }
            if u + 1 < nu {
                push(c + 1);
            }
            if z > 0 {
                push(c - nu);
            }
            if z + 1 < nz {
                push(c + nu);
            }
        }
        out.push((u0, u1, z0, z1));
    }
    out
}

/// Points assigned to a wall, to an opening's reveals, or to a ceiling or
/// floor plane.
pub fn explained(input: &FitInput, params: &Params, walls: &[Wall], h: &Horizontal) -> u64 {
    let band = 3.0 * params.noise;
    let mut hit = vec![false; input.points.len()];
    for w in walls {
        for &i in &w.inliers {
            hit[i as usize] = true;
        }
    }
    for (i, p) in input.points.iter().enumerate() {
        if hit[i] {
            continue;
        }
        if h.planes.iter().any(|z| (p[2] - z).abs() <= band) {
            hit[i] = true;
            continue;
        }
        // Reveals lie behind the face, away from the observers the normal
        // points to, within the opening's span.
        hit[i] = walls.iter().any(|w| {
            let depth = -w.line.dist([p[0], p[1]]);
            if !(-band..=REVEAL_DEPTH).contains(&depth) {
                return false;
            }
            let u = w.line.u([p[0], p[1]]) - w.u[0];
            w.openings.iter().any(|o| {
                u >= o.u_start - 0.05
                    && u <= o.u_end + 0.05
                    && p[2] >= o.z_min - 0.05
                    && p[2] <= o.z_max + 0.05
            })
        });
    }
    hit.iter().filter(|h| **h).count() as u64
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(a: [f64; 2], b: [f64; 2]) -> Wall {
        let line = Line::fit([a, b].into_iter(), &Line::from_angle(0.0, 0.0))
            .unwrap()
            .0;
        let (ua, ub) = (line.u(a), line.u(b));
        Wall {
            line,
            u: [ua.min(ub), ua.max(ub)],
            runs: vec![[0.0, 3.0]],
            inliers: Vec::new(),
            rms: 0.0,
            stories: Vec::new(),
            openings: Vec::new(),
            unseen: Vec::new(),
        }
    }

    #[test]
    fn a_scanner_inside_a_room_with_a_door_is_enclosed_one_outside_is_not() {
        let room = [
            wall([-3.0, -2.0], [8.0, -2.0]),
            wall([8.0, -2.0], [8.0, 3.0]),
            wall([8.0, 3.0], [1.0, 3.0]),
            wall([-1.0, 3.0], [-3.0, 3.0]),
            wall([-3.0, 3.0], [-3.0, -2.0]),
        ];
        assert!(enclosed(&room, [0.0, 0.0, 0.0]));
        assert!(!enclosed(&room, [2.0, -10.0, 1.6]));
    }
}
