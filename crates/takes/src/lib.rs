//! ZeroEGGS takes, as several crates read or write them: the six emotions and take names (the
//! skeleton is `motion::zeggs`).
//!
//! * [`Emotion`]: the six styles DiffuseStyleGesture and OHGesture condition on. Its one definition is
//!   the one-hot order ([`Emotion::ONE_HOT`], PEERS.md §G.15); the order ZeroEGGS numbers its takes in,
//!   which the papers' tables follow, is a view of it ([`Emotion::TAKE_ORDER`]).
//! * [`TakeName`]: `NNN_Style_k[_mirror]_x_r`, parsed as the peers parse it and written as ZeroEGGS
//!   writes it.

mod emotion;
mod take;

pub use emotion::{Emotion, NAMES};
pub use take::TakeName;
