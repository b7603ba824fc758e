//! params.json, typed: one [`ParamsFile`] that `gyrocomp calibrate` and `import` write
//! and that `objective --params`, `compensate`, `survey`, `export` and the Python package
//! read, through the same serde code both ways.
//!
//! A file gyrocomp writes carries `format_version` ([`FORMAT_VERSION`]) and is read
//! strictly: a field gyrocomp does not know is refused with its line and column (a typo in
//! a hand-edited file is not silently ignored), and a newer version is refused with what
//! to do. A document without `format_version` (a truth.json, a params.json written before
//! the field existed, a hand-written `{"q": [...]}`) is read leniently, as before: its
//! gyro model from `P` and `bias_rad_s` or `q`, and the blocks gyrocomp reads back.
//!
//! Fields are declared in the order the file lists them (alphabetical, the order the
//! files had when they were built as JSON maps), so a file's bytes did not change when it
//! became typed. The blocks written for people and other tools (the identifiability, the
//! history, the self-check, the logs' reports) are JSON values: gyrocomp writes them and
//! never reads them back. Those it reads back are typed: the model, `accel`,
//! `gyro_timing` ([`super::timing::TimingReport`]) and `objective`.
//!
//! Adding a field: declare it here (with `default` and `skip_serializing_if` when a
//! document may lack it) and fill it where a calibration is turned into a file, here too
//! ([`ParamsFile::of_calibration`], [`ParamsFile::of_real`]); the command line and Python
//! write and read it through this type.

use super::apply::accel_block;
use super::outcome::RealCalibration;
use crate::calibrate::{Calibration, MethodKind};
use crate::error::{Error, Result};
use crate::model::{ErrorModel, ModelError, ModelJson};
use crate::session::AccelModel;
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// The version of params.json this gyrocomp writes and reads strictly.
pub const FORMAT_VERSION: u32 = 1;

/// The objective a calibration ran on, and why (params.json's `objective`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectiveBlock {
    /// `gravity` (eq. 5) or `poses` (pose to pose).
    pub kind: super::options::ObjectiveKind,
    /// Why, in words.
    pub reason: String,
}

