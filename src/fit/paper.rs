//! Johnston & Zakhor's method as written (sections 3 and 4 of the paper),
//! so its results can be reproduced: a horizontal cross-section plane
//! steps down from above the highest point; the ceiling is where a given
//! fraction of the points lies on it; story boundaries are where the count
//! drops to zero and rises again; walls grow from random seeds on the
//! cross-section, swept over integer angles and sized by the 30 % gap rule.
//! Every threshold below is the paper's, named.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg64Mcg;
use serde::Serialize;

use super::FitInput;
use super::line::Line;
use super::plan::{Plan, PlanCeiling, PlanWall, PointCounts};

#[derive(Debug, Clone, Serialize)]
pub struct PaperParams {
    /// How far the cross-section plane moves per step, m.
    pub step: f64,
    /// A point matches a plane within this distance, m.
    pub match_distance: f64,
    /// The ceiling is where this fraction of all points matches the plane.
    pub ceiling_fraction: f64,
    /// After the count drops to zero, a rise to this fraction of all
    /// points marks the ceiling of the next story down.
    pub story_fraction: f64,
    /// Seeding continues while the unmatched points on the cross-section
    /// exceed this fraction of the unmatched points left.
    pub seed_fraction: f64,
    /// Only points within this distance of the seed count for an angle, m.
    pub local_radius: f64,
    /// A seed whose best plane matches fewer points yields no wall.
    pub min_wall_points: usize,
    /// Growing a wall stops at a gap over this fraction of its span.
    pub gap_fraction: f64,
    /// Floor-plan bitmaps: pixels per metre.
    pub gamma: f64,
    /// Walls may miss a story's ceiling by this much in z and still be in
    /// its plan ("more error in the z dimension is allowed"), m.
    pub z_tolerance: f64,
    /// Seeds are drawn from this random stream.
    pub seed: u64,
}

impl Default for PaperParams {
    fn default() -> Self {
        PaperParams {
            step: 0.05,
            match_distance: 0.03,
            ceiling_fraction: 0.01,
            story_fraction: 0.005,
            seed_fraction: 0.001,
            local_radius: 1.0,
            min_wall_points: 50,
            gap_fraction: 0.3,
            gamma: 20.0,
            z_tolerance: 0.3,
            seed: 1,
        }
    }
}

/// Points within `d` of height `z`, by binary search on sorted heights.
fn matched(sorted_z: &[f64], z: f64, d: f64) -> usize {
    let lo = sorted_z.partition_point(|v| *v < z - d);
    let hi = sorted_z.partition_point(|v| *v <= z + d);
    hi - lo
}

/// Section 3.1 and 3.2: story ceilings, highest first.
fn story_ceilings(points: &[[f64; 3]], p: &PaperParams) -> Vec<f64> {
    let mut zs: Vec<f64> = points.iter().map(|q| q[2]).collect();
    zs.sort_by(f64::total_cmp);
    let (Some(&lowest), Some(&highest)) = (zs.first(), zs.last()) else {
        return Vec::new();
    };
    let n = zs.len() as f64;
    let mut out = Vec::new();
    // The plane's heights from above the highest point down to the
    // lowest, counted in whole steps so that the sweep always ends.
    let mut heights = sweep(highest + p.step, lowest, p.step);
    // Find the top ceiling.
    for z in heights.by_ref() {
        if matched(&zs, z, p.match_distance) as f64 >= p.ceiling_fraction * n {
            out.push(z);
            break;
        }
    }
    // Below it: wait for zero, then for the rise.
    let mut seen_zero = false;
    for z in heights {
        let m = matched(&zs, z, p.match_distance);
        if m == 0 {
            seen_zero = true;
        } else if seen_zero && m as f64 >= p.story_fraction * n {
            out.push(z);
            seen_zero = false;
        }
    }
    out
}

/// Heights from `top` down to `lowest` in steps of `step`.
fn sweep(top: f64, lowest: f64, step: f64) -> impl Iterator<Item = f64> {
    let steps = ((top - lowest) / step).floor().max(-1.0) + 1.0;
    (0..steps as u64).map(move |k| top - k as f64 * step)
}

struct PaperWall {
    line: Line,
    u: [f64; 2],
    z: [f64; 2],
    inliers: Vec<u32>,
}

/// The paper's sweep from the top ceiling down: the points not yet
/// matched to a wall, and how they are looked up.
struct Sweep<'a> {
    pts: &'a [[f64; 3]],
    p: &'a PaperParams,
    tree: ImmutableKdTree<f64, 3>,
    used: Vec<bool>,
    unmatched_left: usize,
    /// Point indices by height, and their heights.
    by_z: Vec<u32>,
    sorted_z: Vec<f64>,
    /// Cosine and sine of the integer angles 0..179.
    trig: Vec<(f64, f64)>,
}

