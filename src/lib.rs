//! Fenestra: floor plans of a building's interior from laser scans taken
//! outside it (Johnston & Zakhor's method and beyond).
//!
//! The library is organised by concern: [`cloud`] is the point model every
//! stage shares, [`io`] reads and writes the point-cloud files scanners and
//! surveyors exchange.

pub mod building;
pub mod cloud;
pub mod daemon;
pub mod export;
pub mod fit;
pub mod io;
pub mod raycast;
pub mod rooms;
pub mod scanner;
pub mod score;
pub mod simulate;
pub mod suggest;