/// A params.json document. Invariant: `P`, `bias_rad_s` and `q` describe one model
/// (checked on reading), and `format_version` is [`FORMAT_VERSION`] in every file written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ParamsFile {
    /// G in deg/s per g, rows (informative; ignored on reading).
    #[serde(
        rename = "G_deg_s_per_g",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub g_deg_s_per_g: Option<[[f64; 3]; 3]>,
    /// The g-sensitivity G, rad/s per g, rows (absent: none).
    #[serde(
        rename = "G_rad_s_per_g",
        default,
        skip_serializing_if = "Option::is_none"
    )]
    pub g_rad_s_per_g: Option<[[f64; 3]; 3]>,
    /// The compensation matrix P, rows: ω = P (ω_raw − b − G f).
    #[serde(rename = "P")]
    pub p: [[f64; 3]; 3],
    /// The accelerometer model applied before the gyro's (null or absent: none; written
    /// as null when there is none, so a reader sees that none was found).
    #[serde(default, serialize_with = "sorted")]
    pub accel: Option<AccelModel>,
    /// The bias, deg/h (informative; ignored on reading).
    pub bias_deg_h: [f64; 3],
    /// The bias b, rad/s.
    pub bias_rad_s: [f64; 3],
    /// Each log's own bias, rad/s (the pose-to-pose path: one P and G, a bias per log).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub biases_rad_s: Option<Vec<[f64; 3]>>,
    /// The optimiser's box.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bounds: Option<Value>,
    /// Wall time of the calibration, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub elapsed_s: Option<f64>,
    /// Objective evaluations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub evaluations: Option<u64>,
    /// [`FORMAT_VERSION`] when gyrocomp wrote it.
    pub format_version: u32,
    /// The gyro's timing: the convention and the delay the calibration applied and found
    /// (`compensate` and `survey` apply its `convention` and `delay_s`).
    #[serde(
        default,
        skip_serializing_if = "Option::is_none",
        serialize_with = "sorted"
    )]
    pub gyro_timing: Option<super::timing::TimingReport>,
    /// Eq. 5's held-out check and what it wrote.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub held_out: Option<Value>,
    /// The best objective by iteration.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub history: Option<Value>,
    /// Which directions the log determined, with their standard errors.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub identifiability: Option<Value>,
    /// The file and format an imported calibration came from.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub imported_from: Option<Value>,
    /// LM's initial attitude offset about body x and y, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub initial_attitude_offset_deg: Option<[f64; 2]>,
    /// Iterations.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u64>,
    /// The first log's name.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub log: Option<String>,
    /// Every log's report: clock, static intervals, accelerometer fit, pose checks.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub logs: Option<Value>,
    /// The method.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub method: Option<MethodKind>,
    /// The model family the self-check chose, and why.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub model_family: Option<Value>,
    /// The objective the calibration ran on.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective: Option<ObjectiveBlock>,
    /// J at the end, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective_deg: Option<f64>,
    /// J at the start, deg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective_initial_deg: Option<f64>,
    /// The gravity objective's options.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub objective_options: Option<Value>,
    /// Each of the 12 parameters: value, determined, standard error.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parameters: Option<Value>,
    /// The 12-vector Q (P row-major, then b).
    pub q: Vec<f64>,
    /// LM's reference offset, mg.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reference_offset_mg: Option<[f64; 3]>,
    /// The seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// The self-check's scores and tests.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub self_check: Option<Value>,
    /// The pose-to-pose stages.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stages: Option<Value>,
    /// Every warning, one line each.
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// A block serialized as a JSON map, whose keys are sorted: the order the files had when
/// they were built as JSON values.
fn sorted<T: Serialize, S: serde::Serializer>(v: &T, s: S) -> std::result::Result<S::Ok, S::Error> {
    serde_json::to_value(v)
        .map_err(serde::ser::Error::custom)?
        .serialize(s)
}

/// `v` as a JSON value (with sorted keys), or null if it cannot be one.
pub fn block<T: Serialize>(v: &T) -> Value {
    serde_json::to_value(v).unwrap_or_default()
}

impl ParamsFile {
    /// The file of a gyro model alone (no calibration record): `import`'s start.
    pub fn of_model(m: &ErrorModel) -> Self {
        let j = m.to_json();
        let zero = [[0.0; 3]; 3];
        ParamsFile {
            g_deg_s_per_g: j.g_deg_s_per_g,
            g_rad_s_per_g: j.g_rad_s_per_g,
            p: j.p.unwrap_or(zero),
            accel: None,
            bias_deg_h: j.bias_deg_h.unwrap_or_default(),
            bias_rad_s: j.bias_rad_s.unwrap_or_default(),
            biases_rad_s: None,
            bounds: None,
            elapsed_s: None,
            evaluations: None,
            format_version: FORMAT_VERSION,
            gyro_timing: None,
            held_out: None,
            history: None,
            identifiability: None,
            imported_from: None,
            initial_attitude_offset_deg: None,
            iterations: None,
            log: None,
            logs: None,
            method: None,
            model_family: None,
            objective: None,
            objective_deg: None,
            objective_initial_deg: None,
            objective_options: None,
            parameters: None,
            q: j.q.unwrap_or_default(),
            reference_offset_mg: None,
            seed: None,
            self_check: None,
            stages: None,
            warnings: Vec::new(),
        }
    }