impl<'a> Sweep<'a> {
    fn new(pts: &'a [[f64; 3]], p: &'a PaperParams, tree: ImmutableKdTree<f64, 3>) -> Self {
        let mut by_z: Vec<u32> = (0..pts.len() as u32).collect();
        by_z.sort_by(|a, b| pts[*a as usize][2].total_cmp(&pts[*b as usize][2]));
        let sorted_z = by_z.iter().map(|&i| pts[i as usize][2]).collect();
        let trig = (0..180)
            .map(|d| {
                let r = f64::from(d).to_radians();
                (r.cos(), r.sin())
            })
            .collect();
        Sweep {
            pts,
            p,
            tree,
            used: vec![false; pts.len()],
            unmatched_left: pts.len(),
            by_z,
            sorted_z,
            trig,
        }
    }

    /// Walls seeded on the cross-section at `z`, until too few of its
    /// points are left unmatched or a seed finds no plane.
    fn cross_section(&mut self, z: f64, rng: &mut Pcg64Mcg, walls: &mut Vec<PaperWall>) {
        loop {
            let section = self.unmatched_near(z);
            if section.is_empty()
                || (section.len() as f64) <= self.p.seed_fraction * self.unmatched_left as f64
            {
                return;
            }
            let seed = section[rng.random_range(0..section.len())] as usize;
            let Some(line) = self.plane_through(seed) else {
                return;
            };
            match self.grown(seed, line) {
                Some(wall) => {
                    for &i in &wall.inliers {
                        self.used[i as usize] = true;
                    }
                    self.unmatched_left -= wall.inliers.len();
                    walls.push(wall);
                }
                None => {
                    self.used[seed] = true;
                    self.unmatched_left -= 1;
                }
            }
        }
    }

    /// Unmatched points on the cross-section at `z`.
    fn unmatched_near(&self, z: f64) -> Vec<u32> {
        let d = self.p.match_distance;
        let lo = self.sorted_z.partition_point(|v| *v < z - d);
        let hi = self.sorted_z.partition_point(|v| *v <= z + d);
        self.by_z[lo..hi]
            .iter()
            .copied()
            .filter(|&i| !self.used[i as usize])
            .collect()
    }

    /// Of the vertical planes through the seed at integer angles 0..179,
    /// the one matching most unmatched points around it; none when it
    /// matches fewer than a wall needs.
    fn plane_through(&self, seed: usize) -> Option<Line> {
        let (pts, p) = (self.pts, self.p);
        let s = pts[seed];
        let local: Vec<u32> = self
            .tree
            .query(&s)
            .within::<SquaredEuclidean<f64>>(p.local_radius * p.local_radius)
            .unsorted()
            .execute()
            .into_iter()
            .map(|r| r.item)
            .filter(|&i| !self.used[i as usize])
            .collect();
        let (best_deg, best_count) = self
            .trig
            .iter()
            .enumerate()
            .map(|(deg, (c, si))| {
                let count = local
                    .iter()
                    .filter(|&&i| {
                        let q = pts[i as usize];
                        ((q[0] - s[0]) * c + (q[1] - s[1]) * si).abs() <= p.match_distance
                    })
                    .count();
                (deg, count)
            })
            .max_by_key(|(deg, count)| (*count, std::cmp::Reverse(*deg)))
            .unwrap_or((0, 0));
        if best_count < p.min_wall_points {
            return None;
        }
        let (c, si) = self.trig[best_deg];
        Some(Line {
            n: [c, si],
            d: c * s[0] + si * s[1],
        })
    }

    /// Sizing: every unmatched point near the infinite plane, sorted along
    /// it, grown from the seed while gaps stay under `gap_fraction` of the
    /// span between the first and the last; none when too few.
    fn grown(&self, seed: usize, line: Line) -> Option<PaperWall> {
        let (pts, p) = (self.pts, self.p);
        let xy = |i: u32| [pts[i as usize][0], pts[i as usize][1]];
        let mut along: Vec<(f64, u32)> = (0..pts.len() as u32)
            .filter(|&i| !self.used[i as usize] && line.dist(xy(i)).abs() <= p.match_distance)
            .map(|i| (line.u(xy(i)), i))
            .collect();
        along.sort_by(|a, b| a.0.total_cmp(&b.0));
        let span = along.last().map_or(0.0, |l| l.0) - along.first().map_or(0.0, |f| f.0);
        let max_gap = p.gap_fraction * span;
        let su = line.u(xy(seed as u32));
        let at = along
            .partition_point(|a| a.0 < su)
            .min(along.len().saturating_sub(1));
        let (mut a, mut b) = (at, at);
        while a > 0 && along[a].0 - along[a - 1].0 <= max_gap {
            a -= 1;
        }
        while b + 1 < along.len() && along[b + 1].0 - along[b].0 <= max_gap {
            b += 1;
        }
        let members: Vec<u32> = along[a..=b].iter().map(|x| x.1).collect();
        if members.len() < p.min_wall_points {
            return None;
        }
        let z = members
            .iter()
            .map(|&i| pts[i as usize][2])
            .fold([f64::INFINITY, f64::NEG_INFINITY], |r, v| {
                [r[0].min(v), r[1].max(v)]
            });
        Some(PaperWall {
            line,
            u: [along[a].0, along[b].0],
            z,
            inliers: members,
        })
    }
}

