//! A building turned about the vertical through the origin: real
//! buildings are never aligned to whole degrees of the scan frame.

use super::Building;

fn turn(p: [f64; 2], (c, s): (f64, f64)) -> [f64; 2] {
    [c * p[0] - s * p[1], s * p[0] + c * p[1]]
}

impl Building {
    /// The same building and setups, turned by `degrees` counter-clockwise.
    pub fn rotated(mut self, degrees: f64) -> Building {
        let cs = (degrees.to_radians().cos(), degrees.to_radians().sin());
        for p in &mut self.footprint {
            *p = turn(*p, cs);
        }
        for w in &mut self.interior_walls {
            w.start = turn(w.start, cs);
            w.end = turn(w.end, cs);
        }
        for f in &mut self.furniture {
            f.center = turn(f.center, cs);
            f.heading += degrees;
        }
        for t in &mut self.trees {
            t.position = turn(t.position, cs);
        }
        for b in &mut self.bushes {
            b.position = turn(b.position, cs);
        }
        for c in &mut self.cars {
            c.position = turn(c.position, cs);
            c.heading += degrees;
        }
        for s in &mut self.setups {
            let xy = turn([s.position[0], s.position[1]], cs);
            s.position = [xy[0], xy[1], s.position[2]];
            s.heading += degrees;
        }
        self
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_quarter_turn_moves_x_onto_y() {
        let p = turn([2.0, 0.0], (0.0, 1.0));
        assert!(p[0].abs() < 1e-12 && (p[1] - 2.0).abs() < 1e-12);
    }
}
