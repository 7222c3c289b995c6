//! In-process links for tests and benches (feature `test-link`): a
//! [`Hub`] of endpoints over `std::sync::mpsc` channels, a scripted link
//! for single-agent tests, and an [`Adversary`] wrapper that drops, delays,
//! reorders, duplicates and injects envelopes.

mod adversary;
mod hub;
mod script;

pub use adversary::{Adversary, AdversaryPlan};
pub use hub::{Hub, HubLink};
pub use script::ScriptLink;
