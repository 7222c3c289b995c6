//! The transports of the swarm (DESIGN §1, §3, §6): the swarm bus
//! ([`SwarmLink`], a [`consensus::Link`]), the worldsim ↔ agent services
//! ([`world`]), mission naming ([`mission`]), liveness of the mission's
//! processes ([`liveness`]) and the one wire encoding ([`wire`]), over
//! iceoryx2 shared memory and — with the cargo feature `zenoh` — over
//! Zenoh ([`zenoh_port`]), both behind one seam ([`transport`]: [`Bus`]).
//!
//! Every service of a mission is `fc/<mission>/…` (an iceoryx2 service
//! name under the file prefix `iox2fc.<mission>.`, or a Zenoh key
//! expression), opened with one [`ServiceSettings`].
#![warn(missing_docs)]

pub mod beacon;
pub mod doorbell;
pub mod error;
pub mod impair;
pub mod liveness;
pub mod mission;
pub mod port;
pub mod role;
pub mod signals;
pub mod socket;
pub mod swarm;
pub mod telemetry;
pub mod transport;
pub mod wire;
pub mod world;
#[cfg(feature = "zenoh")]
pub mod zenoh_port;

pub use beacon::{BeaconLink, BeaconMsg};
pub use error::{OpenError, RecvError, SendError};
pub use liveness::{
    CleanupReport, LivenessError, NodeInfo, NodeLiveness, cleanup_stale, list_nodes, mission_files,
    remove_mission_files,
};
pub use mission::{MissionError, MissionId, mission_hash};
pub use port::{ChannelSpec, MemoryEstimate, MissionNode, ServiceSettings};
pub use role::Role;
pub use swarm::{RejectCounts, SwarmLink};
pub use transport::{
    AgentPresence, BeaconPort, Bus, BusOptions, CommandSink, CommandSource, Presence, SenseSink,
    SenseSource, SwarmPort, Transport, ZenohOptions, is_built,
};
pub use world::{
    CommandMsg, CommandPublisher, CommandSubscriber, Motion, SenseMsg, SensePublisher,
    SenseSubscriber,
};
