//! Building models for the simulator: the TOML file's schema ([`model`])
//! and its geometry ([`geometry`]): the surfaces a laser can hit, each
//! with a class, and the ground-truth wall faces per story.

mod assemble;
mod generated;
pub mod geometry;
pub mod model;
pub mod openings;
pub mod realism;
pub mod rooms;
mod rotate;
mod setups;

pub use geometry::{
    FaceKind, Geometry, OpeningClass, SurfaceClass, SurfaceInfo, TruthFace, TruthOpening,
};
pub use model::{Building, BuildingError};
pub use realism::Realism;
