//! A scenario: its parameters ([`Scenario`]), and a scenario from flat named options (`rpm = 80`, `tool_seed = 9`, `mag = true`,
//! `pose_min_s = 8`): the names are the parameter structs' own fields, with the tool's
//! and the magnetometer's fields at the same level as the scenario's, and a `[min, max]`
//! pair as `name_min_unit` / `name_max_unit` (`pose_s` as `pose_min_s` and `pose_max_s`).
//! The command line spells them with dashes (`--pose-min-s`); the Python package takes
//! them as keywords. Every default is the struct's `Default`.

use super::drilling::{self, DrillingParams};
use super::error::SimError;
use super::handheld::{self, HandheldParams};
use super::multiaxis::{self, MultiaxisParams};
use super::output::SimOutput;
use super::tool::{MagParams, ToolParams};
use super::turntable::{self, TurntableParams};
use serde::Deserialize;
use serde_json::Value;

/// A scenario with its parameters (`gyrocomp simulate turntable|multiaxis|drilling`).
#[derive(Clone, Debug, PartialEq)]
pub enum Scenario {
    /// Turntable (paper 3.1): level, constant rate about the vertical z axis.
    Turntable(TurntableParams),
    /// Multi-position sequence: rotations about x, y, z in both senses with static
    /// pauses, so all 12 parameters are identifiable from gravity.
    Multiaxis(MultiaxisParams),
    /// Vertical drilling section (paper 3.2): string rotation with stick-slip, a
    /// connection pause, vibration and shocks.
    Drilling(DrillingParams),
    /// Hand-held multi-position session of a consumer IMU (imu_tk's protocol).
    Handheld(HandheldParams),
}

impl Scenario {
    /// Scenario name (`turntable`, `multiaxis`, `drilling`, `handheld`).
    pub fn name(&self) -> &'static str {
        match self {
            Scenario::Turntable(_) => "turntable",
            Scenario::Multiaxis(_) => "multiaxis",
            Scenario::Drilling(_) => "drilling",
            Scenario::Handheld(_) => "handheld",
        }
    }

    /// The scenario's tool options (e.g. to set an explicit sensor).
    pub fn tool_mut(&mut self) -> &mut ToolParams {
        match self {
            Scenario::Turntable(p) => &mut p.tool,
            Scenario::Multiaxis(p) => &mut p.tool,
            Scenario::Drilling(p) => &mut p.tool,
            Scenario::Handheld(p) => &mut p.tool,
        }
    }

    /// Run the scenario with motion/noise seed `seed`.
    pub fn simulate(&self, seed: u64) -> Result<SimOutput, SimError> {
        match self {
            Scenario::Turntable(p) => turntable::simulate(p, seed),
            Scenario::Multiaxis(p) => multiaxis::simulate(p, seed),
            Scenario::Drilling(p) => drilling::simulate(p, seed),
            Scenario::Handheld(p) => handheld::simulate(p, seed),
        }
    }
}

/// The scenario names, in the order a user is shown them.
pub const SCENARIOS: [&str; 4] = ["turntable", "multiaxis", "drilling", "handheld"];

/// Why a set of options does not make a scenario.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum OptionError {
    /// The scenario name is not one of [`SCENARIOS`].
    #[error("scenario: '{0}' is not one of 'turntable', 'multiaxis', 'drilling', 'handheld'")]
    UnknownScenario(String),
    /// The scenario has no option of this name.
    #[error("{scenario} has no option '{name}'; its options are {known}")]
    UnknownOption {
        /// The scenario.
        scenario: &'static str,
        /// The name given.
        name: String,
        /// Every option name of the scenario.
        known: String,
    },
    /// The value is not of the option's type.
    #[error("invalid value {value} for '{name}': {reason}")]
    InvalidValue {
        /// The option.
        name: String,
        /// The value given, as JSON.
        value: String,
        /// What was expected.
        reason: String,
    },
}

/// The default scenario of a name.
pub fn default_scenario(name: &str) -> Result<Scenario, OptionError> {
    Ok(match name {
        "turntable" => Scenario::Turntable(TurntableParams::default()),
        "multiaxis" => Scenario::Multiaxis(MultiaxisParams::default()),
        "drilling" => Scenario::Drilling(DrillingParams::default()),
        "handheld" => Scenario::Handheld(HandheldParams::default()),
        other => return Err(OptionError::UnknownScenario(other.to_string())),
    })
}