pub fn fit(input: &FitInput, p: &PaperParams) -> Plan {
    let pts = &input.points;
    let ceilings = story_ceilings(pts, p);
    let mut rng = Pcg64Mcg::seed_from_u64(p.seed);
    let mut walls: Vec<PaperWall> = Vec::new();
    let mut used = vec![false; pts.len()];
    if let Ok(tree) = ImmutableKdTree::new_from_slice(pts) {
        let mut down = Sweep::new(pts, p, tree);
        let lowest = down.sorted_z.first().copied().unwrap_or(0.0);
        let top = ceilings.first().copied().unwrap_or(lowest);
        for z in sweep(top, lowest, p.step) {
            down.cross_section(z, &mut rng, &mut walls);
        }
        used = down.used;
    }
    let mut stories_z = ceilings.clone();
    stories_z.sort_by(f64::total_cmp);
    let on_ceiling = |q: &[f64; 3]| {
        stories_z
            .iter()
            .any(|c| (q[2] - c).abs() <= p.match_distance)
    };
    let explained = (0..pts.len())
        .filter(|&i| used[i] || on_ceiling(&pts[i]))
        .count() as u64;
    let plan_walls = walls
        .iter()
        .enumerate()
        .map(|(id, w)| plan_wall(pts, p, &stories_z, id, w))
        .collect();
    Plan {
        method: "paper".into(),
        parameters: serde_json::to_value(p).unwrap_or_default(),
        // The paper finds no floors: each is inferred from the priors.
        stories: super::floors::inferred_from_ceilings(&stories_z),
        walls: plan_walls,
        ceilings: stories_z
            .iter()
            .enumerate()
            .map(|(k, c)| ceiling(pts, p, k, *c))
            .collect(),
        points: PointCounts {
            total: pts.len() as u64,
            explained,
            outliers: 0,
        },
        setups: super::plan_setups(&input.setups),
        extent: super::extent_of(input),
        rooms: Vec::new(),
    }
}

/// Wall `id` of the plan: on the stories whose ceilings its heights reach.
fn plan_wall(
    pts: &[[f64; 3]],
    p: &PaperParams,
    stories_z: &[f64],
    id: usize,
    w: &PaperWall,
) -> PlanWall {
    let xy = |i: &u32| [pts[*i as usize][0], pts[*i as usize][1]];
    let ss: f64 = w.inliers.iter().map(|i| w.line.dist(xy(i)).powi(2)).sum();
    PlanWall {
        id: id as u32,
        stories: stories_z
            .iter()
            .enumerate()
            .filter(|(_, c)| **c >= w.z[0] - p.z_tolerance && **c <= w.z[1] + p.z_tolerance)
            .map(|(k, _)| k)
            .collect(),
        start: w.line.at(w.u[0]),
        end: w.line.at(w.u[1]),
        z_min: w.z[0],
        z_max: w.z[1],
        normal: w.line.n,
        inliers: w.inliers.len() as u64,
        rms: (ss / w.inliers.len().max(1) as f64).sqrt(),
        openings: Vec::new(),
        unseen: Vec::new(),
        thickness: None,
        reach: Vec::new(),
    }
}

/// Story `k`'s ceiling at `z`: the points on it and their plan extent.
fn ceiling(pts: &[[f64; 3]], p: &PaperParams, k: usize, z: f64) -> PlanCeiling {
    let on: Vec<&[f64; 3]> = pts
        .iter()
        .filter(|q| (q[2] - z).abs() <= p.match_distance)
        .collect();
    let mut bbox = [
        f64::INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NEG_INFINITY,
    ];
    for q in &on {
        bbox = [
            bbox[0].min(q[0]),
            bbox[1].min(q[1]),
            bbox[2].max(q[0]),
            bbox[3].max(q[1]),
        ];
    }
    PlanCeiling {
        story: k,
        z,
        inliers: on.len() as u64,
        bbox,
    }
}
