//! One UAV of the swarm (DESIGN §3): the planner of chapter 3 in a loop
//! over two seams.
//!
//! * The **swarm link** ([`swarm_link::SwarmLinks`]): the consensus rounds
//!   of Alg. 3.1 / 3.4, the beacons, who is alive; iceoryx2 or Zenoh
//!   through [`bus`].
//! * The **vehicle link** ([`vehicle::VehicleLink`]): state and scan in,
//!   setpoints out; worldsim today ([`vehicle::WorldsimLink`]), an
//!   autopilot later.
//!
//! [`mission::fly`] runs one agent's mission over any pair of them (the
//! tests run agents in one process over an in-process simulation);
//! [`mission::fly_on_bus`] opens both on a mission's transport, as the
//! `agent` binary does. Every decision comes from `crates/formation`,
//! every agreement from `crates/consensus`.

pub mod awake;
pub mod bench;
pub mod mission;
pub mod params;
pub mod peers;
pub mod rows;
pub mod scan;
pub mod setpoint;
pub mod swarm_link;
pub mod vehicle;

pub use mission::{Injected, fly, fly_on_bus};
pub use swarm_link::SwarmLinks;
pub use vehicle::{SimulatorGone, Vehicle, VehicleLink, WorldsimLink};
