//! The bridge's descriptor: which topics go out to Zenoh, which come in,
//! and how the Zenoh session is set up (peer on a LAN or client of a
//! router).
//!
//! ```toml
//! namespace = "mfnav"          # the local stack
//! allow_commands = false       # cmd_vel / waypoints from the network: off
//!
//! [zenoh]
//! mode = "peer"                # or "client" (then `connect` names the router)
//! listen = ["tcp/0.0.0.0:7447"]
//! connect = []
//! multicast_scouting = true    # find peers on the LAN
//!
//! [[out]]                      # iceoryx2 -> Zenoh
//! topic = "pose"
//! [[out]]
//! topic = "particles"
//! max_rate_hz = 2.0            # downsampled (the default for particles)
//!
//! [[in]]                       # Zenoh -> iceoryx2
//! topic = "nav_status"
//! from_namespace = "robot1"    # key mfnav/robot1/nav_status (default: namespace)
//! ```

use ipc_types::{DEFAULT_NAMESPACE, Topic, validate_namespace};
use mfnav_plumbing::Wake;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// How the bridge's Zenoh session finds the others.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// Talks directly to other peers (a LAN; discovery by multicast
    /// scouting or the `connect` list).
    #[default]
    Peer,
    /// Talks only to the router(s) in `connect`.
    Client,
}

impl Mode {
    /// Zenoh's name of the mode.
    pub fn as_str(self) -> &'static str {
        match self {
            Mode::Peer => "peer",
            Mode::Client => "client",
        }
    }
}

/// The Zenoh session's settings.
#[derive(Debug, Clone, PartialEq, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ZenohSettings {
    /// Peer or client.
    #[serde(default)]
    pub mode: Mode,
    /// Endpoints to listen on (`tcp/<address>:<port>`).
    #[serde(default)]
    pub listen: Vec<String>,
    /// Endpoints to connect to (peers or routers).
    #[serde(default)]
    pub connect: Vec<String>,
    /// Multicast scouting (peer discovery on the LAN); Zenoh's default (on)
    /// when not set.
    #[serde(default)]
    pub multicast_scouting: Option<bool>,
    /// Zenoh's shared-memory transport between processes of one host.
    #[serde(default)]
    pub shared_memory: bool,
    /// A full Zenoh configuration file (JSON5) used as the base instead of
    /// Zenoh's defaults; the settings above are laid over it. Relative to
    /// the descriptor.
    #[serde(default)]
    pub config: Option<PathBuf>,
}

/// One topic sent from the local stack to Zenoh.
#[derive(Debug, Clone, PartialEq)]
pub struct OutRoute {
    /// The topic.
    pub topic: Topic,
    /// At most this many samples a second (`None`: every sample).
    pub max_rate_hz: Option<f64>,
    /// How the bridge waits for the topic's samples (as a stack process's
    /// `wake`: `event`, `predictive`, `adaptive`, `busy`).
    pub wake: Wake,
}

/// One topic received from Zenoh into the local stack.
#[derive(Debug, Clone, PartialEq)]
pub struct InRoute {
    /// The topic.
    pub topic: Topic,
    /// The namespace in the key expression (`mfnav/<from_namespace>/<topic>`).
    pub from_namespace: String,
}

/// A checked descriptor.
#[derive(Debug, Clone, PartialEq)]
pub struct BridgeConfig {
    /// The local stack's namespace.
    pub namespace: String,
    /// Commands (cmd_vel, waypoints) may come in from the network.
    pub allow_commands: bool,
    /// Zenoh session settings.
    pub zenoh: ZenohSettings,
    /// Topics sent out.
    pub outgoing: Vec<OutRoute>,
    /// Topics taken in.
    pub incoming: Vec<InRoute>,
}

/// The default rate limit of a topic sent out: particle sets (311 KB each)
/// at 2 Hz, everything else at the stack's own rate.
pub fn default_max_rate_hz(topic: Topic) -> Option<f64> {
    match topic {
        Topic::Particles => Some(2.0),
        _ => None,
    }
}

