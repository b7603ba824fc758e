//! imucal's section files: named sample ranges `[start, end)` of a calibration session.
//!
//! Short form (imucal): `{"x_p": {"start": 540, "end": 1271}, ...}` with the known names
//! `x_p, x_a, y_p, y_a, z_p, z_a` (static, that axis pointing up (`_p`, reads +g on it)
//! or down (`_a`, reads -g)) and `x_rot, y_rot, z_rot` (one full 360 deg turn about that
//! axis). Extended form, for any name:
//! `{"start": .., "end": .., "kind": "static"|"rotation", "axis": "x"|"y"|"z",
//! "angle_deg": 360}` (`axis` required for a rotation; `angle_deg` optional). A known
//! name may carry these fields too, but they must agree with the name.
//!
//! Sections must be non-empty, inside the log and pairwise disjoint.

use super::error::SessionError;
use serde_json::{Map, Value};
use std::path::Path;

/// A body axis of the tool.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Axis {
    /// Body x.
    X,
    /// Body y.
    Y,
    /// Body z.
    Z,
}

impl Axis {
    /// Index 0, 1, 2 of the axis.
    pub fn index(self) -> usize {
        match self {
            Axis::X => 0,
            Axis::Y => 1,
            Axis::Z => 2,
        }
    }

    /// Parse `x`, `y` or `z` (case-insensitive).
    pub fn parse(s: &str) -> Option<Axis> {
        match s.to_ascii_lowercase().as_str() {
            "x" => Some(Axis::X),
            "y" => Some(Axis::Y),
            "z" => Some(Axis::Z),
            _ => None,
        }
    }
}

/// What happens in a section.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SectionKind {
    /// The tool is at rest (one pose).
    Static,
    /// The tool turns about one body axis.
    Rotation,
}

/// A named sample range `[start, end)` of a log (`start < end <= log length` when parsed;
/// the constructors do not check the range, [`crate::session::prepare`] does).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Section {
    /// The section's name from the file.
    pub name: String,
    /// First sample index.
    pub start: usize,
    /// One past the last sample index.
    pub end: usize,
    kind: SectionKind,
    axis: Option<Axis>,
    angle_deg: Option<f64>,
    up: Option<[f64; 3]>,
}

/// The meaning of a known name: kind, axis, up direction (statics), angle (turns).
type Meaning = (SectionKind, Axis, Option<[f64; 3]>, Option<f64>);

/// What a known imucal name means.
fn known(name: &str) -> Option<Meaning> {
    let (a, rest) = name.split_at_checked(1)?;
    let axis = Axis::parse(a)?;
    let mut e = [0.0; 3];
    match rest {
        "_p" | "_a" => {
            e[axis.index()] = if rest == "_p" { 1.0 } else { -1.0 };
            Some((SectionKind::Static, axis, Some(e), None))
        }
        "_rot" => Some((SectionKind::Rotation, axis, None, Some(360.0))),
        _ => None,
    }
}

impl Section {
    /// A section of one of the known names (`x_p` ... `z_rot`); `None` for other names.
    pub fn known(name: &str, start: usize, end: usize) -> Option<Section> {
        let (kind, axis, up, angle) = known(name)?;
        Some(Section {
            name: name.into(),
            start,
            end,
            kind,
            axis: if kind == SectionKind::Rotation {
                Some(axis)
            } else {
                None
            },
            angle_deg: angle,
            up,
        })
    }

    /// A custom static section (no known up direction).
    pub fn custom_static(name: &str, start: usize, end: usize) -> Section {
        Section {
            name: name.into(),
            start,
            end,
            kind: SectionKind::Static,
            axis: None,
            angle_deg: None,
            up: None,
        }
    }

    /// A custom rotation about `axis` by `angle_deg` (if known).
    pub fn custom_rotation(
        name: &str,
        start: usize,
        end: usize,
        axis: Axis,
        angle_deg: Option<f64>,
    ) -> Section {
        Section {
            name: name.into(),
            start,
            end,
            kind: SectionKind::Rotation,
            axis: Some(axis),
            angle_deg,
            up: None,
        }
    }

    /// Static pose or rotation.
    pub fn kind(&self) -> SectionKind {
        self.kind
    }

    /// The rotation axis of a rotation section; `None` for statics.
    pub fn axis(&self) -> Option<Axis> {
        self.axis
    }

    /// The turn's known total angle, deg (360 for `*_rot`); `None` if not known or static.
    pub fn known_angle_deg(&self) -> Option<f64> {
        self.angle_deg
    }

    /// For a known pose (`x_p` ... `z_a`), the body-frame unit vector pointing up, i.e. the
    /// direction in which the accelerometer reads +g (`x_p` -> (1,0,0), `x_a` -> (-1,0,0)).
    pub fn up_direction(&self) -> Option<[f64; 3]> {
        self.up
    }

