//! Loading, validating, generating and overriding a [`Scenario`].

use std::path::Path;
use std::sync::Arc;

use crate::error::{ConfigError, Diagnostic};
use crate::schema::Scenario;
use crate::source::{self, SourceInfo};
use crate::validate::{self, Violation};
use crate::world::{self, WorldSpec};

/// Reads, parses and validates the scenario file at `path`.
pub fn load(path: &Path) -> Result<Scenario, ConfigError> {
    let origin = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ConfigError::Io {
        origin: origin.clone(),
        source,
    })?;
    parse(&text, &origin)
}

/// Parses and validates scenario `text`; `origin` (a file name or label)
/// prefixes every error message.
pub fn parse(text: &str, origin: &str) -> Result<Scenario, ConfigError> {
    if let Err(e) = toml::de::DeTable::parse(text) {
        return Err(ConfigError::Syntax(Diagnostic {
            origin: origin.to_string(),
            position: e.span().map(|s| source::line_col(text, s.start)),
            key: None,
            message: e.message().trim().to_string(),
        }));
    }
    let mut scenario: Scenario = toml::from_str(text).map_err(|e| {
        let span = e.span();
        ConfigError::Schema(Diagnostic {
            origin: origin.to_string(),
            position: span.as_ref().map(|s| source::line_col(text, s.start)),
            key: span.and_then(|s| source::key_at(text, s.start)),
            message: e.message().trim().to_string(),
        })
    })?;
    scenario.source = SourceInfo {
        origin: origin.to_string(),
        text: Some(Arc::from(text)),
        overridden: Vec::new(),
    };
    scenario.validate()?;
    Ok(scenario)
}

impl Scenario {
    /// The built-in forest scenario ([`crate::FOREST_TOML`]).
    pub fn forest() -> Result<Self, ConfigError> {
        parse(crate::FOREST_TOML, "<built-in forest.toml>")
    }

    /// Label of the text this scenario was parsed from.
    pub fn origin(&self) -> &str {
        &self.source.origin
    }

    /// Checks every rule of DESIGN §8 (including that the procedural forest
    /// can be placed and that start, goal and the start formation are free).
    pub fn validate(&self) -> Result<(), ConfigError> {
        validate::check_values(self).map_err(|v| self.invalid(v))?;
        let world = self.world()?;
        validate::check_start_goal(self, &world).map_err(|v| self.invalid(v))
    }

    /// The world actually flown: explicit obstacles, then the trunks of
    /// `[world.random_forest]` drawn from `mission.seed` (same seed ⇒ same
    /// world). Errors name `world.random_forest.count` when the trunks cannot
    /// all be placed.
    pub fn world(&self) -> Result<WorldSpec, ConfigError> {
        let w = &self.world;
        let mut obstacles = w.obstacles.clone();
        if let Some(forest) = &w.random_forest {
            let trunks =
                world::generate_forest(forest, w, self.mission.seed).map_err(|placed| {
                    self.invalid((
                    "world.random_forest.count".into(),
                    format!(
                        "only {placed} of {} trunks fit (radius {:?}, min_gap {:?}, keep_clear, \
                         explicit obstacles) within the sampling budget; lower count, radius or \
                         min_gap, or widen the area",
                        forest.count, forest.radius, forest.min_gap
                    ),
                ))
                })?;
            obstacles.extend(trunks);
        }
        Ok(WorldSpec {
            min: w.min,
            max: w.max,
            ground: w.ground,
            obstacles,
            vehicle_radius: self.vehicle.radius,
        })
    }

    /// UAV positions of the initial formation (preferred shape at s_pref,
    /// rotation theta_pref, facing the goal): what worldsim spawns.
    pub fn start_positions(&self) -> Vec<[f64; 3]> {
        validate::start_formation(self)
    }

    /// The simulated time between two planning steps (s): the time the
    /// formation needs for half a step at the preferred speed,
    /// `T = step_length / (2 v_pref)`. With `step_length / v_pref` (one
    /// full step) the UAVs would reach every target and slow down before
    /// the next one arrives; planning twice per step keeps the target about
    /// one step ahead, so they fly at ≈ v_pref without stopping — the
    /// "uninterrupted flight" the thesis asks of its step length (§4.2).
    pub fn planning_period(&self) -> f64 {
        self.planner.step_length / (2.0 * self.vehicle.v_pref)
    }

    /// Setpoint periods per planning period: `ceil(T · setpoint_hz)`, so
    /// the setpoints come at least at `vehicle.setpoint_hz` and every
    /// planning period holds a whole number of them (0.34375 s at 20 Hz:
    /// 7 periods of 49.1 ms).
    pub fn setpoint_ticks(&self) -> u32 {
        ((self.planning_period() * self.vehicle.setpoint_hz) - 1e-9)
            .ceil()
            .max(1.0) as u32
    }

    /// The scenario as TOML text (every key, defaults included).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// The same scenario with `mission.uavs = n`, re-validated.
    pub fn with_uavs(self, n: usize) -> Result<Self, ConfigError> {
        self.with_override("mission.uavs", format!("--uavs {n}"), |s| {
            s.mission.uavs = n
        })
    }