    /// The file of a calibration (docs/design.md §7): its model, method, J, box,
    /// identifiability, parameters, history and LM's nuisance values.
    pub fn of_calibration(c: &Calibration) -> Self {
        let deg = |v: f64| v.to_degrees();
        let n = &c.nuisance;
        ParamsFile {
            bounds: Some(serde_json::json!({
                "p_half_width": c.bounds.p_half,
                "bias_half_width_rad_s": c.bounds.bias_half_rad_s,
                "bias_half_width_deg_s": c.bounds.bias_half_rad_s.to_degrees(),
                "coordinates": "x = (Q - Q_nominal) / half_width, box [-1, 1]^12",
            })),
            elapsed_s: Some(c.elapsed_s),
            evaluations: Some(c.evaluations),
            history: Some(Value::Array(
                c.history
                    .iter()
                    .map(|h| {
                        serde_json::json!({
                            "iter": h.iter, "evals": h.evals, "best_deg": deg(h.best_f)
                        })
                    })
                    .collect(),
            )),
            identifiability: Some(block(&c.identifiability)),
            initial_attitude_offset_deg: Some([deg(n[0]), deg(n[1])]),
            iterations: Some(c.iterations),
            method: Some(c.method),
            objective_deg: Some(deg(c.objective)),
            objective_initial_deg: Some(deg(c.objective_initial)),
            parameters: Some(Value::Array(c.parameters_json())),
            reference_offset_mg: Some([n[2] * 1e3, n[3] * 1e3, n[4] * 1e3]),
            seed: Some(c.seed),
            ..ParamsFile::of_model(&c.model)
        }
    }

    /// params.json of a calibration of real logs: the calibration's fields (method, P,
    /// bias, q, G, J, identifiability, history) and what the pipeline found (objective,
    /// accelerometer, logs, stages, self-check, held-out check, timing, warnings).
    pub fn of_real(r: &RealCalibration) -> ParamsFile {
        let poses = r.poses.as_ref();
        ParamsFile {
            objective: Some(ObjectiveBlock {
                kind: r.objective,
                reason: r.objective_reason.clone(),
            }),
            accel: r.accel.clone(),
            logs: Some(block(&r.logs)),
            model_family: poses.map(|p| {
                serde_json::json!({
                    "family": p.family,
                    "name": p.family.name(),
                    "reason": p.family_reason,
                })
            }),
            self_check: poses.map(|p| block(&p.check)),
            stages: poses.map(|p| {
                serde_json::json!({
                    "start_transition_chi": p.start_chi,
                    "lm_from_start_chi": p.from_start.chi,
                    "global": p.global.as_ref().map(|g| serde_json::json!({
                        "method": g.calibration.method.name(),
                        "objective_deg": g.calibration.objective.to_degrees(),
                        "evaluations": g.calibration.evaluations,
                        "kept": g.kept,
                        "p_half_width": g.bounds.p_half,
                        "bias_half_width_deg_s": g.bounds.bias_half_rad_s.to_degrees(),
                    })),
                    "final_chi": p.fit.chi,
                    "final_transition_chi": p.transition_chi,
                })
            }),
            biases_rad_s: poses.map(|p| p.fit.model.biases.clone()),
            held_out: r.gravity_check.as_ref().map(block),
            gyro_timing: r.timing.clone(),
            warnings: r.warnings.clone(),
            ..ParamsFile::of_calibration(&r.calibration)
        }
    }

    /// The file as JSON text, pretty-printed: what is written to disk.
    pub fn to_text(&self) -> Result<Vec<u8>> {
        serde_json::to_vec_pretty(self).map_err(|e| Error::Internal(format!("params.json: {e}")))
    }

    /// The file as a JSON value (Python's `to_json`, a report's embedded params).
    pub fn to_value(&self) -> Value {
        block(self)
    }

    /// Read a params document named `name` (a file's path, or `<params>`): strictly when
    /// it carries `format_version`, else leniently (see the module docs).
    pub fn parse(text: &str, name: &str) -> Result<Self> {
        // not JSON at all: the lenient reader says what it is (an imu_tk .calib, ...)
        let Ok(doc) = serde_json::from_str::<Value>(text) else {
            return Self::lenient(text, &Value::Null, name);
        };
        let Some(version) = doc.get("format_version") else {
            return Self::lenient(text, &doc, name);
        };
        match version.as_u64() {
            Some(v) if v == u64::from(FORMAT_VERSION) => {}
            Some(v) if v > u64::from(FORMAT_VERSION) => {
                return Err(Error::bad_input(format!(
                    "{name}: params.json format_version {v} was written by a newer gyrocomp \
                     (this one reads version {FORMAT_VERSION}): use that gyrocomp, or \
                     recalibrate with this one"
                )))
            }
            _ => {
                return Err(Error::bad_input(format!(
                    "{name}: format_version is {version}, not a version this gyrocomp \
                     writes ({FORMAT_VERSION})"
                )))
            }
        }
        let file: ParamsFile = serde_json::from_str(text).map_err(|e| {
            Error::bad_input(format!(
                "{name}: line {}, column {}: {} (params.json version {FORMAT_VERSION})",
                e.line(),
                e.column(),
                e.to_string().split(" at line ").next().unwrap_or_default()
            ))
        })?;
        file.model().map_err(|e| ModelError::InFile {
            path: name.to_string(),
            inner: Box::new(e),
        })?;
        Ok(file)
    }

