//! The agent file: a versioned JSON document with everything needed to drive exactly as the
//! agent did after training (its configuration, feature normalisation and weights) and a summary
//! of the run that produced it. The CLI and the browser read and write the same files.

use crate::json::{FromJson, ToJson};

use super::compact::{Parts, COMPACT_FORMAT};
use super::eval::{Driver, EvalReport};
use super::policy::{Policy, PolicyWeights};
use crate::config::error::TrainError;
use crate::config::features::Normalisation;
use crate::config::preset::{Method, TrainConfig};

/// What the file says about the run that produced it.
#[derive(Clone, Debug, Default, PartialEq, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct TrainingSummary {
    /// Episodes trained.
    pub episodes: u32,
    /// Env steps taken.
    pub steps: u64,
    /// Gradient updates made.
    pub updates: u64,
    /// Mean stage reward of the last (up to) 20 episodes.
    pub last20_stage_reward: f64,
    /// Mean episode length of the last (up to) 20 episodes.
    pub last20_length: f64,
    /// Mean gym score of the last (up to) 20 episodes.
    pub last20_gym_score: f64,
    /// Evaluation metrics, when the file was evaluated after training.
    #[json(default, skip_serializing_if = "Option::is_none")]
    pub evaluation: Option<EvalReport>,
}

/// Identifies our agent files.
pub const AGENT_FORMAT: &str = "ensemble-racer-agent";
/// The agent file version this build reads and writes.
pub const AGENT_VERSION: u32 = 1;

/// A saved agent: everything needed to drive exactly as it did after training.
#[derive(Clone, Debug, ToJson, FromJson)]
#[json(deny_unknown_fields)]
pub struct AgentFile {
    /// Always [`AGENT_FORMAT`].
    pub format: String,
    /// Always [`AGENT_VERSION`] for files this build writes.
    pub version: u32,
    /// The training configuration (method, features, stages, …).
    pub config: TrainConfig,
    /// Feature normalisation the nets were trained with.
    pub normalisation: Normalisation,
    /// The learner's weights.
    pub weights: PolicyWeights,
    /// How it was trained.
    pub summary: TrainingSummary,
}

impl AgentFile {
    /// Wraps a trained learner.
    pub fn new(
        config: TrainConfig,
        normalisation: Normalisation,
        weights: PolicyWeights,
        summary: TrainingSummary,
    ) -> AgentFile {
        AgentFile {
            format: AGENT_FORMAT.into(),
            version: AGENT_VERSION,
            config,
            normalisation,
            weights,
            summary,
        }
    }

    /// Serialises to JSON.
    pub fn to_json(&self) -> Result<String, TrainError> {
        Ok(crate::json::to_string(self))
    }

    /// Parses and checks a file: format, version, configuration, normalisation and every
    /// weight shape. Any mismatch is an error naming what is wrong. A compact file
    /// ([`super::compact`]) reads as the plain one it was made from; one that holds the actor
    /// only is refused here (it drives but cannot be trained on: [`AgentFile::for_driving`]).
    pub fn from_json(json: &str) -> Result<(AgentFile, Policy), TrainError> {
        let (file, policy, parts) = AgentFile::read(json)?;
        if parts == Parts::Actor {
            return Err(TrainError::AgentFile(
                "this agent file holds the actor only (for watching, racing and evaluating): \
                 training on from it needs the full file"
                    .into(),
            ));
        }
        Ok((file, policy))
    }

    /// [`AgentFile::from_json`] for driving only (watching, racing, evaluating): an actor-only
    /// compact file is read too, its critics and target copies those of a fresh learner, which
    /// driving never uses.
    pub fn for_driving(json: &str) -> Result<(AgentFile, Policy), TrainError> {
        AgentFile::read(json).map(|(file, policy, _)| (file, policy))
    }

