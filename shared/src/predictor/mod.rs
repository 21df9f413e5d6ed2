//! # What a follower feeds its step problem: the predecessor prediction (formulation §3)
//!
//! A follower's step problem (formulation §2) needs, for each of its N steps, the
//! predecessor's predicted acceleration `ahat(k)` and a set of speed-uncertainty levels
//! `n_j(k)` with probabilities `p_j(k)`. Where those numbers come from is exactly what
//! distinguishes the paper's three controllers, so it lives here, in one pure function,
//! rather than inside the vehicle agent:
//!
//! - **DHMPC** (model-free communication) reads the predecessor's broadcast plan, the
//!   *horizon*, shifted by the packet's age and linearly extrapolated past its end; after a
//!   scheduled packet is lost it runs in ACC mode until the next one arrives.
//! - **DHSMPC** (model-based communication) ignores the horizon and differentiates the
//!   predecessor's GP speed model, which the packet carries in full, so that the receiver
//!   can evaluate it at any age; the GP's growing latent standard deviation becomes the
//!   discrete uncertainty levels.
//! - **DH-DHSMPC** (both) uses the horizon while it lasts and the GP after it, so a lost
//!   packet only makes the GP part longer.
//! - Before any packet has arrived every controller runs in **ACC** mode (`ahat = 0`,
//!   deterministic).
//!
//! The module holds:
//!
//! - [`packet`]: the in-memory model-based-communication packet ([`MbcPacket`], with its
//!   [`GpModel`]); the zero-copy wire form converts to and from it.
//! - [`levels`]: the discretisation of the GP uncertainty ([`UncertaintyLevels`],
//!   three-point Gauss-Hermite by default).
//! - [`controller`]: which of the three controllers a vehicle runs ([`ControllerKind`]).
//! - [`prediction`]: the result ([`Prediction`], with a [`StepSource`] per step).
//! - [`shift`]: the horizon arithmetic (age, index, extrapolation), kept apart so the
//!   index conventions are stated once.
//! - [`predict()`]: the function that puts them together.
//! - [`instance`]: assembling a [`StepInstance`](crate::step::StepInstance) for a follower
//!   or the leader from measurements and a prediction.
//! - [`profile`]: the leader's piecewise-constant speed reference ([`SpeedProfile`]).
//!
//! Everything is pure and deterministic: no I/O, no clock, no randomness; the same
//! inputs give the same bits. Odd but well-formed inputs (a packet from the future, a
//! horizon of another length than N, an empty GP window, non-finite numbers) never
//! panic: each such case has a documented, conservative reading, usually ACC for the
//! affected steps.

pub mod controller;
pub mod instance;
pub mod levels;
pub mod packet;
mod predict;
pub mod prediction;
pub mod profile;
pub mod shift;

pub use controller::{ControllerKind, PredictionMode};
pub use instance::{follower_instance, leader_instance, Measurement};
pub use levels::UncertaintyLevels;
pub use packet::{GpModel, MbcPacket};
pub use predict::predict;
pub use prediction::{Prediction, StepSource};
pub use profile::{ProfilePoint, SpeedProfile, SpeedSegment};

#[cfg(test)]
mod tests;
