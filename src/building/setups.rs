//! A building scanned from elsewhere: its setups replaced (`simulate
//! --setup`) and their field of view set (`--fov`), for trying where a
//! next setup should go.

use super::Building;

impl Building {
    /// Scanned from `setups` (`[x, y, z, heading]`, heading in degrees
    /// counter-clockwise from +x, NaN: facing the footprint's centre),
    /// each with the first setup's scanner, when there are any; every
    /// setup's horizontal field of view `fov` degrees when given.
    pub fn scanned_from(
        mut self,
        setups: &[[f64; 4]],
        fov: Option<f64>,
    ) -> Result<Building, String> {
        if !setups.is_empty() {
            let template = self
                .setups
                .first()
                .cloned()
                .ok_or("the building has no setup whose scanner to copy")?;
            let [cx, cy] = self.footprint_centre();
            self.setups = setups
                .iter()
                .map(|&[x, y, z, heading]| {
                    let mut s = template.clone();
                    s.position = [x, y, z];
                    s.heading = if heading.is_nan() {
                        (cy - y).atan2(cx - x).to_degrees()
                    } else {
                        heading
                    };
                    s
                })
                .collect();
        }
        if let Some(f) = fov {
            if !(f > 0.0 && f <= 360.0) {
                return Err(format!("--fov: from 0 to 360 degrees, not {f}"));
            }
            for s in &mut self.setups {
                s.h_fov = [-f / 2.0, f / 2.0];
            }
        }
        Ok(self)
    }

    /// The mean of the footprint's corners.
    pub fn footprint_centre(&self) -> [f64; 2] {
        let n = self.footprint.len().max(1) as f64;
        let (x, y) = self
            .footprint
            .iter()
            .fold((0.0, 0.0), |s, v| (s.0 + v[0], s.1 + v[1]));
        [x / n, y / n]
    }
}