    fn read(json: &str) -> Result<(AgentFile, Policy, Parts), TrainError> {
        let max = crate::config::json::MAX_JSON_BYTES;
        if json.len() > max {
            return Err(TrainError::AgentFile(format!(
                "{} bytes is longer than the {max} an agent file may be",
                json.len()
            )));
        }
        if !json.trim_start().starts_with('{') {
            return Err(TrainError::AgentFile(
                "not an ensemble-racer agent (an agent file is a JSON object)".into(),
            ));
        }
        // The header first, every other field skipped unread: a file that is not ours says so
        // before anything large is built.
        let header = serde_json::from_str::<Header>(json)
            .map_err(|e| TrainError::AgentFile(format!("not valid JSON: {e}")))?;
        let format = header.format.as_ref().and_then(|f| f.as_str());
        let compact = format == Some(COMPACT_FORMAT);
        if format != Some(AGENT_FORMAT) && !compact {
            return Err(TrainError::AgentFile(format!(
                "not an ensemble-racer agent (format is {:?}, expected \"{AGENT_FORMAT}\")",
                crate::text::excerpt(format.unwrap_or("missing"))
            )));
        }
        if !compact {
            check_version(header.version)?;
        }
        // Then the whole file, strictly: unknown keys (at the top, in the configuration, in a
        // layer) and keys given twice are refused.
        let malformed = |e: String| TrainError::AgentFile(format!("malformed agent file: {e}"));
        let mut value = crate::config::json::strict_fields(json).map_err(malformed)?;
        let parts = if compact {
            super::compact::expand(&mut value, AGENT_FORMAT, AGENT_VERSION.into())
                .map_err(malformed)?
        } else {
            Parts::All
        };
        if parts == Parts::Actor {
            fill_from_fresh_learner(&mut value)?;
        }
        let file: AgentFile = crate::config::json::read_value(&value).map_err(malformed)?;
        drop(value);
        file.config.validate()?;
        file.normalisation
            .validate(file.config.features)
            .map_err(TrainError::AgentFile)?;
        file.weights
            .check_fits(file.config.method, &file.config.policy)
            .map_err(TrainError::AgentFile)?;
        file.weights
            .check_shape(&file.config.policy)
            .map_err(TrainError::AgentFile)?;
        if !matches!(file.weights, PolicyWeights::Cnn(_))
            && file.weights.state_dim() != file.config.features.dim()
        {
            return Err(TrainError::AgentFile(format!(
                "the nets take {} state inputs but the {:?} feature set has {}",
                file.weights.state_dim(),
                file.config.features,
                file.config.features.dim()
            )));
        }
        let policy = Policy::from_weights(&file.weights)?;
        Ok((file, policy, parts))
    }

    /// The file in the compact layout ([`super::compact`]), holding `parts`.
    pub fn to_compact_json(&self, parts: Parts) -> Result<String, TrainError> {
        let bad = |e: String| TrainError::AgentFile(e);
        let value = crate::json::to_value(self);
        Ok(super::compact::compact(value, parts)
            .map_err(bad)?
            .to_string())
    }

    /// Checks that training may continue from this agent under `cfg`: the same method, backbone
    /// and features, weights that fit, and no setting that contradicts the weights' shape.
    /// Anything else is an error naming the mismatch.
    pub fn check_continues_with(&self, cfg: &TrainConfig) -> Result<(), TrainError> {
        let was = &self.config;
        if was.method != cfg.method {
            return Err(TrainError::AgentFile(format!(
                "the agent was trained with method {}, not {}",
                was.method.name(),
                cfg.method.name()
            )));
        }
        if was.features != cfg.features || was.policy.backbone != cfg.policy.backbone {
            return Err(TrainError::AgentFile(format!(
                "the agent uses {:?} features and the {:?} backbone; the run asks for {:?} and {:?}",
                was.features, was.policy.backbone, cfg.features, cfg.policy.backbone
            )));
        }
        self.weights
            .check_fits(cfg.method, &cfg.policy)
            .map_err(TrainError::AgentFile)?;
        // The weights fix the shape: a run that asks for another one would write an agent file
        // whose configuration contradicts its weights.
        let (p, q) = (&was.policy, &cfg.policy);
        let shape = [
            (
                "ensemble_size",
                cfg.method == Method::Ensemble && p.ensemble_size != q.ensemble_size,
                format!("{} members", p.ensemble_size),
                format!("{}", q.ensemble_size),
            ),
            (
                "ensemble_weights",
                p.ensemble_weights != q.ensemble_weights,
                format!("{:?} weights", p.ensemble_weights),
                format!("{:?}", q.ensemble_weights),
            ),
            (
                "net.actor_hidden",
                p.net.actor_hidden != q.net.actor_hidden,
                format!("actor layers {:?}", p.net.actor_hidden),
                format!("{:?}", q.net.actor_hidden),
            ),
            (
                "net.critic_state_hidden",
                p.net.critic_state_hidden != q.net.critic_state_hidden,
                format!("critic layers {:?}", p.net.critic_state_hidden),
                format!("{:?}", q.net.critic_state_hidden),
            ),
            (
                "net.critic_joint_hidden",
                p.net.critic_joint_hidden != q.net.critic_joint_hidden,
                format!("joint critic layers {:?}", p.net.critic_joint_hidden),
                format!("{:?}", q.net.critic_joint_hidden),
            ),
        ];
        if let Some((field, _, has, asked)) = shape.iter().find(|s| s.1) {
            return Err(TrainError::AgentFile(format!(
                "the agent has {has}; the run asks for policy.{field} {asked}: drop that setting \
                 (the agent's shape is kept) or train from scratch"
            )));
        }
        Ok(())
    }
}

