//! Lines in the plane: total least squares fits and the (normal, offset,
//! direction) parametrisation every wall uses.

/// `n · p = d` with `n` a unit normal; `u = t · p` along `t = (-n.y, n.x)`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Line {
    pub n: [f64; 2],
    pub d: f64,
}

impl Line {
    pub fn from_angle(theta: f64, d: f64) -> Line {
        Line {
            n: [theta.cos(), theta.sin()],
            d,
        }
    }

    pub fn dir(&self) -> [f64; 2] {
        [-self.n[1], self.n[0]]
    }

    pub fn dist(&self, p: [f64; 2]) -> f64 {
        self.n[0] * p[0] + self.n[1] * p[1] - self.d
    }

    pub fn u(&self, p: [f64; 2]) -> f64 {
        let t = self.dir();
        t[0] * p[0] + t[1] * p[1]
    }

    pub fn at(&self, u: f64) -> [f64; 2] {
        let t = self.dir();
        [self.n[0] * self.d + t[0] * u, self.n[1] * self.d + t[1] * u]
    }

    /// Angle of the normal in 0..π (lines have no sign).
    pub fn angle(&self) -> f64 {
        let a = self.n[1].atan2(self.n[0]);
        a.rem_euclid(std::f64::consts::PI)
    }

    pub fn flipped(&self) -> Line {
        Line {
            n: [-self.n[0], -self.n[1]],
            d: -self.d,
        }
    }

    /// Total least squares through the points: the normal is the
    /// eigenvector of the smaller eigenvalue of their covariance. Keeps the
    /// orientation of `like` so refits do not flip. Three passes over
    /// `points`, not a copy of them: a facade has a million inliers, 16 MB
    /// mapped and faulted in for every refinement step.
    pub fn fit(points: impl Iterator<Item = [f64; 2]> + Clone, like: &Line) -> Option<(Line, f64)> {
        let (mut n, mut sx, mut sy) = (0.0, 0.0, 0.0);
        for p in points.clone() {
            n += 1.0;
            sx += p[0];
            sy += p[1];
        }
        if n < 2.0 {
            return None;
        }
        let (mx, my) = (sx / n, sy / n);
        let (mut cxx, mut cxy, mut cyy) = (0.0, 0.0, 0.0);
        for p in points.clone() {
            let (dx, dy) = (p[0] - mx, p[1] - my);
            cxx += dx * dx;
            cxy += dx * dy;
            cyy += dy * dy;
        }
        // Direction of largest spread: angle 0.5·atan2(2cxy, cxx - cyy).
        let phi = 0.5 * (2.0 * cxy).atan2(cxx - cyy);
        let mut normal = [-phi.sin(), phi.cos()];
        if normal[0] * like.n[0] + normal[1] * like.n[1] < 0.0 {
            normal = [-normal[0], -normal[1]];
        }
        let line = Line {
            n: normal,
            d: normal[0] * mx + normal[1] * my,
        };
        let ss: f64 = points.map(|p| line.dist(p).powi(2)).sum();
        Some((line, (ss / n).sqrt()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fit_recovers_a_line_at_a_sub_degree_angle() {
        let truth = Line::from_angle(0.3_f64.to_radians() + 1.0, 4.25);
        let pts = (0..100).map(|i| {
            let p = truth.at(f64::from(i) * 0.1);
            let wobble = if i % 2 == 0 { 0.001 } else { -0.001 };
            [p[0] + truth.n[0] * wobble, p[1] + truth.n[1] * wobble]
        });
        let (line, rms) = Line::fit(pts, &truth).unwrap();
        // Within a hundredth of a degree and a tenth of a millimetre.
        assert!(
            (line.angle() - truth.angle()).abs() < 1.7e-4,
            "{} vs {}",
            line.angle(),
            truth.angle()
        );
        assert!((line.d - truth.d).abs() < 1e-4);
        assert!((rms - 0.001).abs() < 1e-6);
    }
}
