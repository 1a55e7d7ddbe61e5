//! The window a plain GeoCOM instrument (a total station) measures point
//! by point: as the crew gives it (`--grid AZ0:AZ1:EL0:EL1:STEP`, degrees,
//! elevation above the horizon) and as the link walks it (radians, Hz over
//! columns, V as the zenith angle over rows).

use serde::{Deserialize, Serialize};

/// A point-by-point scan window: radians, Hz over columns, V over rows.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Grid {
    pub hz: [f64; 2],
    pub v: [f64; 2],
    pub hz_step: f64,
    pub v_step: f64,
}

impl Grid {
    /// Steps that fit in `span`, both ends included (a hair of slack so
    /// that 0.6 / 0.05 counts as 12).
    fn count(span: f64, step: f64) -> usize {
        (span / step + 1e-9).floor().max(0.0) as usize + 1
    }

    pub fn columns(&self) -> usize {
        Grid::count(self.hz[1] - self.hz[0], self.hz_step)
    }

    pub fn rows(&self) -> usize {
        Grid::count(self.v[1] - self.v[0], self.v_step)
    }

    pub fn cells(&self) -> usize {
        self.columns() * self.rows()
    }

    /// Direction of cell `k`, column by column.
    pub fn cell(&self, k: usize) -> (f64, f64) {
        let (c, r) = (k / self.rows(), k % self.rows());
        (
            self.hz[0] + c as f64 * self.hz_step,
            self.v[0] + r as f64 * self.v_step,
        )
    }
}

/// The window in the crew's terms (`[scanner] grid` in the config).
/// Azimuth is the instrument's horizontal angle; an end below the start
/// goes on through 360. Elevation is above the horizon.
#[derive(Debug, Clone, Copy, Serialize, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GridWindow {
    pub az_start_deg: f64,
    pub az_end_deg: f64,
    pub el_min_deg: f64,
    pub el_max_deg: f64,
    pub step_deg: f64,
}

/// A window no instrument can measure, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct BadWindow(pub String);

/// More directions than this is a typing error, not a survey (a total
/// station at 20 points/s would need over a week).
pub const MAX_DIRECTIONS: usize = 10_000_000;

impl GridWindow {
    /// `AZ0:AZ1:EL0:EL1:STEP`, all in degrees.
    pub fn parse(text: &str) -> Result<GridWindow, BadWindow> {
        let parts: Vec<&str> = text.split(':').collect();
        let [a0, a1, e0, e1, step] = parts[..] else {
            return Err(BadWindow(format!(
                "{text:?}: expected AZ0:AZ1:EL0:EL1:STEP (five numbers, degrees)"
            )));
        };
        let num = |what: &str, s: &str| {
            s.trim()
                .parse::<f64>()
                .map_err(|_| BadWindow(format!("{what}: {s:?} is not a number")))
        };
        let w = GridWindow {
            az_start_deg: num("AZ0", a0)?,
            az_end_deg: num("AZ1", a1)?,
            el_min_deg: num("EL0", e0)?,
            el_max_deg: num("EL1", e1)?,
            step_deg: num("STEP", step)?,
        };
        w.grid()?;
        Ok(w)
    }

    /// The azimuth span, degrees: through 360 when the end is below the
    /// start; a whole turn when they are equal.
    fn span(&self) -> f64 {
        let d = self.az_end_deg - self.az_start_deg;
        if d > 0.0 { d.min(360.0) } else { d + 360.0 }
    }

    /// The link's grid, or why there is none.
    pub fn grid(&self) -> Result<Grid, BadWindow> {
        let all = [
            self.az_start_deg,
            self.az_end_deg,
            self.el_min_deg,
            self.el_max_deg,
            self.step_deg,
        ];
        if !all.iter().all(|v| v.is_finite()) {
            return Err(BadWindow("every angle must be a finite number".into()));
        }
        if !(0.001..=90.0).contains(&self.step_deg) {
            return Err(BadWindow(format!(
                "step_deg must be from 0.001 to 90, found {}",
                self.step_deg
            )));
        }
        let el = -90.0..=90.0;
        if !el.contains(&self.el_min_deg)
            || !el.contains(&self.el_max_deg)
            || self.el_min_deg > self.el_max_deg
        {
            return Err(BadWindow(format!(
                "elevations must be from -90 to 90 with el_min_deg <= el_max_deg, found {} and {}",
                self.el_min_deg, self.el_max_deg
            )));
        }
        let span = self.span();
        // A whole turn ends one step before it starts again.
        let span = if span >= 360.0 {
            360.0 - self.step_deg
        } else {
            span
        };
        let r = f64::to_radians;
        let grid = Grid {
            hz: [r(self.az_start_deg), r(self.az_start_deg + span)],
            v: [r(90.0 - self.el_max_deg), r(90.0 - self.el_min_deg)],
            hz_step: r(self.step_deg),
            v_step: r(self.step_deg),
        };
        if grid.cells() > MAX_DIRECTIONS {
            return Err(BadWindow(format!(
                "{} directions (at most {MAX_DIRECTIONS}): a larger step",
                grid.cells()
            )));
        }
        Ok(grid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_window_through_north_goes_on_past_360() {
        let w = GridWindow::parse("350:10:-10:30:1").unwrap();
        let g = w.grid().unwrap();
        assert_eq!(g.columns(), 21);
        assert_eq!(g.rows(), 41);
        let (hz, v) = g.cell(g.rows());
        assert!((hz.to_degrees() - 351.0).abs() < 1e-9);
        // The first row looks highest: V from the zenith.
        assert!((v.to_degrees() - 60.0).abs() < 1e-9);
    }

    #[test]
    fn a_whole_turn_measures_each_azimuth_once() {
        let g = GridWindow::parse("0:360:0:0:0.5").unwrap().grid().unwrap();
        assert_eq!(g.columns(), 720);
        assert_eq!(g.rows(), 1);
    }

    #[test]
    fn bad_windows_say_what_is_wrong() {
        let e = |t: &str| GridWindow::parse(t).unwrap_err().0;
        assert!(e("0:90:0:10").contains("five numbers"));
        assert!(e("0:90:0:ten:1").contains("EL1"));
        assert!(e("0:90:20:10:1").contains("el_min_deg <= el_max_deg"));
        assert!(e("0:90:0:10:0").contains("step_deg"));
        assert!(e("0:360:-90:90:0.001").contains("directions"));
    }
}
