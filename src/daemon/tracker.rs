//! Incremental wall updates between full refits. Each wall of the last
//! refit keeps running sums (count, mean, scatter) of its inliers; a new
//! point within its band updates them, its extent and its count, and the
//! wall's line is the total least squares fit of the sums: O(1) per point,
//! no refit. Points near no wall, ceiling or floor are counted as
//! unexplained; enough of them trigger the next full refit (live.rs).
//! Ids stay stable across refits: a refitted wall takes the id of the
//! tracked wall it continues.

use rustc_hash::FxHashMap;

use crate::fit::cells::floor_i32;
use crate::fit::line::Line;
use crate::fit::{FloorSource, Plan, PlanWall};

/// Plan tiles for finding a point's walls, m.
const TILE: f64 = 1.0;
/// How far a wall may grow past its ends per update, m: beyond this a
/// point is left for the next refit to judge (gaps, corners).
const REACH: f64 = 0.5;
/// A refitted wall continues a tracked one within these.
const SAME_ANGLE: f64 = 0.087; // 5°
const SAME_OFFSET: f64 = 0.2;

/// Running sums of points in a wall's local frame (origin `o`), so survey
/// coordinates of 10^6 m lose no precision.
#[derive(Debug, Clone, Copy)]
struct Moments {
    n: f64,
    mx: f64,
    my: f64,
    sxx: f64,
    sxy: f64,
    syy: f64,
}

impl Moments {
    /// A wall as a prior: `n` points spread uniformly along its length,
    /// with its RMS across.
    fn of_wall(line: &Line, length: f64, rms: f64, n: f64) -> Moments {
        let t = line.dir();
        let (along, across) = (length * length / 12.0, rms * rms);
        let nn = line.n;
        Moments {
            n,
            mx: 0.0,
            my: 0.0,
            sxx: n * (along * t[0] * t[0] + across * nn[0] * nn[0]),
            sxy: n * (along * t[0] * t[1] + across * nn[0] * nn[1]),
            syy: n * (along * t[1] * t[1] + across * nn[1] * nn[1]),
        }
    }

    /// Welford's update.
    fn add(&mut self, x: f64, y: f64) {
        self.n += 1.0;
        let (dx, dy) = (x - self.mx, y - self.my);
        self.mx += dx / self.n;
        self.my += dy / self.n;
        self.sxx += dx * (x - self.mx);
        self.sxy += dx * (y - self.my);
        self.syy += dy * (y - self.my);
    }

    /// The normal of least scatter, oriented like `like`.
    fn normal(&self, like: [f64; 2]) -> [f64; 2] {
        let (a, b, c) = (self.sxx, self.sxy, self.syy);
        // Smaller eigenvalue's eigenvector of [[a, b], [b, c]].
        let theta = 0.5 * (2.0 * b).atan2(a - c); // major axis
        let n = [-theta.sin(), theta.cos()];
        if n[0] * like[0] + n[1] * like[1] < 0.0 {
            [-n[0], -n[1]]
        } else {
            n
        }
    }
}

struct Tracked {
    wall: PlanWall,
    origin: [f64; 2],
    m: Moments,
    line: Line,
    /// Extent along the line, relative to `origin`.
    u: [f64; 2],
}

impl Tracked {
    fn new(wall: PlanWall) -> Tracked {
        let origin = [
            (wall.start[0] + wall.end[0]) / 2.0,
            (wall.start[1] + wall.end[1]) / 2.0,
        ];
        let line = Line {
            n: wall.normal,
            d: 0.0,
        };
        let length = (wall.end[0] - wall.start[0]).hypot(wall.end[1] - wall.start[1]);
        let m = Moments::of_wall(&line, length, wall.rms, wall.inliers.max(1) as f64);
        let u = {
            let a = line.u([wall.start[0] - origin[0], wall.start[1] - origin[1]]);
            let b = line.u([wall.end[0] - origin[0], wall.end[1] - origin[1]]);
            [a.min(b), a.max(b)]
        };
        Tracked {
            wall,
            origin,
            m,
            line,
            u,
        }
    }

    /// Takes the point if it lies on the wall; returns whether it did.
    fn offer(&mut self, p: [f64; 3], band: f64) -> bool {
        let q = [p[0] - self.origin[0], p[1] - self.origin[1]];
        let u = self.line.u(q);
        let w = &self.wall;
        if self.line.dist(q).abs() > band
            || u < self.u[0] - REACH
            || u > self.u[1] + REACH
            || p[2] < w.z_min - REACH
            || p[2] > w.z_max + REACH
        {
            return false;
        }
        self.m.add(q[0], q[1]);
        self.u = [self.u[0].min(u), self.u[1].max(u)];
        self.wall.z_min = self.wall.z_min.min(p[2]);
        self.wall.z_max = self.wall.z_max.max(p[2]);
        self.wall.inliers += 1;
        true
    }

