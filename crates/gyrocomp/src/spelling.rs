//! How a message names an option a user sets.
//!
//! The library has one vocabulary for its options: their snake_case names (`ident_se`,
//! `rate_hz`, `gyro_unit`), which are also the Python package's keywords. A message
//! writes one as ``option `ident_se` ``, with a value as ``option `gyro_unit=deg/s` ``,
//! through [`opt`]; no library message spells an option in a front end's syntax. A front
//! end with another syntax respells every such phrase with [`respell`]: the command line
//! prints `--ident-se` and `--gyro-unit deg/s`, Python quotes a value that is not a
//! number (`gyro_unit="deg/s"`).

use std::fmt;

/// An option named in a message: its snake_case name and, in a suggestion, a value.
///
/// Invariant: `name` is `[a-z][a-z0-9_]*` (what [`respell`] recognises).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Opt<'a> {
    /// The option's name (`"ident_se"`).
    pub name: &'a str,
    /// The value suggested for it (`"deg/s"`), if any.
    pub value: Option<&'a str>,
}

/// The option `name`, for a message.
pub const fn opt(name: &str) -> Opt<'_> {
    Opt { name, value: None }
}

impl<'a> Opt<'a> {
    /// The same option with `value` (a suggestion: ``option `gyro_unit=deg/s` ``).
    pub const fn is(self, value: &'a str) -> Opt<'a> {
        Opt {
            name: self.name,
            value: Some(value),
        }
    }
}

impl fmt::Display for Opt<'_> {
    /// ``option `name` `` or ``option `name=value` ``.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.value {
            None => write!(f, "{PREFIX}{}`", self.name),
            Some(v) => write!(f, "{PREFIX}{}={v}`", self.name),
        }
    }
}

const PREFIX: &str = "option `";

fn is_name(s: &str) -> bool {
    let mut c = s.chars();
    c.next().is_some_and(|a| a.is_ascii_lowercase())
        && c.all(|a| a.is_ascii_lowercase() || a.is_ascii_digit() || a == '_')
}

/// `msg` with every ``option `name` `` and ``option `name=value` `` phrase (as [`Opt`]
/// writes them) replaced by `spell` of the option; any other text is kept as it is.
pub fn respell(msg: &str, spell: impl Fn(Opt<'_>) -> String) -> String {
    let mut out = String::with_capacity(msg.len());
    let mut rest = msg;
    while let Some(i) = rest.find(PREFIX) {
        let after = &rest[i + PREFIX.len()..];
        let Some(end) = after.find('`') else { break };
        let inner = &after[..end];
        let (name, value) = match inner.split_once('=') {
            Some((n, v)) => (n, Some(v)),
            None => (inner, None),
        };
        out.push_str(&rest[..i]);
        if is_name(name) {
            out.push_str(&spell(Opt { name, value }));
        } else {
            out.push_str(&rest[i..i + PREFIX.len() + end + 1]);
        }
        rest = &after[end + 1..];
    }
    out.push_str(rest);
    out
}

/// The command line's spelling of an option: `--ident-se`, `--gyro-unit deg/s`.
pub fn flag(o: Opt<'_>) -> String {
    let name = o.name.replace('_', "-");
    match o.value {
        None => format!("--{name}"),
        Some(v) => format!("--{name} {v}"),
    }
}

/// Python's spelling of an option: ``option `ident_se` ``, a value as a literal
/// (``option `gyro_unit="deg/s"` ``, ``option `rate_hz=100` ``).
pub fn keyword(o: Opt<'_>) -> String {
    match o.value {
        None => o.to_string(),
        Some(v) if v.parse::<f64>().is_ok() => o.to_string(),
        Some(v) => format!("{PREFIX}{}=\"{v}\"`", o.name),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn options_are_written_and_respelled() {
        let m = format!(
            "{} must be > 0; try {} or {}",
            opt("ident_se"),
            opt("gyro_unit").is("deg/s"),
            opt("rate_hz").is("100")
        );
        assert_eq!(
            m,
            "option `ident_se` must be > 0; try option `gyro_unit=deg/s` or option `rate_hz=100`"
        );
        assert_eq!(
            respell(&m, flag),
            "--ident-se must be > 0; try --gyro-unit deg/s or --rate-hz 100"
        );
        assert_eq!(
            respell(&m, keyword),
            "option `ident_se` must be > 0; try option `gyro_unit=\"deg/s\"` or option `rate_hz=100`"
        );
        // other backticks, an unclosed phrase and a phrase that is no name are kept
        for kept in [
            "unknown field `bias_deg_hr`, expected `b`",
            "option `Bad Name` here",
            "tail option `open",
            "",
        ] {
            assert_eq!(respell(kept, flag), kept);
        }
        assert_eq!(respell("x option `a` y", |_| "Z".into()), "x Z y");
    }
}
