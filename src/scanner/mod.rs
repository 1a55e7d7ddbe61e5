//! The scanner protocol (protocol/scanner.md): GeoCOM ASCII lines for
//! control and binary point frames for streaming, on one byte stream.
//! This module is the pure codec and the geometry of measurements; it does
//! no I/O.

pub mod codec;
pub mod frame;
pub mod geocom;
pub mod polar;

pub use codec::{Decoder, DecoderStats, Message};
pub use frame::{Frame, FramePoint};
pub use geocom::{Line, LineError};
pub use polar::Station;