    /// Number of samples, `end - start` (0 if `end <= start`).
    pub fn len(&self) -> usize {
        self.end.saturating_sub(self.start)
    }

    /// True if the range is empty (never for a parsed section).
    pub fn is_empty(&self) -> bool {
        self.end <= self.start
    }
}

/// Read and parse a section file against a log of `log_len` samples (see
/// [`parse_sections`]).
pub fn read_sections(path: &Path, log_len: usize) -> Result<Vec<Section>, SessionError> {
    let text = std::fs::read_to_string(path).map_err(|e| SessionError::Io {
        path: path.to_path_buf(),
        msg: e.to_string(),
    })?;
    parse_sections(&text, &path.display().to_string(), log_len)
}

/// Shorten a JSON value's text for a message.
fn shown(v: &Value) -> String {
    let s = v.to_string();
    if s.chars().count() > 60 {
        format!("{}...", s.chars().take(57).collect::<String>())
    } else {
        s
    }
}

/// Parse a section file's text (`file` names it in messages) against a log of `log_len`
/// samples; the sections come back sorted by start, disjoint and inside the log.
pub fn parse_sections(
    text: &str,
    file: &str,
    log_len: usize,
) -> Result<Vec<Section>, SessionError> {
    let v: Value = serde_json::from_str(text).map_err(|e| SessionError::SectionsJson {
        file: file.into(),
        line: e.line(),
        column: e.column(),
        // serde_json appends " at line L column C", which the message already gives
        msg: {
            let m = e.to_string();
            m.rsplit_once(" at line ")
                .map_or(m.clone(), |(head, _)| head.to_string())
        },
    })?;
    let obj = v.as_object().ok_or_else(|| SessionError::SectionField {
        file: file.into(),
        section: "<top level>".into(),
        field: "<file>".into(),
        expected: "an object of sections {\"name\": {\"start\": i, \"end\": j}, ...}".into(),
        found: shown(&v),
    })?;
    let mut out = Vec::with_capacity(obj.len());
    for (name, body) in obj {
        out.push(parse_one(file, name, body, log_len)?);
    }
    out.sort_by_key(|s| (s.start, s.end));
    for w in out.windows(2) {
        if w[1].start < w[0].end {
            return Err(SessionError::SectionsOverlap {
                file: file.into(),
                first: w[0].name.clone(),
                first_start: w[0].start,
                first_end: w[0].end,
                second: w[1].name.clone(),
                second_start: w[1].start,
                second_end: w[1].end,
            });
        }
    }
    Ok(out)
}

/// A section's file and name, for messages.
#[derive(Clone, Copy)]
struct Place<'a> {
    file: &'a str,
    name: &'a str,
}

impl Place<'_> {
    /// The error for a field of this section that is not what was expected.
    fn field_err(&self, field: &str, expected: &str, found: String) -> SessionError {
        SessionError::SectionField {
            file: self.file.into(),
            section: self.name.into(),
            field: field.into(),
            expected: expected.into(),
            found,
        }
    }
}

/// The optional fields of the extended form, each checked on its own.
struct Extended {
    kind: Option<SectionKind>,
    axis: Option<Axis>,
    angle: Option<f64>,
}

/// One section's fields.
fn parse_one(file: &str, name: &str, body: &Value, len: usize) -> Result<Section, SessionError> {
    let at = Place { file, name };
    let obj = section_object(at, body)?;
    let (start, end) = section_range(at, obj, len)?;
    let ext = extended_fields(at, obj)?;
    if let Some(s) = Section::known(name, start, end) {
        return known_section(at, obj, s, ext);
    }
    custom_section(at, obj, (start, end), ext)
}

/// The section's body as an object of known fields only.
fn section_object<'v>(
    at: Place<'_>,
    body: &'v Value,
) -> Result<&'v Map<String, Value>, SessionError> {
    let obj: &Map<String, Value> = body.as_object().ok_or_else(|| {
        at.field_err(
            "<section>",
            "an object {\"start\": i, \"end\": j, ...}",
            shown(body),
        )
    })?;
    const FIELDS: [&str; 5] = ["start", "end", "kind", "axis", "angle_deg"];
    if let Some(k) = obj.keys().find(|k| !FIELDS.contains(&k.as_str())) {
        return Err(at.field_err(
            k,
            "one of start, end, kind, axis, angle_deg",
            shown(&obj[k]),
        ));
    }
    Ok(obj)
}