/// Topics that move the robot or change its goal: taken in from the
/// network only with `allow_commands = true`.
pub fn is_command(topic: Topic) -> bool {
    matches!(topic, Topic::CmdVel | Topic::Waypoints)
}

/// A descriptor that cannot be used, with where and why.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read, or its TOML is malformed or has an
    /// unknown or mistyped field (the project's one TOML loader; its
    /// message names the file and the line).
    #[error(transparent)]
    Load(#[from] mfnav_config::ConfigError),
    /// A field's value is not usable.
    #[error("{path}: {field}: {message}")]
    Field {
        /// The file.
        path: String,
        /// The field (`out[1].topic`).
        field: String,
        /// What is wrong.
        message: String,
    },
}

/// A descriptor as written, before its checks (the command line's flags
/// are laid over it).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawConfig {
    /// `namespace`.
    #[serde(default)]
    pub namespace: Option<String>,
    /// `allow_commands`.
    #[serde(default)]
    pub allow_commands: bool,
    /// `[zenoh]`.
    #[serde(default)]
    pub zenoh: ZenohSettings,
    /// `[[out]]`.
    #[serde(default, rename = "out")]
    pub outgoing: Vec<RawOut>,
    /// `[[in]]`.
    #[serde(default, rename = "in")]
    pub incoming: Vec<RawIn>,
}

/// An `[[out]]` entry as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawOut {
    /// `topic`.
    pub topic: String,
    /// `max_rate_hz`.
    #[serde(default)]
    pub max_rate_hz: Option<f64>,
    /// `wake`.
    #[serde(default)]
    pub wake: Option<String>,
}

/// An `[[in]]` entry as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawIn {
    /// `topic`.
    pub topic: String,
    /// `from_namespace`.
    #[serde(default)]
    pub from_namespace: Option<String>,
}

impl RawConfig {
    /// Reads a descriptor file without checking it; a relative
    /// `zenoh.config` is resolved against the file's directory.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        let mut raw: Self = mfnav_config::load_toml(path)?;
        if let Some(c) = &mut raw.zenoh.config
            && c.is_relative()
        {
            *c = path.parent().unwrap_or(Path::new(".")).join(&*c);
        }
        Ok(raw)
    }

    /// Parses a descriptor's text without checking it.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        Ok(mfnav_config::parse_toml(text, origin)?)
    }
}

