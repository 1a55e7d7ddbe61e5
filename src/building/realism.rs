//! Scanner realism: what real exterior scans have and clean simulations do
//! not. Noise grows with range and at grazing incidence; beams that straddle
//! an edge return a mixed range between the two surfaces; glass returns a
//! few points of its own and mirrors the street behind the scanner into
//! the rooms; walls bow and lean. Registration error is per setup
//! (`registration_error`); [`Realism::field`] sets it too.

use serde::{Deserialize, Serialize};

use super::Building;

#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Realism {
    /// Range noise grows by this many metres (1 sigma) per metre of range.
    #[serde(default)]
    pub range_noise: f64,
    /// Range noise divided by the cosine of the incidence angle (capped at
    /// 5x): grazing returns are noisy.
    #[serde(default)]
    pub incidence_noise: bool,
    /// Half-angle of the beam, radians: a beam this close to a depth edge
    /// sees both surfaces.
    #[serde(default)]
    pub beam_divergence: f64,
    /// Chance that a beam straddling a depth edge returns a range between
    /// the two surfaces (a mixed pixel).
    #[serde(default)]
    pub mixed_pixels: f64,
    /// Chance that a beam through glass returns from the pane.
    #[serde(default)]
    pub glass_returns: f64,
    /// Chance that a beam through glass is mirrored: the point lies behind
    /// the pane, as far again as the reflected beam travelled.
    #[serde(default)]
    pub ghosts: f64,
    /// Wall faces bow by up to this much at mid-span, metres (in or out).
    #[serde(default)]
    pub bow: f64,
    /// Wall faces lean this many degrees out of plumb (either way).
    #[serde(default)]
    pub lean_deg: f64,
    /// Registration error given to every setup of a scan with several.
    #[serde(default)]
    pub registration_translation: f64,
    #[serde(default)]
    pub registration_heading_deg: f64,
}

impl Realism {
    /// What a field scan with a current phase-based or pulsed scanner looks
    /// like (figures from instrument data sheets and the literature cited in
    /// protocol/building.md).
    pub fn field() -> Realism {
        Realism {
            range_noise: 0.0001,
            incidence_noise: true,
            beam_divergence: 0.0004,
            mixed_pixels: 0.7,
            glass_returns: 0.03,
            ghosts: 0.01,
            bow: 0.015,
            lean_deg: 0.2,
            registration_translation: 0.008,
            registration_heading_deg: 0.02,
        }
    }

    /// Range noise sigma of a return at `range` and incidence cosine `cos`.
    pub fn sigma(&self, base: f64, range: f64, cos: f64) -> f64 {
        let s = base + self.range_noise * range;
        if self.incidence_noise {
            s / cos.max(0.2)
        } else {
            s
        }
    }

    /// How far a wall face stands off its plane at `s` (0..1 along it) and
    /// `h` metres above its foot; `sign` picks the way it bows and leans.
    pub fn deflection(&self, s: f64, h: f64, sign: [f64; 2]) -> f64 {
        sign[0] * self.bow * 4.0 * s * (1.0 - s) + sign[1] * self.lean_deg.to_radians().tan() * h
    }
}

impl Realism {
    /// Every field in range; the error names the field.
    pub fn validate(&self) -> Result<(), (String, String)> {
        let chances = [
            ("mixed_pixels", self.mixed_pixels),
            ("glass_returns", self.glass_returns),
            ("ghosts", self.ghosts),
        ];
        for (name, v) in chances {
            if !(0.0..=1.0).contains(&v) {
                return Err((
                    format!("realism.{name}"),
                    format!("{v} is not a chance in 0..1"),
                ));
            }
        }
        if self.glass_returns + self.ghosts > 1.0 {
            return Err((
                "realism.ghosts".into(),
                "glass_returns + ghosts exceeds 1".into(),
            ));
        }
        let sizes = [
            ("range_noise", self.range_noise),
            ("beam_divergence", self.beam_divergence),
            ("bow", self.bow),
            ("lean_deg", self.lean_deg),
            ("registration_translation", self.registration_translation),
            ("registration_heading_deg", self.registration_heading_deg),
        ];
        for (name, v) in sizes {
            if !(v.is_finite() && v >= 0.0) {
                return Err((format!("realism.{name}"), format!("{v} must be 0 or more")));
            }
        }
        Ok(())
    }
}

impl Building {
    /// The building scanned with `realism`: setups of a scan with several
    /// that have no registration error get the realism's.
    pub fn with_realism(mut self, realism: Realism) -> Building {
        if self.setups.len() > 1 {
            for s in &mut self.setups {
                let e = &mut s.registration_error;
                if e.translation == 0.0 && e.heading == 0.0 {
                    e.translation = realism.registration_translation;
                    e.heading = realism.registration_heading_deg;
                }
            }
        }
        self.realism = Some(realism);
        self
    }
}
