//! Scenes the walls' tests share: points in cell order with their grid,
//! and the offsets of a plane's points.

use crate::fit::cells::Grid;
use crate::fit::{FitInput, Params};

/// `input` in cell order, the parameters with `noise`, and its grid.
pub(super) fn gridded(input: FitInput, noise: f64) -> (FitInput, Params, Grid) {
    let params = Params {
        noise,
        ..Params::default()
    };
    let input = crate::fit::cells::into_cell_order(input, params.cell);
    let grid = Grid::build(&input.points, params.cell);
    (input, params, grid)
}

/// Offsets of a unit normal's quantiles, to be scaled: a plane's
/// points.
pub(super) const OFFSETS: [f64; 10] = [-1.6, -1.0, -0.6, -0.3, 0.0, 0.0, 0.3, 0.6, 1.0, 1.6];
