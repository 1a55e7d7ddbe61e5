//! The scanner protocol (protocol/scanner.md): GeoCOM ASCII lines for
//! control and binary point frames for streaming, on one byte stream.
//! `codec`, `frame`, `geocom` and `polar` are pure (no I/O); `fake` is the
//! simulated instrument on tokio, `hostile` one that says anything (tests
//! and `fuzz/`).

pub mod codec;
pub mod fake;
pub mod frame;
pub mod geocom;
pub mod grid;
pub mod hostile;
pub mod link;
pub mod polar;
pub mod pty;
pub mod rpc;
pub mod session;
pub mod sources;

pub use codec::{Decoder, DecoderStats, Message};
pub use frame::{Frame, FramePoint};
pub use geocom::{Line, LineError};
pub use polar::Station;