impl BridgeConfig {
    /// The topics sent out, by name, in descriptor order.
    pub fn out_topics(&self) -> Vec<&'static str> {
        self.outgoing.iter().map(|o| o.topic.as_str()).collect()
    }

    /// The topics taken in, by name, in descriptor order.
    pub fn in_topics(&self) -> Vec<&'static str> {
        self.incoming.iter().map(|i| i.topic.as_str()).collect()
    }

    /// Reads and checks a descriptor file.
    pub fn load(path: &Path) -> Result<Self, ConfigError> {
        Self::check(RawConfig::load(path)?, &path.display().to_string())
    }

    /// Parses and checks a descriptor's text; `origin` names it in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        Self::check(RawConfig::parse(text, origin)?, origin)
    }

    /// Checks a descriptor as written (and as the command line amended it);
    /// `origin` names it in errors.
    pub fn check(raw: RawConfig, origin: &str) -> Result<Self, ConfigError> {
        let field = |field: String, message: String| ConfigError::Field {
            path: origin.to_string(),
            field,
            message,
        };
        let namespace = raw
            .namespace
            .unwrap_or_else(|| DEFAULT_NAMESPACE.to_string());
        validate_namespace(&namespace).map_err(|e| field("namespace".into(), e.to_string()))?;
        let topic_of = |name: &str, at: String| {
            Topic::parse(name).ok_or_else(|| {
                let all: Vec<&str> = Topic::ALL.iter().map(|t| t.as_str()).collect();
                field(at, format!("{name:?} is not a topic ({})", all.join(", ")))
            })
        };
        let mut outgoing: Vec<OutRoute> = Vec::new();
        for (i, o) in raw.outgoing.iter().enumerate() {
            let topic = topic_of(&o.topic, format!("out[{i}].topic"))?;
            if outgoing.iter().any(|r| r.topic == topic) {
                return Err(field(
                    format!("out[{i}].topic"),
                    format!("{topic} is sent out twice"),
                ));
            }
            let max_rate_hz = match o.max_rate_hz {
                None => default_max_rate_hz(topic),
                Some(r) if r.is_infinite() && r > 0.0 => None,
                Some(r) if r.is_finite() && r > 0.0 => Some(r),
                Some(r) => {
                    return Err(field(
                        format!("out[{i}].max_rate_hz"),
                        format!("{r} is not a rate: a positive number of Hz (inf: no limit)"),
                    ));
                }
            };
            let wake = match &o.wake {
                None => Wake::Event,
                Some(w) => w
                    .parse::<Wake>()
                    .map_err(|e| field(format!("out[{i}].wake"), e))?,
            };
            outgoing.push(OutRoute {
                topic,
                max_rate_hz,
                wake,
            });
        }
        let mut incoming: Vec<InRoute> = Vec::new();
        for (i, r) in raw.incoming.iter().enumerate() {
            let topic = topic_of(&r.topic, format!("in[{i}].topic"))?;
            let from_namespace = r
                .from_namespace
                .clone()
                .unwrap_or_else(|| namespace.clone());
            validate_namespace(&from_namespace)
                .map_err(|e| field(format!("in[{i}].from_namespace"), e.to_string()))?;
            if is_command(topic) && !raw.allow_commands {
                return Err(field(
                    format!("in[{i}].topic"),
                    format!(
                        "{topic} from the network would command the robot; \
                         set allow_commands = true to take it in"
                    ),
                ));
            }
            if incoming.iter().any(|x| x.topic == topic) {
                return Err(field(
                    format!("in[{i}].topic"),
                    format!("{topic} is taken in twice (one publisher per topic and bridge)"),
                ));
            }
            if from_namespace == namespace && outgoing.iter().any(|o| o.topic == topic) {
                return Err(field(
                    format!("in[{i}].topic"),
                    format!(
                        "{topic} is also sent out under the same key (mfnav/{namespace}/{topic}): \
                         the bridge would send its own samples round in a loop"
                    ),
                ));
            }
            incoming.push(InRoute {
                topic,
                from_namespace,
            });
        }
        if raw.zenoh.mode == Mode::Client && raw.zenoh.connect.is_empty() {
            return Err(field(
                "zenoh.connect".into(),
                "client mode needs the router's endpoint (for example \"tcp/10.0.0.1:7447\")"
                    .into(),
            ));
        }
        for (i, e) in raw
            .zenoh
            .listen
            .iter()
            .chain(&raw.zenoh.connect)
            .enumerate()
        {
            if !e.contains('/') {
                let (list, at) = if i < raw.zenoh.listen.len() {
                    ("listen", i)
                } else {
                    ("connect", i - raw.zenoh.listen.len())
                };
                return Err(field(
                    format!("zenoh.{list}[{at}]"),
                    format!(
                        "{e:?} is not a Zenoh endpoint (<protocol>/<address>, e.g. tcp/127.0.0.1:7447)"
                    ),
                ));
            }
        }
        if outgoing.is_empty() && incoming.is_empty() {
            return Err(field(
                "out / in".into(),
                "no topic to bridge: add [[out]] or [[in]] entries".into(),
            ));
        }
        Ok(Self {
            namespace,
            allow_commands: raw.allow_commands,
            zenoh: raw.zenoh,
            outgoing,
            incoming,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<BridgeConfig, String> {
        BridgeConfig::parse(text, "b.toml").map_err(|e| e.to_string())
    }

    #[test]
    fn a_full_descriptor_is_read_with_its_defaults() {
        let c = parse(
            r#"
namespace = "robot1"
[zenoh]
mode = "peer"
listen = ["tcp/0.0.0.0:7447"]
multicast_scouting = false
[[out]]
topic = "pose"
[[out]]
topic = "particles"
[[out]]
topic = "scan"
max_rate_hz = 10
wake = "predictive"
[[in]]
topic = "nav_status"
from_namespace = "operator"
"#,
        )
        .unwrap();
        assert_eq!(c.namespace, "robot1");
        assert_eq!(c.outgoing[0].max_rate_hz, None);
        assert_eq!(c.outgoing[0].wake, Wake::Event);
        assert_eq!(
            c.outgoing[1].max_rate_hz,
            Some(2.0),
            "particles are downsampled"
        );
        assert_eq!(c.outgoing[2].max_rate_hz, Some(10.0));
        assert_eq!(c.outgoing[2].wake, Wake::Predictive);
        assert_eq!(c.incoming[0].from_namespace, "operator");
        assert_eq!(c.zenoh.multicast_scouting, Some(false));
        let c = parse("[[out]]\ntopic = \"particles\"\nmax_rate_hz = inf\n").unwrap();
        assert_eq!(c.namespace, DEFAULT_NAMESPACE);
        assert_eq!(c.outgoing[0].max_rate_hz, None, "inf lifts the limit");
    }

    #[test]
    fn commands_from_the_network_are_off_unless_enabled() {
        let e = parse("[[in]]\ntopic = \"cmd_vel\"\n").unwrap_err();
        assert!(
            e.contains("in[0].topic") && e.contains("allow_commands"),
            "{e}"
        );
        let e = parse("[[in]]\ntopic = \"waypoints\"\n").unwrap_err();
        assert!(e.contains("allow_commands"), "{e}");
        assert!(parse("allow_commands = true\n[[in]]\ntopic = \"cmd_vel\"\n").is_ok());
    }

    #[test]
    fn mistakes_name_the_field() {
        let cases = [
            ("[[out]]\ntopic = \"posse\"\n", "out[0].topic"),
            (
                "[[out]]\ntopic = \"pose\"\nmax_rate_hz = 0\n",
                "out[0].max_rate_hz",
            ),
            (
                "[[out]]\ntopic = \"pose\"\nmax_rate_hz = nan\n",
                "out[0].max_rate_hz",
            ),
            (
                "[[out]]\ntopic = \"pose\"\n[[out]]\ntopic = \"pose\"\n",
                "out[1].topic",
            ),
            (
                "[[out]]\ntopic = \"pose\"\n[[in]]\ntopic = \"pose\"\n",
                "in[0].topic",
            ),
            (
                "[zenoh]\nmode = \"client\"\n[[out]]\ntopic = \"pose\"\n",
                "zenoh.connect",
            ),
            (
                "[zenoh]\nconnect = [\"localhost:7447\"]\n[[out]]\ntopic = \"pose\"\n",
                "zenoh.connect[0]",
            ),
            (
                "namespace = \"a b\"\n[[out]]\ntopic = \"pose\"\n",
                "namespace",
            ),
            ("", "no topic to bridge"),
        ];
        for (text, expect) in cases {
            let e = parse(text).unwrap_err();
            assert!(
                e.starts_with("b.toml: ") && e.contains(expect),
                "{text:?}: {e}"
            );
        }
        // Syntax and unknown fields: toml's message, with the line.
        let e = parse("[[out]]\ntopic = \"pose\"\nrate = 3\n").unwrap_err();
        assert!(e.contains("rate") && e.contains("line 3"), "{e}");
        // The same topic in and out under different keys is no loop.
        assert!(
            parse("[[out]]\ntopic = \"pose\"\n[[in]]\ntopic = \"pose\"\nfrom_namespace = \"r2\"\n")
                .is_ok()
        );
    }
}
