//! A wall candidate: its line, its stretch along it, its height runs and
//! inliers, and the plan wall it becomes.

use crate::fit::FitInput;
use crate::fit::line::Line;
use crate::fit::plan::{Opening, PlanWall};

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