/// Refuses a plain agent file's version other than [`AGENT_VERSION`], or none.
fn check_version(version: Option<serde_json::Value>) -> Result<(), TrainError> {
    match version {
        Some(v) if v.as_u64() == Some(AGENT_VERSION as u64) => Ok(()),
        Some(v) if v.as_u64().is_some() => Err(TrainError::AgentFile(format!(
            "agent file version {v} is not supported (this build reads version {AGENT_VERSION})"
        ))),
        Some(v) => Err(TrainError::AgentFile(format!(
            "agent file version must be a whole number, got {}",
            crate::text::excerpt(&v.to_string())
        ))),
        None => Err(TrainError::AgentFile(format!(
            "agent file version is missing (this build reads version {AGENT_VERSION})"
        ))),
    }
}

/// An agent file's `format` and `version`, whatever their type, read from the text with every
/// other key skipped unparsed (as serde reads a struct of the two: either given twice is refused).
struct Header {
    format: Option<serde_json::Value>,
    version: Option<serde_json::Value>,
}

impl<'de> serde::Deserialize<'de> for Header {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Header, D::Error> {
        struct Keys;
        impl<'de> serde::de::Visitor<'de> for Keys {
            type Value = Header;

            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("struct Header")
            }

            fn visit_map<A: serde::de::MapAccess<'de>>(
                self,
                mut map: A,
            ) -> Result<Header, A::Error> {
                let mut header = Header {
                    format: None,
                    version: None,
                };
                while let Some(key) = map.next_key::<std::borrow::Cow<'de, str>>()? {
                    let (slot, name) = match &*key {
                        "format" => (&mut header.format, "format"),
                        "version" => (&mut header.version, "version"),
                        _ => {
                            map.next_value::<serde::de::IgnoredAny>()?;
                            continue;
                        }
                    };
                    if slot.is_some() {
                        return Err(serde::de::Error::duplicate_field(name));
                    }
                    *slot = map.next_value()?;
                }
                Ok(header)
            }
        }
        d.deserialize_struct("Header", &["format", "version"], Keys)
    }
}

/// An actor-only file's left-out nets from a fresh learner of the shape its configuration
/// gives. A configuration that does not read or validate is left for the full read to report.
fn fill_from_fresh_learner(value: &mut serde_json::Value) -> Result<(), TrainError> {
    let Ok(cfg) = crate::config::json::read_value::<TrainConfig>(&value["config"]) else {
        return Ok(());
    };
    cfg.validate()?;
    let fresh = Policy::new(&cfg.policy, cfg.method, cfg.features.dim(), 0)?.weights()?;
    // Through text, as agent files are written and read: no second serializer in the module.
    let fresh = crate::config::json::strict_value(&crate::json::to_string(&fresh))
        .map_err(TrainError::AgentFile)?;
    if let Some(weights) = value.get_mut("weights") {
        super::compact::fill_left_out(weights, &fresh);
    }
    Ok(())
}

impl Driver {
    /// The driver an agent file describes.
    pub fn from_file(file: &AgentFile, policy: Policy) -> Driver {
        let mut d = Driver::new(
            policy,
            file.config.features,
            file.normalisation.clone(),
            file.config.stages.final_speed_cap(),
            file.config.stages.f1,
        );
        d.action_repeat = file.config.action_repeat.max(1);
        d
    }
}
