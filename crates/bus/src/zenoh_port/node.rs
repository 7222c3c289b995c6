//! One Zenoh session per process of a mission ([`ZenohNode`]): its
//! configuration from [`ZenohOptions`], its liveliness token, and the
//! ports opened from it.

use std::sync::Arc;

use zenoh::Wait;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::Subscriber;

use super::presence::{ZenohPresence, token_tail};
use super::swarm::ZenohSwarmLink;
use super::world::{
    ZenohBeacons, ZenohCommandSink, ZenohCommandSource, ZenohSenseSink, ZenohSenseSource,
};
use crate::error::OpenError;
use crate::mission::MissionId;
use crate::port::ServiceSettings;
use crate::role::Role;
use crate::transport::ZenohOptions;

/// How long a connection attempt to a `connect` endpoint may take before
/// it is retried (the processes of a mission start at once, so a lower
/// id may not listen yet). Opening a session does not wait for them
/// beyond Zenoh's scouting delay (500 ms): the agents' start barrier
/// waits until every agent hears every other.
pub const CONNECT_TIMEOUT_MS: u64 = 30_000;

/// First and longest wait between connection attempts (ms).
pub const RETRY_MS: (u64, u64) = (50, 1000);

/// A process's Zenoh session in one mission, announced by a liveliness
/// token after its [`Role`].
#[derive(Debug)]
pub struct ZenohNode {
    // Declared last, dropped first: the token goes with the session.
    _token: LivelinessToken,
    _watch: Subscriber<()>,
    presence: Arc<ZenohPresence>,
    session: zenoh::Session,
    mission: MissionId,
    role: Role,
    settings: ServiceSettings,
}

/// The Zenoh configuration of [`ZenohOptions`]: the file (or Zenoh's
/// defaults in peer mode), the endpoints of the options in place of the
/// file's, multicast scouting as asked.
pub fn session_config(opts: &ZenohOptions) -> Result<zenoh::Config, OpenError> {
    let mut c = match &opts.config_file {
        Some(path) => zenoh::Config::from_file(path)
            .map_err(|e| OpenError::ZenohConfig(format!("{}: {e}", path.display())))?,
        None => zenoh::Config::default(),
    };
    let mut set = |key: &str, value: String| {
        c.insert_json5(key, &value)
            .map_err(|e| OpenError::ZenohConfig(format!("{key} = {value}: {e}")))
    };
    let json = |v: &[String]| serde_json::to_string(v).unwrap_or_default();
    if opts.config_file.is_none() {
        set("mode", "\"peer\"".into())?;
        set("connect/timeout_ms", CONNECT_TIMEOUT_MS.to_string())?;
        set(
            "connect/retry",
            format!(
                "{{\"period_init_ms\": {}, \"period_max_ms\": {}, \"period_increase_factor\": 2}}",
                RETRY_MS.0, RETRY_MS.1
            ),
        )?;
    }
    if !opts.listen.is_empty() {
        set("listen/endpoints", json(&opts.listen))?;
    } else if opts.config_file.is_none() {
        set("listen/endpoints", json(&["tcp/127.0.0.1:0".to_string()]))?;
    }
    if !opts.connect.is_empty() {
        set("connect/endpoints", json(&opts.connect))?;
    }
    set("scouting/multicast/enabled", opts.scouting.to_string())?;
    Ok(c)
}

impl ZenohNode {
    /// Opens a session for `role` in `mission`, declares its liveliness
    /// token and starts watching the mission's tokens.
    pub fn open(
        mission: &str,
        role: Role,
        settings: ServiceSettings,
        opts: &ZenohOptions,
    ) -> Result<Self, OpenError> {
        settings.validate()?;
        let mission = MissionId::new(mission)?;
        let config = session_config(opts)?;
        let session = zenoh::open(config).wait().map_err(|e| OpenError::Zenoh {
            what: "open a session".into(),
            reason: e.to_string(),
        })?;
        let prefix = format!("{}/", mission.service_name("node"));
        let presence = Arc::new(ZenohPresence::new(prefix.clone()));
        let seen = presence.clone();
        let watch = session
            .liveliness()
            .declare_subscriber(format!("{prefix}**"))
            .history(true)
            .callback(move |s| seen.update(s.key_expr().as_str(), s.kind()))
            .wait()
            .map_err(|e| OpenError::Zenoh {
                what: format!("watch the liveliness tokens {prefix}**"),
                reason: e.to_string(),
            })?;
        let key = format!("{prefix}{}", token_tail(&role, std::process::id()));
        let token = session
            .liveliness()
            .declare_token(key.clone())
            .wait()
            .map_err(|e| OpenError::Name {
                name: key,
                reason: e.to_string(),
            })?;
        Ok(Self {
            _token: token,
            _watch: watch,
            presence,
            session,
            mission,
            role,
            settings,
        })
    }

    /// The mission.
    pub fn mission(&self) -> &MissionId {
        &self.mission
    }

    /// The role the token is named after.
    pub fn role(&self) -> &Role {
        &self.role
    }

    /// The settings every port is opened with.
    pub fn settings(&self) -> &ServiceSettings {
        &self.settings
    }

    /// The session (tests: its locators, raw publishers).
    pub fn session(&self) -> &zenoh::Session {
        &self.session
    }

    /// The mission's liveliness tokens seen by this session.
    pub fn presence(&self) -> Arc<ZenohPresence> {
        self.presence.clone()
    }

    /// The key expression `fc/<mission>/<tail>`.
    pub(crate) fn key(&self, tail: &str) -> String {
        self.mission.service_name(tail)
    }

    /// The swarm link of agent `id`.
    pub fn swarm(&self, id: u32) -> Result<ZenohSwarmLink, OpenError> {
        ZenohSwarmLink::open(self, id)
    }

    /// Agent `id`'s receiver of `sense/<id>`.
    pub fn sense_source(&self, id: u32) -> Result<ZenohSenseSource, OpenError> {
        ZenohSenseSource::open(self, id)
    }

    /// worldsim's sender on `sense/<id>`.
    pub fn sense_sink(&self, id: u32) -> Result<ZenohSenseSink, OpenError> {
        ZenohSenseSink::open(self, id)
    }

    /// Agent `id`'s sender on `cmd/<id>`.
    pub fn command_sink(&self, id: u32) -> Result<ZenohCommandSink, OpenError> {
        ZenohCommandSink::open(self, id)
    }

    /// worldsim's receiver on `cmd/*` for the UAVs `ids`.
    pub fn command_source(&self, ids: &[u32]) -> Result<ZenohCommandSource, OpenError> {
        ZenohCommandSource::open(self, ids)
    }

    /// Agent `id`'s beacons.
    pub fn beacons(&self, id: u32) -> Result<ZenohBeacons, OpenError> {
        ZenohBeacons::open(self, id)
    }
}