/// Where a flat name lives in the scenario's JSON: the nested object (`None` at the top,
/// `"tool"` or `"mag"`), the field, and the index of a `[min, max]` pair.
type Slot = (Option<&'static str>, String, Option<usize>);

/// The field names of a struct that derives `Deserialize`, every one of them (also
/// those its `Serialize` skips at their default), read from what it asks a deserializer
/// for.
fn field_names<'de, T: Deserialize<'de>>() -> &'static [&'static str] {
    struct Probe<'a>(&'a mut &'static [&'static str]);
    #[derive(Debug)]
    struct Stop;
    impl std::fmt::Display for Stop {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.write_str("field names read")
        }
    }
    impl std::error::Error for Stop {}
    impl serde::de::Error for Stop {
        fn custom<M: std::fmt::Display>(_: M) -> Self {
            Stop
        }
    }
    impl<'de> serde::Deserializer<'de> for Probe<'_> {
        type Error = Stop;
        fn deserialize_any<V: serde::de::Visitor<'de>>(self, _: V) -> Result<V::Value, Stop> {
            Err(Stop)
        }
        fn deserialize_struct<V: serde::de::Visitor<'de>>(
            self,
            _: &'static str,
            fields: &'static [&'static str],
            _: V,
        ) -> Result<V::Value, Stop> {
            *self.0 = fields;
            Err(Stop)
        }
        serde::forward_to_deserialize_any! {
            bool i8 i16 i32 i64 i128 u8 u16 u32 u64 u128 f32 f64 char str string bytes
            byte_buf option unit unit_struct newtype_struct seq tuple tuple_struct map enum
            identifier ignored_any
        }
    }
    let mut fields: &'static [&'static str] = &[];
    let _ = T::deserialize(Probe(&mut fields));
    fields
}

/// The scenario's parameters as JSON, and its flat options with where each lives.
fn slots(s: &Scenario) -> (Value, Vec<(String, Slot)>) {
    let (v, top) = match s {
        Scenario::Turntable(p) => (serde_json::to_value(p), field_names::<TurntableParams>()),
        Scenario::Multiaxis(p) => (serde_json::to_value(p), field_names::<MultiaxisParams>()),
        Scenario::Drilling(p) => (serde_json::to_value(p), field_names::<DrillingParams>()),
        Scenario::Handheld(p) => (serde_json::to_value(p), field_names::<HandheldParams>()),
    };
    let v = v.unwrap_or(Value::Null);
    let mut out = Vec::new();
    let nests: [(Option<&'static str>, &[&str]); 3] = [
        (None, top),
        (Some("mag"), field_names::<MagParams>()),
        (Some("tool"), field_names::<ToolParams>()),
    ];
    // a scenario without a magnetometer (multiaxis) has no `mag` block
    for (nest, fields) in nests
        .into_iter()
        .filter(|(n, _)| n.is_none_or(|n| top.contains(&n)))
    {
        for &k in fields {
            // `sensor` is set from a truth file, not as an option; the nests are flattened
            if (nest == Some("tool") && k == "sensor")
                || (nest.is_none() && (k == "tool" || k == "mag"))
            {
                continue;
            }
            let obj = match nest {
                Some(n) => v.get(n),
                None => Some(&v),
            };
            // a field its Serialize skips (at its default) reads as null: its default
            let x = obj.and_then(|o| o.get(k)).cloned().unwrap_or(Value::Null);
            match x {
                Value::Array(a) if a.len() == 2 && k != "mag_field" => {
                    let (stem, unit) = k.rsplit_once('_').unwrap_or((k, ""));
                    for (i, end) in ["min", "max"].iter().enumerate() {
                        let name = format!("{stem}_{end}_{unit}");
                        out.push((name, (nest, k.to_string(), Some(i))));
                    }
                }
                _ => out.push((k.to_string(), (nest, k.to_string(), None))),
            }
        }
    }
    (v, out)
}

/// Every option of a scenario with its default, in the parameter structs' order (the
/// scenario's own, then the magnetometer's, then the tool's).
pub fn options_of(name: &str) -> Result<Vec<(String, Value)>, OptionError> {
    let s = default_scenario(name)?;
    let (v, slots) = slots(&s);
    Ok(slots
        .into_iter()
        .map(|(n, slot)| {
            let x = get(&v, &slot).cloned().unwrap_or(Value::Null);
            (n, x)
        })
        .collect())
}

fn get<'a>(v: &'a Value, (nest, field, i): &Slot) -> Option<&'a Value> {
    let obj = match nest {
        Some(n) => v.get(n)?,
        None => v,
    };
    let x = obj.get(field)?;
    match i {
        Some(i) => x.get(*i),
        None => Some(x),
    }
}

fn get_mut<'a>(v: &'a mut Value, (nest, field, i): &Slot) -> Option<&'a mut Value> {
    let obj = match nest {
        Some(n) => v.get_mut(*n)?,
        None => v,
    };
    // a field its Serialize skipped at its default is added when it is set
    let x = obj
        .as_object_mut()?
        .entry(field.clone())
        .or_insert(Value::Null);
    match i {
        Some(i) => x.get_mut(*i),
        None => Some(x),
    }
}