/// The section's `start` and `end`, non-empty and inside a log of `len` samples.
fn section_range(
    at: Place<'_>,
    obj: &Map<String, Value>,
    len: usize,
) -> Result<(usize, usize), SessionError> {
    let index = |k: &str| -> Result<usize, SessionError> {
        let v = obj
            .get(k)
            .ok_or_else(|| at.field_err(k, "a sample index (integer >= 0)", "nothing".into()))?;
        v.as_u64()
            .and_then(|u| usize::try_from(u).ok())
            .ok_or_else(|| at.field_err(k, "a sample index (integer >= 0)", shown(v)))
    };
    let (start, end) = (index("start")?, index("end")?);
    if start >= end {
        return Err(SessionError::SectionEmpty {
            file: at.file.into(),
            section: at.name.into(),
            start,
            end,
        });
    }
    if end > len {
        return Err(SessionError::SectionOutOfRange {
            file: at.file.into(),
            section: at.name.into(),
            end,
            len,
        });
    }
    Ok((start, end))
}

/// The section's `kind`, `axis` and `angle_deg`, if given.
fn extended_fields(at: Place<'_>, obj: &Map<String, Value>) -> Result<Extended, SessionError> {
    let kind = match obj.get("kind") {
        None => None,
        Some(Value::String(s)) if s == "static" => Some(SectionKind::Static),
        Some(Value::String(s)) if s == "rotation" => Some(SectionKind::Rotation),
        Some(v) => return Err(at.field_err("kind", "\"static\" or \"rotation\"", shown(v))),
    };
    let axis = match obj.get("axis") {
        None => None,
        Some(v) => Some(
            v.as_str()
                .and_then(Axis::parse)
                .ok_or_else(|| at.field_err("axis", "\"x\", \"y\" or \"z\"", shown(v)))?,
        ),
    };
    let angle = match obj.get("angle_deg") {
        None => None,
        Some(v) => Some(
            v.as_f64()
                .filter(|a| a.is_finite() && *a != 0.0)
                .ok_or_else(|| {
                    at.field_err("angle_deg", "a finite non-zero angle in deg", shown(v))
                })?,
        ),
    };
    Ok(Extended { kind, axis, angle })
}

/// A known name's section, its extended fields checked against the name.
fn known_section(
    at: Place<'_>,
    obj: &Map<String, Value>,
    mut s: Section,
    ext: Extended,
) -> Result<Section, SessionError> {
    let Extended { kind, axis, angle } = ext;
    if kind.is_some_and(|k| k != s.kind) {
        let exp = format!("{:?} (as the name says)", s.kind).to_lowercase();
        return Err(at.field_err("kind", &exp, shown(&obj["kind"])));
    }
    if s.kind == SectionKind::Rotation {
        if axis.is_some_and(|a| Some(a) != s.axis) {
            return Err(at.field_err("axis", "the axis the name says", shown(&obj["axis"])));
        }
        s.angle_deg = angle.or(s.angle_deg);
    } else if axis.is_some() || angle.is_some() {
        let f = if axis.is_some() { "axis" } else { "angle_deg" };
        return Err(at.field_err(f, "nothing for a static pose", shown(&obj[f])));
    }
    Ok(s)
}