    /// A document without `format_version`: its model by the lenient reader (which
    /// recognises imu_tk and imucal files and says how to import them), and the blocks
    /// gyrocomp reads back when they are there.
    fn lenient(text: &str, doc: &Value, name: &str) -> Result<Self> {
        let model = ErrorModel::from_json_str(text).map_err(|e| match e {
            e @ ModelError::Io { .. } => e,
            e => ModelError::InFile {
                path: name.to_string(),
                inner: Box::new(e),
            },
        })?;
        let offsets = |key: &str| -> Vec<f64> {
            doc[key]
                .as_array()
                .map(|a| a.iter().map(|v| v.as_f64().unwrap_or(f64::NAN)).collect())
                .unwrap_or_default()
        };
        let pair = offsets("initial_attitude_offset_deg");
        let triple = offsets("reference_offset_mg");
        let at = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
        Ok(ParamsFile {
            accel: accel_block(doc, name)?,
            gyro_timing: timing_block(doc.get("gyro_timing"), name)?,
            initial_attitude_offset_deg: (!pair.is_empty()).then(|| [at(&pair, 0), at(&pair, 1)]),
            reference_offset_mg: (!triple.is_empty())
                .then(|| [at(&triple, 0), at(&triple, 1), at(&triple, 2)]),
            objective: doc
                .get("objective")
                .and_then(|o| serde_json::from_value(o.clone()).ok()),
            ..ParamsFile::of_model(&model)
        })
    }

    /// The gyro timing it declares (gyrocomp's own when absent: a file written before the
    /// block existed, or by hand), its delay checked to be a gyro's.
    pub fn timing(&self, name: &str) -> Result<crate::imu::GyroLag> {
        let Some(t) = &self.gyro_timing else {
            return Ok(crate::imu::GyroLag::NONE);
        };
        let d = t.applied.delay_s;
        let (lo, hi) = super::limits::DELAY_MS;
        if !(d.is_finite() && (lo..=hi).contains(&(d.abs() * 1e3))) {
            return Err(Error::bad_input(format!(
                "{name}: gyro_timing.delay_s = {d} is no gyro's delay (at most {} s in \
                 magnitude)",
                hi * 1e-3
            )));
        }
        Ok(t.applied)
    }

    /// The gyro model it holds (checked: `P`/`bias_rad_s` and `q` agree).
    pub fn model(&self) -> std::result::Result<ErrorModel, ModelError> {
        ModelJson {
            p: Some(self.p),
            bias_rad_s: Some(self.bias_rad_s),
            q: Some(self.q.clone()),
            g_rad_s_per_g: self.g_rad_s_per_g,
            ..ModelJson::default()
        }
        .model()
    }
}