    /// The wall as the sums now say.
    fn refreshed(&mut self) -> PlanWall {
        let n = self.m.normal(self.line.n);
        let d = n[0] * self.m.mx + n[1] * self.m.my;
        let old = self.line;
        self.line = Line { n, d };
        // The extent carried onto the new line.
        let ends = [old.at(self.u[0]), old.at(self.u[1])].map(|q| self.line.u(q));
        let [a, b] = ends.map(|u| {
            let p = self.line.at(u);
            [p[0] + self.origin[0], p[1] + self.origin[1]]
        });
        // Keep the wall's own direction from start to end.
        let forward = (b[0] - a[0]) * (self.wall.end[0] - self.wall.start[0])
            + (b[1] - a[1]) * (self.wall.end[1] - self.wall.start[1])
            >= 0.0;
        let (start, end) = if forward { (a, b) } else { (b, a) };
        self.wall.start = start;
        self.wall.end = end;
        self.wall.normal = n;
        self.wall.clone()
    }

    fn tiles(&self) -> Vec<(i32, i32)> {
        let w = &self.wall;
        let (x0, x1) = (w.start[0].min(w.end[0]), w.start[0].max(w.end[0]));
        let (y0, y1) = (w.start[1].min(w.end[1]), w.start[1].max(w.end[1]));
        let tile = |v: f64| floor_i32(v / TILE);
        let mut out = Vec::new();
        for i in tile(x0 - REACH - TILE)..=tile(x1 + REACH + TILE) {
            for j in tile(y0 - REACH - TILE)..=tile(y1 + REACH + TILE) {
                out.push((i, j));
            }
        }
        out
    }
}

/// The walls between refits, and what the points since have done to them.
#[derive(Default)]
pub struct Tracker {
    walls: Vec<Tracked>,
    tiles: FxHashMap<(i32, i32), Vec<u32>>,
    /// Horizontal surfaces of the last refit: (z, band).
    levels: Vec<f64>,
    band: f64,
    next_id: u32,
    /// Points offered since the last refit, and those near nothing known.
    pub offered: u64,
    pub unexplained: u64,
    pub explained: u64,
}

impl Tracker {
    /// Takes a refitted plan's walls, giving each the id of the tracked
    /// wall it continues, or a new one. Returns the plan with those ids.
    pub fn reset(&mut self, mut plan: Plan) -> Plan {
        let mut taken = vec![false; self.walls.len()];
        let mut renamed = rustc_hash::FxHashMap::default();
        for w in &mut plan.walls {
            let fitted = w.id;
            let line = Line {
                n: w.normal,
                d: w.normal[0] * w.start[0] + w.normal[1] * w.start[1],
            };
            let best = self
                .walls
                .iter()
                .enumerate()
                .filter(|(k, t)| !taken[*k] && continues(&t.wall, w, &line))
                .max_by(|a, b| {
                    overlap(&a.1.wall, w, &line).total_cmp(&overlap(&b.1.wall, w, &line))
                })
                .map(|(k, _)| k);
            w.id = match best {
                Some(k) => {
                    taken[k] = true;
                    self.walls[k].wall.id
                }
                None => {
                    self.next_id += 1;
                    self.next_id - 1
                }
            };
            renamed.insert(fitted, w.id);
        }
        // What names walls by id names them by their new ids.
        let rename = |id: &mut Option<u32>| *id = id.and_then(|i| renamed.get(&i).copied());
        for w in &mut plan.walls {
            if let Some(t) = &mut w.thickness {
                rename(&mut t.other_face);
            }
        }
        for e in plan.rooms.iter_mut().flat_map(|r| r.edges.iter_mut()) {
            rename(&mut e.wall);
        }
        let noise = plan
            .parameters
            .get("noise")
            .and_then(|v| v.as_f64())
            .unwrap_or(0.01);
        self.band = 3.0 * noise;
        self.walls = plan.walls.iter().cloned().map(Tracked::new).collect();
        self.tiles.clear();
        for (k, t) in self.walls.iter().enumerate() {
            for tile in t.tiles() {
                self.tiles.entry(tile).or_default().push(k as u32);
            }
        }
        self.levels = plan.ceilings.iter().map(|c| c.z).collect();
        self.levels.extend(
            plan.stories
                .iter()
                .filter(|s| s.floor_source == FloorSource::Seen)
                .map(|s| s.floor_z),
        );
        self.offered = 0;
        self.unexplained = 0;
        self.explained = 0;
        plan
    }

    /// Offers new points to the walls; counts what nothing explains.
    pub fn offer(&mut self, points: impl Iterator<Item = [f64; 3]>) {
        for p in points {
            self.offered += 1;
            let tile = (floor_i32(p[0] / TILE), floor_i32(p[1] / TILE));
            let on_wall = self.tiles.get(&tile).is_some_and(|ks| {
                ks.iter()
                    .any(|&k| self.walls[k as usize].offer(p, self.band))
            });
            if on_wall || self.levels.iter().any(|z| (p[2] - z).abs() <= self.band) {
                self.explained += 1;
            } else {
                self.unexplained += 1;
            }
        }
    }

    /// The refitted plan with the walls as they stand now.
    pub fn walls(&mut self) -> Vec<PlanWall> {
        self.walls.iter_mut().map(Tracked::refreshed).collect()
    }
}