/// A custom name's section `[start, end)`, from its extended fields.
fn custom_section(
    at: Place<'_>,
    obj: &Map<String, Value>,
    (start, end): (usize, usize),
    ext: Extended,
) -> Result<Section, SessionError> {
    let Extended { kind, axis, angle } = ext;
    let name = at.name;
    match kind {
        None => Err(SessionError::SectionUnknown {
            file: at.file.into(),
            section: name.into(),
        }),
        Some(SectionKind::Static) => {
            if axis.is_some() || angle.is_some() {
                let f = if axis.is_some() { "axis" } else { "angle_deg" };
                return Err(at.field_err(f, "nothing for a static section", shown(&obj[f])));
            }
            Ok(Section::custom_static(name, start, end))
        }
        Some(SectionKind::Rotation) => {
            let axis = axis.ok_or_else(|| SessionError::SectionNoAxis {
                file: at.file.into(),
                section: name.into(),
            })?;
            Ok(Section::custom_rotation(name, start, end, axis, angle))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FERRARIS: &str = r#"{"x_p":{"start":540,"end":1271},"x_a":{"start":1620,"end":2361},"y_p":{"start":2814,"end":3298},"y_a":{"start":3740,"end":4152},"z_p":{"start":4522,"end":4975},"z_a":{"start":5376,"end":5983},"x_rot":{"start":6770,"end":7093},"y_rot":{"start":8081,"end":8405},"z_rot":{"start":9205,"end":9512}}"#;

    #[test]
    fn parses_the_ferraris_file_with_meanings() {
        let s = parse_sections(FERRARIS, "sections.json", 10_376).unwrap();
        assert_eq!(s.len(), 9);
        assert!(
            s.windows(2).all(|w| w[0].end <= w[1].start),
            "sorted, disjoint"
        );
        let by = |n: &str| s.iter().find(|x| x.name == n).unwrap();
        assert_eq!((by("x_p").start, by("x_p").end), (540, 1271));
        assert_eq!(by("x_p").kind(), SectionKind::Static);
        assert_eq!(by("x_p").up_direction(), Some([1.0, 0.0, 0.0]));
        assert_eq!(by("y_a").up_direction(), Some([0.0, -1.0, 0.0]));
        assert_eq!(by("z_a").up_direction(), Some([0.0, 0.0, -1.0]));
        assert_eq!(by("y_a").axis(), None);
        assert_eq!(by("y_rot").kind(), SectionKind::Rotation);
        assert_eq!(by("y_rot").axis(), Some(Axis::Y));
        assert_eq!(by("y_rot").known_angle_deg(), Some(360.0));
        assert_eq!(by("y_rot").up_direction(), None);
        assert_eq!(by("z_rot").len(), 307);
    }

    #[test]
    fn extended_form_for_custom_names() {
        let t = r#"{"rest": {"start": 0, "end": 100, "kind": "static"},
                    "spin": {"start": 100, "end": 200, "kind": "rotation", "axis": "z", "angle_deg": -720},
                    "x_rot": {"start": 300, "end": 400, "angle_deg": 180}}"#;
        let s = parse_sections(t, "f.json", 400).unwrap();
        assert_eq!(s[0].kind(), SectionKind::Static);
        assert_eq!(s[0].up_direction(), None);
        assert_eq!(s[1].axis(), Some(Axis::Z));
        assert_eq!(s[1].known_angle_deg(), Some(-720.0));
        assert_eq!(s[2].known_angle_deg(), Some(180.0), "explicit angle wins");
    }

    /// Every error names the file and the section, and says what was expected.
    #[test]
    fn errors_name_file_section_and_expectation() {
        let cases: &[(&str, &str)] = &[
            (
                "{\"x_p\": {\"start\": 1,\n \"end\": }}",
                "f.json: line 2, column 9: invalid JSON: expected value",
            ),
            ("[1, 2]", "f.json: section `<top level>`"),
            (
                r#"{"x_p": 3}"#,
                "section `x_p`: field `<section>`: expected an object",
            ),
            (
                r#"{"x_p": {"start": -1, "end": 5}}"#,
                "field `start`: expected a sample index",
            ),
            (
                r#"{"x_p": {"end": 5}}"#,
                "field `start`: expected a sample index (integer >= 0), found nothing",
            ),
            (r#"{"x_p": {"start": 1.5, "end": 5}}"#, "found 1.5"),
            (
                r#"{"x_p": {"start": 5, "end": 5}}"#,
                "section `x_p`: empty range: start 5 >= end 5",
            ),
            (
                r#"{"x_p": {"start": 5, "end": 101}}"#,
                "section `x_p`: end 101 is beyond the log's 100 samples",
            ),
            (
                r#"{"x_p": {"start": 0, "end": 50}, "x_a": {"start": 40, "end": 60}}"#,
                "sections `x_p` [0, 50) and `x_a` [40, 60) overlap",
            ),
            (
                r#"{"pose1": {"start": 0, "end": 50}}"#,
                "section `pose1`: unknown name and no `kind`",
            ),
            (
                r#"{"spin": {"start": 0, "end": 50, "kind": "rotation"}}"#,
                "section `spin`: a rotation needs \"axis\"",
            ),
            (
                r#"{"spin": {"start": 0, "end": 50, "kind": "turn"}}"#,
                "field `kind`: expected \"static\" or \"rotation\", found \"turn\"",
            ),
            (
                r#"{"s": {"start": 0, "end": 50, "kind": "rotation", "axis": "w"}}"#,
                "field `axis`: expected \"x\", \"y\" or \"z\"",
            ),
            (
                r#"{"x_p": {"start": 0, "end": 50, "kind": "rotation"}}"#,
                "section `x_p`: field `kind`: expected static",
            ),
            (
                r#"{"x_rot": {"start": 0, "end": 50, "axis": "y"}}"#,
                "section `x_rot`: field `axis`",
            ),
            (
                r#"{"x_p": {"start": 0, "end": 50, "stop": 3}}"#,
                "field `stop`: expected one of start, end",
            ),
        ];
        for (text, want) in cases {
            let e = parse_sections(text, "f.json", 100).unwrap_err();
            let msg = e.to_string();
            assert!(msg.starts_with("f.json"), "{msg}");
            assert!(msg.contains(want), "`{msg}` lacks `{want}`");
            assert!(e.is_bad_input());
        }
    }

    #[test]
    fn missing_file_is_io_error_naming_it() {
        let e = read_sections(Path::new("/nonexistent/s.json"), 10).unwrap_err();
        assert!(matches!(e, SessionError::Io { .. }));
        assert!(e
            .to_string()
            .starts_with("/nonexistent/s.json: cannot read"));
    }
}
