//! The library's choices as command-line values (`--gyro-unit deg/s`, `--method
//! imoa+lm`, ...): one clap value parser for every [`gyrocomp::Choice`], whose names and
//! help lines are the library's own tables, so `--help` lists exactly what the library
//! and the Python package accept.

use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
use gyrocomp::Choice;

/// The value parser of a library enum: its names (with their help in `--help`), parsed
/// to the value; anything else is refused by clap with the list of names.
pub fn choice<T: Choice + Clone>() -> impl TypedValueParser<Value = T> {
    PossibleValuesParser::new(
        T::ALL
            .iter()
            .map(|v| PossibleValue::new(v.name()).help(v.help())),
    )
    .map(|name| {
        // the possible-values parser let through only names from T::ALL
        T::from_name(&name).unwrap_or(T::ALL[0])
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::{Arg, Command};
    use gyrocomp::calibrate::MethodKind;
    use gyrocomp::imu::GyroUnit;

    fn parse<T: Choice + Clone>(value: &str) -> Result<T, clap::Error> {
        let mut m = Command::new("t")
            .arg(Arg::new("v").long("v").value_parser(choice::<T>()))
            .try_get_matches_from(["t", "--v", value])?;
        Ok(m.remove_one::<T>("v").unwrap())
    }

    #[test]
    fn every_name_parses_and_others_are_refused() {
        for &m in MethodKind::ALL.iter() {
            assert_eq!(parse::<MethodKind>(m.name()).unwrap(), m);
        }
        assert_eq!(parse::<GyroUnit>("deg/s").unwrap(), GyroUnit::DegPerS);
        let e = parse::<GyroUnit>("degrees").unwrap_err().to_string();
        assert!(e.contains("rad/s") && e.contains("deg/s"), "{e}");
    }
}
