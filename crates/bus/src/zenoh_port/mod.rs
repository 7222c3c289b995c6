//! The Zenoh transport (cargo feature `zenoh`, issue 15): the same
//! services as on iceoryx2, as key expressions `fc/<mission>/…` of one
//! Zenoh session per process, in peer mode.
//!
//! | key expression | who publishes | what |
//! |---|---|---|
//! | `fc/<m>/swarm` | every agent | consensus envelopes ([`ZenohSwarmLink`]) |
//! | `fc/<m>/sense/<id>` | worldsim | UAV `id`'s state and scan |
//! | `fc/<m>/cmd/<id>` | agent `id` | its setpoints; worldsim subscribes to `fc/<m>/cmd/*` |
//! | `fc/<m>/beacon` | every agent | state beacons |
//! | `fc/<m>/node/<role>/<pid>` | every process | a liveliness token ([`ZenohPresence`]) |
//!
//! The payloads are the bytes of [`crate::wire`], checked on receipt as
//! on iceoryx2 ([`crate::swarm`], [`crate::world`], [`crate::beacon`]).
//! Publications never loop back into the own session, and they are
//! dropped, not waited for, when a peer's queue is full (a stopped peer
//! must not stall the others, as iceoryx2's safe overflow does not).

mod inbox;
mod node;
mod presence;
mod swarm;
mod world;

pub use node::ZenohNode;
pub use presence::ZenohPresence;
pub use swarm::ZenohSwarmLink;
pub use world::{
    ZenohBeacons, ZenohCommandSink, ZenohCommandSource, ZenohSenseSink, ZenohSenseSource,
};

#[cfg(test)]
mod tests;