    /// The same scenario with `mission.seed = seed`, re-validated (the
    /// procedural forest changes with it).
    pub fn with_seed(self, seed: u64) -> Result<Self, ConfigError> {
        self.with_override("mission.seed", format!("--seed {seed}"), |s| {
            s.mission.seed = seed
        })
    }

    fn with_override(
        mut self,
        key: &str,
        label: String,
        apply: impl FnOnce(&mut Self),
    ) -> Result<Self, ConfigError> {
        apply(&mut self);
        self.source.overridden.push((key.to_string(), label));
        self.validate()?;
        Ok(self)
    }

    /// Sets the dotted `key` (`weights.w_t`, `formation.s_pref`,
    /// `world.obstacles[0].radius`) to `value`, written as a TOML value
    /// (`0.5`, `true`, `[1.0, 2.0]`; anything that is not TOML is taken as a
    /// string, so `formation.shape=lattice` works), and re-validates. On error
    /// the scenario is unchanged.
    pub fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
        self.set_all(&[(key, value)])
    }

    /// Sets every `(key, value)` in turn as [`Scenario::set`] does, then
    /// validates once: keys that only make sense together
    /// (`formation.shape=lattice` with a team whose polygon would not
    /// fit) are judged together, whatever their order. On error the
    /// scenario is unchanged.
    pub fn set_all<K: AsRef<str>, V: AsRef<str>>(
        &mut self,
        sets: &[(K, V)],
    ) -> Result<(), ConfigError> {
        let mut new = self.clone();
        for (key, value) in sets {
            new = new.set_unchecked(key.as_ref(), value.as_ref())?;
        }
        new.validate()?;
        *self = new;
        Ok(())
    }

    /// One `key = value` on a copy of the scenario, not validated.
    fn set_unchecked(&self, key: &str, value: &str) -> Result<Scenario, ConfigError> {
        let label = format!("--set {key}={value}");
        let origin = self.origin_with_overrides(Some((key, &label)));
        let schema_err = |message: String| {
            ConfigError::Schema(Diagnostic {
                origin: origin.clone(),
                position: None,
                key: Some(key.to_string()),
                message,
            })
        };
        let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| toml::Value::String(value.to_string()));
        let mut root = toml::Value::try_from(self).map_err(|e| schema_err(e.to_string()))?;
        let segments = source::segments(key);
        if segments.is_empty() {
            return Err(schema_err("empty key".into()));
        }
        let mut slot = &mut root;
        for seg in &segments {
            slot = match (seg, slot) {
                (source::Segment::Key(k), toml::Value::Table(t)) => t
                    .entry(k.to_string())
                    .or_insert_with(|| toml::Value::Table(toml::Table::new())),
                (source::Segment::Index(i), toml::Value::Array(a)) => {
                    let len = a.len();
                    a.get_mut(*i).ok_or_else(|| {
                        schema_err(format!(
                            "index {i} out of range (the array has {len} elements)"
                        ))
                    })?
                }
                (seg, _) => {
                    return Err(schema_err(format!("no such key ({seg:?} does not apply)")));
                }
            };
        }
        *slot = parsed;
        let mut new: Scenario = root
            .try_into()
            .map_err(|e: toml::de::Error| schema_err(e.message().trim().to_string()))?;
        new.source = self.source.clone();
        new.source.overridden.push((key.to_string(), label));
        Ok(new)
    }

    /// A validation error for `(key, message)`, located in the source text
    /// unless the key was overridden after parsing.
    pub(crate) fn invalid(&self, (key, message): Violation) -> ConfigError {
        let src = &self.source;
        let is_under = |k: &str| {
            key == k || key.starts_with(&format!("{k}.")) || key.starts_with(&format!("{k}["))
        };
        let position = if src.overridden.iter().any(|(k, _)| is_under(k)) {
            None
        } else {
            src.text.as_deref().and_then(|t| source::locate(t, &key))
        };
        ConfigError::Invalid(Diagnostic {
            origin: self.origin_with_overrides(None),
            position,
            key: (!key.is_empty()).then_some(key),
            message,
        })
    }

    /// `origin (--uavs 24, --set weights.w_t=2)`: the origin and every
    /// override applied since parsing (the last one per key), plus `extra`.
    fn origin_with_overrides(&self, extra: Option<(&str, &str)>) -> String {
        let mut latest: Vec<(&str, &str)> = Vec::new();
        let all = self
            .source
            .overridden
            .iter()
            .map(|(k, l)| (k.as_str(), l.as_str()))
            .chain(extra);
        for (k, l) in all {
            latest.retain(|(k2, _)| *k2 != k);
            latest.push((k, l));
        }
        if latest.is_empty() {
            return self.source.origin.clone();
        }
        let labels: Vec<&str> = latest.iter().map(|(_, l)| *l).collect();
        format!("{} ({})", self.source.origin, labels.join(", "))
    }
}