/// The `gyro_timing` block of a lenient document named `name` (absent or null: none).
fn timing_block(block: Option<&Value>, name: &str) -> Result<Option<super::timing::TimingReport>> {
    let Some(block) = block.filter(|b| !b.is_null()) else {
        return Ok(None);
    };
    serde_json::from_value(block.clone())
        .map(Some)
        .map_err(|e| {
            Error::bad_input(format!(
                "{name}: gyro_timing is not a timing (`convention`: leading, trailing or \
             centred; `delay_s`: a number): {e}"
            ))
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file() -> ParamsFile {
        let mut m = ErrorModel::nominal();
        m.bias.x = 1e-3;
        ParamsFile {
            warnings: vec!["w".into()],
            ..ParamsFile::of_model(&m)
        }
    }

    #[test]
    fn a_file_reads_back_as_itself() {
        let f = file();
        let text = f.to_text().unwrap();
        let back = ParamsFile::parse(std::str::from_utf8(&text).unwrap(), "p.json").unwrap();
        assert_eq!(back, f);
        assert_eq!(back.model().unwrap().bias.x, 1e-3);
    }

    #[test]
    fn an_unknown_field_is_refused_with_its_place() {
        let mut v = file().to_value();
        v["bias_radians"] = serde_json::json!([0, 0, 0]);
        let text = serde_json::to_string_pretty(&v).unwrap();
        let e = ParamsFile::parse(&text, "p.json").unwrap_err().to_string();
        assert!(
            e.contains("p.json") && e.contains("unknown field `bias_radians`"),
            "{e}"
        );
        assert!(e.contains("line ") && e.contains("column "), "{e}");
    }

    /// The timing block is typed both ways: what calibrate writes reads back as itself, a
    /// hand-written block of its two applied fields reads, and a bad one is refused with
    /// what a timing is (strict files: with its line and column).
    #[test]
    fn the_timing_block_is_read_by_the_type_that_writes_it() {
        use crate::imu::{GyroLag, GyroTiming};
        let lag = GyroLag {
            convention: GyroTiming::Trailing,
            delay_s: 2e-3,
        };
        let f = ParamsFile {
            gyro_timing: Some(super::super::timing::TimingReport {
                applied: lag,
                lag_s: 0.012,
                period_s: 0.01,
                fit: None,
                reason: "as declared".into(),
            }),
            ..file()
        };
        let text = String::from_utf8(f.to_text().unwrap()).unwrap();
        let back = ParamsFile::parse(&text, "p.json").unwrap();
        assert_eq!(back, f);
        assert_eq!(back.timing("p.json").unwrap(), lag);

        let hand = r#"{"q": [1,0,0,0,1,0,0,0,1,0,0,0],
            "gyro_timing": {"convention": "trailing", "delay_s": 0.002}}"#;
        assert_eq!(
            ParamsFile::parse(hand, "h.json")
                .unwrap()
                .timing("h.json")
                .unwrap(),
            lag
        );
        let bad = hand.replace("trailing", "late");
        let e = ParamsFile::parse(&bad, "h.json").unwrap_err().to_string();
        assert!(e.contains("h.json: gyro_timing is not a timing"), "{e}");
        let far = hand.replace("0.002", "5.0");
        let e = ParamsFile::parse(&far, "h.json")
            .unwrap()
            .timing("h.json")
            .unwrap_err();
        assert!(e.to_string().contains("no gyro's delay"), "{e}");
        let strict = text.replace("\"trailing\"", "\"late\"");
        let e = ParamsFile::parse(&strict, "p.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("p.json: line") && e.contains("column"), "{e}");
    }

    #[test]
    fn a_newer_version_is_refused_and_an_old_file_is_read() {
        let mut v = file().to_value();
        v["format_version"] = serde_json::json!(FORMAT_VERSION + 1);
        let e = ParamsFile::parse(&v.to_string(), "p.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("newer gyrocomp"), "{e}");
        // a document without the version (a truth.json, an older params.json) as before
        let old = r#"{"q": [1,0,0, 0,1,0, 0,0,1, 0.001,0,0], "anything": 1,
                      "reference_offset_mg": [1, 2, 3]}"#;
        let f = ParamsFile::parse(old, "old.json").unwrap();
        assert_eq!(f.model().unwrap().bias.x, 0.001);
        assert_eq!(f.reference_offset_mg, Some([1.0, 2.0, 3.0]));
    }

    #[test]
    fn disagreeing_p_and_q_are_refused() {
        let mut v = file().to_value();
        v["q"][0] = serde_json::json!(1.5);
        let e = ParamsFile::parse(&v.to_string(), "p.json")
            .unwrap_err()
            .to_string();
        assert!(e.contains("disagree"), "{e}");
    }
}
