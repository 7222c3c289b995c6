//! The Zenoh transport (cargo feature `zenoh`, issue 15): the same
//! services as on iceoryx2, as key expressions `fc/<mission>/…` of one
//! Zenoh session per process, in peer mode.
//!
//! | key expression | who publishes | what |
//! |---|---|---|
//! | `fc/<m>/swarm/<id>` | agent `id` | consensus envelopes ([`ZenohSwarmLink`]) |
//! | `fc/<m>/sense/<id>` | worldsim | UAV `id`'s state and scan |
//! | `fc/<m>/cmd/<id>` | agent `id` | its setpoints; worldsim subscribes to `fc/<m>/cmd/*` |
//! | `fc/<m>/beacon/<id>` | agent `id` | state beacons |
//! | `fc/<m>/telemetry/<id>` | agent `id` | its state and decision in JSON, for outside tools ([`ZenohTelemetry`]) |
//! | `fc/<m>/node/<role>/<pid>` | every process | a liveliness token ([`ZenohPresence`]) |
//!
//! The payloads are the bytes of [`crate::wire`], checked on receipt as
//! on iceoryx2 ([`crate::swarm`], [`crate::world`], [`crate::beacon`]).
//! Every sender publishes on a key of its own, and a receiver queues each
//! key apart (iceoryx2's per-publisher buffers): a flooding sender evicts
//! only its own samples. Publications never loop back into the own
//! session.

mod inbox;
mod node;
mod presence;
mod swarm;
mod telemetry;
mod world;

pub use node::ZenohNode;
pub use presence::ZenohPresence;
pub use swarm::ZenohSwarmLink;
pub use telemetry::ZenohTelemetry;
pub use world::{
    ZenohBeacons, ZenohCommandSink, ZenohCommandSource, ZenohSenseSink, ZenohSenseSource,
};

#[cfg(test)]
mod tests;
