//! From a polar measurement to project coordinates, through the station.

use super::frame::FramePoint;

/// Where the instrument stands and how its circle is oriented.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Station {
    pub e0: f64,
    pub n0: f64,
    pub h0: f64,
    /// Instrument height above the station mark.
    pub hi: f64,
    /// Azimuth (clockwise from north) of the circle's Hz = 0.
    pub orientation: f64,
}

impl Station {
    /// `E = E0 + d sin V sin A`, `N = N0 + d sin V cos A`,
    /// `H = H0 + Hi + d cos V` with `A = Hz + orientation`; x = E, y = N, z = H.
    pub fn project(&self, hz: f64, v: f64, d: f64) -> [f64; 3] {
        let a = hz + self.orientation;
        [
            self.e0 + d * v.sin() * a.sin(),
            self.n0 + d * v.sin() * a.cos(),
            self.h0 + self.hi + d * v.cos(),
        ]
    }

    /// The measurement that reaches project point `p`.
    pub fn measure(&self, p: [f64; 3]) -> (f64, f64, f64) {
        let (de, dn, dh) = (p[0] - self.e0, p[1] - self.n0, p[2] - self.h0 - self.hi);
        let d = (de * de + dn * dn + dh * dh).sqrt();
        let a = de.atan2(dn);
        let hz = (a - self.orientation).rem_euclid(std::f64::consts::TAU);
        let v = if d > 0.0 {
            (dh / d).clamp(-1.0, 1.0).acos()
        } else {
            0.0
        };
        (hz, v, d)
    }

    pub fn point(&self, p: &FramePoint) -> Option<[f64; 3]> {
        p.distance.map(|d| self.project(p.hz, p.v, d))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};

    #[test]
    fn closed_form_cases() {
        let s = Station {
            e0: 500_000.0,
            n0: 5_000_000.0,
            h0: 300.0,
            hi: 1.5,
            orientation: 0.0,
        };
        // Level, due north, 10 m.
        let p = s.project(0.0, FRAC_PI_2, 10.0);
        assert!(
            (p[0] - 500_000.0).abs() < 1e-9
                && (p[1] - 5_000_010.0).abs() < 1e-9
                && (p[2] - 301.5).abs() < 1e-9
        );
        // Due east (Hz = 90° clockwise), 45° up (V = 45°), 2 m: E + √2, H + √2.
        let p = s.project(FRAC_PI_2, FRAC_PI_4, 2.0);
        assert!((p[0] - 500_000.0 - 2f64.sqrt()).abs() < 1e-9 && (p[1] - 5_000_000.0).abs() < 1e-9);
        assert!((p[2] - 301.5 - 2f64.sqrt()).abs() < 1e-9);
        // Straight up.
        let p = s.project(1.0, 0.0, 3.0);
        assert!((p[2] - 304.5).abs() < 1e-9 && (p[0] - 500_000.0).abs() < 1e-9);
        // An oriented circle: Hz 0 looks west, so Hz = 90° looks north.
        let o = Station {
            orientation: 1.5 * PI,
            ..s
        };
        let p = o.project(FRAC_PI_2, FRAC_PI_2, 5.0);
        assert!((p[1] - 5_000_005.0).abs() < 1e-9 && (p[0] - 500_000.0).abs() < 1e-9);
    }

    #[test]
    fn measure_inverts_project() {
        let s = Station {
            e0: 10.0,
            n0: -4.0,
            h0: 2.0,
            hi: 1.6,
            orientation: 0.7,
        };
        let target = [17.25, 3.5, 9.0];
        let (hz, v, d) = s.measure(target);
        let back = s.project(hz, v, d);
        for i in 0..3 {
            assert!((back[i] - target[i]).abs() < 1e-9);
        }
    }
}