fn continues(old: &PlanWall, new: &PlanWall, line: &Line) -> bool {
    let dot = old.normal[0] * new.normal[0] + old.normal[1] * new.normal[1];
    let mid = [
        (old.start[0] + old.end[0]) / 2.0,
        (old.start[1] + old.end[1]) / 2.0,
    ];
    dot >= SAME_ANGLE.cos() && line.dist(mid).abs() <= SAME_OFFSET && overlap(old, new, line) > 0.0
}

/// Length along `line` (the new wall's) shared by the two walls' extents.
fn overlap(old: &PlanWall, new: &PlanWall, line: &Line) -> f64 {
    let span = |w: &PlanWall| {
        let (a, b) = (line.u(w.start), line.u(w.end));
        (a.min(b), a.max(b))
    };
    let ((a0, a1), (b0, b1)) = (span(old), span(new));
    a1.min(b1) - a0.max(b0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fit::{PlanCeiling, PlanRoom, PointCounts, RoomEdge};

    fn wall(id: u32, start: [f64; 2], end: [f64; 2], normal: [f64; 2]) -> PlanWall {
        PlanWall {
            z_max: 2.5,
            rms: 0.005,
            ..PlanWall::plain(id, start, end, normal)
        }
    }

    fn plan(walls: Vec<PlanWall>) -> Plan {
        Plan {
            method: "default".into(),
            parameters: serde_json::json!({ "noise": 0.01 }),
            stories: Vec::new(),
            walls,
            ceilings: vec![PlanCeiling {
                story: 0,
                z: 2.6,
                inliers: 10,
                bbox: [0.0, 0.0, 5.0, 5.0],
            }],
            points: PointCounts::default(),
            setups: Vec::new(),
            extent: [0.0; 4],
            rooms: Vec::new(),
        }
    }

    #[test]
    fn points_on_a_wall_extend_it_and_pull_its_line() {
        let mut t = Tracker::default();
        t.reset(plan(vec![wall(0, [0.0, 0.0], [4.0, 0.0], [0.0, 1.0])]));
        // As many points again, 1 cm off the line, and reaching past its end.
        let pts = (0..1000).map(|i| [i as f64 * 0.0044, 0.01, 1.0]);
        t.offer(pts);
        let w = &t.walls()[0];
        assert_eq!((t.explained, t.unexplained), (1000, 0));
        assert!((w.start[1] - 0.005).abs() < 1e-3, "{w:?}");
        assert!((w.end[0] - 4.396).abs() < 1e-3, "{w:?}");
        assert!(w.normal[1] > 0.9999, "still facing the same way");
        assert_eq!(w.inliers, 2000);
    }

    #[test]
    fn points_far_from_walls_and_levels_are_unexplained() {
        let mut t = Tracker::default();
        t.reset(plan(vec![wall(0, [0.0, 0.0], [4.0, 0.0], [0.0, 1.0])]));
        t.offer(
            [
                [2.0, 1.0, 1.0],
                [2.0, 0.1, 1.0],
                [9.0, 0.0, 1.0],
                [2.0, 2.0, 2.6],
            ]
            .into_iter(),
        );
        assert_eq!((t.explained, t.unexplained), (1, 3));
    }

    #[test]
    fn a_refitted_wall_keeps_the_id_of_the_wall_it_continues() {
        let mut t = Tracker::default();
        let first = t.reset(plan(vec![
            wall(0, [0.0, 0.0], [4.0, 0.0], [0.0, 1.0]),
            wall(1, [0.0, 0.0], [0.0, 3.0], [1.0, 0.0]),
        ]));
        let ids: Vec<u32> = first.walls.iter().map(|w| w.id).collect();
        // The refit numbers walls its own way; one wall is new.
        let mut refit = plan(vec![
            wall(0, [5.0, 5.0], [9.0, 5.0], [0.0, -1.0]),
            wall(1, [0.02, 0.01], [0.0, 3.5], [1.0, 0.0]),
            wall(2, [-0.5, 0.03], [4.5, 0.0], [0.0, 1.0]),
        ]);
        refit.rooms.push(PlanRoom {
            id: 0,
            story: 0,
            polygon: vec![[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0]],
            area: 12.0,
            edges: [Some(2), None, None, Some(1)]
                .map(|wall| RoomEdge { wall, seen: true })
                .to_vec(),
            confidence: 0.5,
            points: 1000,
        });
        let second = t.reset(refit);
        let got: Vec<u32> = second.walls.iter().map(|w| w.id).collect();
        assert_eq!(got[1], ids[1]);
        assert_eq!(got[2], ids[0]);
        assert!(!ids.contains(&got[0]), "a new wall gets a new id: {got:?}");
        // Rooms name their walls by the ids the walls now have.
        let named: Vec<Option<u32>> = second.rooms[0].edges.iter().map(|e| e.wall).collect();
        assert_eq!(named, vec![Some(ids[0]), None, None, Some(ids[1])]);
    }
}
