//! The convex hull of points in the plan, for "inside the building".

/// Counter-clockwise vertices; fewer than three means no area.
pub struct Hull(Vec<[f64; 2]>);

pub(super) fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
}

impl Hull {
    /// Andrew's monotone chain.
    pub fn of(points: impl Iterator<Item = [f64; 2]>) -> Hull {
        let mut pts: Vec<[f64; 2]> = points
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .collect();
        pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
        pts.dedup();
        if pts.len() < 3 {
            return Hull(pts);
        }
        let mut out: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
        for pass in 0..2 {
            let start = out.len();
            let seq: Box<dyn Iterator<Item = &[f64; 2]>> = if pass == 0 {
                Box::new(pts.iter())
            } else {
                Box::new(pts.iter().rev())
            };
            for &p in seq {
                while out.len() >= start + 2
                    && cross(out[out.len() - 2], out[out.len() - 1], p) <= 0.0
                {
                    out.pop();
                }
                out.push(p);
            }
            out.pop();
        }
        Hull(out)
    }

    /// The hull of the walls' ends: inside the building.
    pub(super) fn of_walls(walls: &[super::walls::Wall]) -> Hull {
        Hull::of(
            walls
                .iter()
                .flat_map(|w| [w.line.at(w.u[0]), w.line.at(w.u[1])]),
        )
    }

    /// The vertices, counter-clockwise.
    pub fn vertices(&self) -> &[[f64; 2]] {
        &self.0
    }

    /// Inside or on the boundary (within 5 cm). A hull without area holds
    /// everything: with fewer than three wall ends there is nothing to
    /// decide with.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.holds(p, -0.05)
    }

    /// At least `margin` metres inside (a negative margin: at most that
    /// far outside); a hull without area holds everything.
    pub fn holds(&self, p: [f64; 2], margin: f64) -> bool {
        let v = &self.0;
        if v.len() < 3 {
            return true;
        }
        (0..v.len()).all(|i| {
            let (a, b) = (v[i], v[(i + 1) % v.len()]);
            let len = (b[0] - a[0]).hypot(b[1] - a[1]);
            cross(a, b, p) >= margin * len
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_square_holds_its_inside_and_not_its_outside() {
        let h = Hull::of([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0], [0.0, 3.0], [2.0, 1.0]].into_iter());
        assert!(h.contains([2.0, 2.0]));
        assert!(h.contains([4.02, 1.0]));
        assert!(!h.contains([2.0, 3.5]));
        assert!(!h.contains([-1.0, 1.0]));
        assert!(h.holds([0.2, 1.0], 0.15) && !h.holds([0.1, 1.0], 0.15));
    }
}
