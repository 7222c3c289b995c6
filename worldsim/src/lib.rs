//! The world of a mission (DESIGN §1, §7) as a library: the scenario made
//! a simulation ([`convert`]), the serve loop over the mission's transport
//! ([`serve`]), the decimated lidar log ([`lidar_log`]). The `worldsim`
//! binary parses its command line and runs [`serve::serve`]; the agent's
//! in-process tests build their simulation and apply setpoints with the
//! same functions.

pub mod convert;
pub mod lidar_log;
pub mod serve;
