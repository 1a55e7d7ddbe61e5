//! Scans to score: a building model simulated at its `small` variant,
//! clean or as in the field, with the points ready to fit.

use crate::building::{Building, Realism};
use crate::fit::FitInput;
use crate::simulate::{self, Simulation, Truth};

/// The building turned by `degrees` and scanned with its `[realism]`, or
/// the field preset when it has none.
pub fn realistic(building: Building, degrees: f64) -> Building {
    let turned = building.rotated(degrees);
    let r = turned.realism.unwrap_or_else(Realism::field);
    turned.with_realism(r)
}

/// The building's `small` variant (the model's own steps without one),
/// simulated with `seed`: points to fit and their truth.
pub fn small_scan(building: Building, seed: u64) -> (FitInput, Truth) {
    let small = building.variants.get("small").copied();
    let mut sim = Simulation::new(building, seed);
    if let Some(n) = small {
        sim.aim_for_points(n);
    }
    let sweeps = sim.run();
    let truth = Truth::of(&sim, &sweeps);
    let mut input = FitInput::default();
    input.push_scan(&simulate::to_scan(&sweeps));
    (input, truth)
}