/// The scenario `name` with `options` set over its defaults. A value must have the
/// field's type (a number for a number, `true`/`false` for a switch, a list for
/// `mag_field`, a choice's name for `grade` and `gyro_timing`); its range is checked
/// when the scenario is simulated.
pub fn scenario_with(name: &str, options: &[(String, Value)]) -> Result<Scenario, OptionError> {
    let mut s = default_scenario(name)?;
    let scenario = s.name();
    let (mut v, slots) = slots(&s);
    for (key, x) in options {
        let Some((_, slot)) = slots.iter().find(|(n, _)| n == key) else {
            return Err(OptionError::UnknownOption {
                scenario,
                name: key.clone(),
                known: slots
                    .iter()
                    .map(|(n, _)| n.as_str())
                    .collect::<Vec<_>>()
                    .join(", "),
            });
        };
        if let Some(cell) = get_mut(&mut v, slot) {
            *cell = x.clone();
        }
        // each value is tried at once, so the error names the option that broke it
        s = from_value(scenario, v.clone()).map_err(|e| OptionError::InvalidValue {
            name: key.clone(),
            value: x.to_string(),
            reason: in_words(&e.to_string()),
        })?;
    }
    Ok(s)
}

/// serde's message with the Rust types in words (`expected f64` -> `expected a number`).
fn in_words(msg: &str) -> String {
    msg.replace("expected f64", "expected a number")
        .replace("expected u64", "expected a whole number")
        .replace("expected usize", "expected a whole number")
        .replace("expected a boolean", "expected true or false")
}

fn from_value(scenario: &str, v: Value) -> serde_json::Result<Scenario> {
    Ok(match scenario {
        "turntable" => Scenario::Turntable(serde_json::from_value(v)?),
        "multiaxis" => Scenario::Multiaxis(serde_json::from_value(v)?),
        "drilling" => Scenario::Drilling(serde_json::from_value(v)?),
        _ => Scenario::Handheld(serde_json::from_value(v)?),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    #[test]
    fn no_options_give_the_defaults() {
        for name in SCENARIOS {
            assert_eq!(
                scenario_with(name, &[]).unwrap(),
                default_scenario(name).unwrap()
            );
        }
    }

    #[test]
    fn options_reach_their_fields_at_every_level() {
        let s = scenario_with(
            "handheld",
            &[
                ("pose_min_s".into(), json!(8.0)),
                ("pose_max_s".into(), json!(10)),
                ("tool_seed".into(), json!(9)),
                ("mag".into(), json!(true)),
                ("gyro_timing".into(), json!("trailing")),
                ("mag_field".into(), json!([0.1, 0.0, 0.4])),
                ("grade".into(), json!("hobby")),
                ("gyro_delay_ms".into(), json!(2.5)),
            ],
        )
        .unwrap();
        let Scenario::Handheld(p) = s else {
            panic!("a hand-held scenario")
        };
        assert_eq!(p.pose_s, [8.0, 10.0]);
        assert_eq!(p.tool.tool_seed, 9);
        assert!(p.mag.mag);
        assert_eq!(p.mag.mag_field, vec![0.1, 0.0, 0.4]);
        assert_eq!(p.tool.gyro_timing, crate::imu::GyroTiming::Trailing);
        assert_eq!(p.tool.grade, Some(crate::sim::Grade::Hobby));
        assert_eq!(p.tool.gyro_delay_ms, 2.5);
    }

    #[test]
    fn a_wrong_name_or_type_is_refused_with_the_option() {
        let e = scenario_with("drilling", &[("rpmm".into(), json!(3))]).unwrap_err();
        assert!(matches!(&e, OptionError::UnknownOption { name, .. } if name == "rpmm"));
        assert!(e.to_string().contains("rpm,"), "{e}");
        let e = scenario_with("drilling", &[("rpm".into(), json!("fast"))]).unwrap_err();
        assert!(
            matches!(&e, OptionError::InvalidValue { name, .. } if name == "rpm"),
            "{e}"
        );
        assert!(e.to_string().contains("expected a number"), "{e}");
        assert!(default_scenario("flight").is_err());
    }

    #[test]
    fn every_option_is_listed_once_with_its_default() {
        let o = options_of("handheld").unwrap();
        let names: Vec<_> = o.iter().map(|(n, _)| n.as_str()).collect();
        for n in [
            "poses",
            "pose_min_s",
            "move_angle_max_deg",
            "mag",
            "tool_seed",
        ] {
            assert_eq!(names.iter().filter(|x| **x == n).count(), 1, "{n}");
        }
        assert!(!names.contains(&"sensor") && !names.contains(&"tool"));
    }
}
