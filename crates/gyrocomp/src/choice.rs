//! The names a user types for the library's enums (`"deg/s"`, `"imoa+lm"`,
//! `"trailing"`): one table beside each enum, read by every front end (the command
//! line's value parser, the Python package's keywords, the names in error messages).
//! No front end keeps its own copy.

/// An enum whose every value has one name a user types and one line of help.
///
/// Invariant: `ALL` lists every value once, and [`Choice::name`] is distinct for each, so
/// `from_name(v.name()) == Some(v)` for every `v` in `ALL` (tested for every implementor).
pub trait Choice: Copy + PartialEq + std::fmt::Debug + Send + Sync + 'static {
    /// Every value, in the order a user is shown them.
    const ALL: &'static [Self];
    /// The name a user types (`"rad/s"`).
    fn name(self) -> &'static str;
    /// One line on what the value means.
    fn help(self) -> &'static str;
    /// The value of a name (exact match), or `None`.
    fn from_name(name: &str) -> Option<Self> {
        Self::ALL.iter().copied().find(|v| v.name() == name)
    }
    /// Every name, quoted and comma-separated, for a message: `'rad/s', 'deg/s'`.
    fn names() -> String {
        Self::ALL
            .iter()
            .map(|v| format!("'{}'", v.name()))
            .collect::<Vec<_>>()
            .join(", ")
    }
}

/// `impl Choice for $t` (and `Display` as the name) from its variants, each with its name
/// and help line.
macro_rules! choices {
    ($t:ty { $($v:ident => $name:literal, $help:literal;)+ }) => {
        impl $crate::choice::Choice for $t {
            const ALL: &'static [Self] = &[$(<$t>::$v),+];
            fn name(self) -> &'static str {
                match self {
                    $(<$t>::$v => $name,)+
                }
            }
            fn help(self) -> &'static str {
                match self {
                    $(<$t>::$v => $help,)+
                }
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                f.write_str($crate::choice::Choice::name(*self))
            }
        }
    };
}
pub(crate) use choices;

#[cfg(test)]
mod tests {
    use super::Choice;

    fn round<T: Choice + std::fmt::Display>() {
        assert!(!T::ALL.is_empty());
        for &v in T::ALL {
            assert_eq!(T::from_name(v.name()), Some(v), "{}", v.name());
            assert_eq!(v.to_string(), v.name());
            assert!(!v.help().is_empty());
        }
        let mut names: Vec<_> = T::ALL.iter().map(|v| v.name()).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), T::ALL.len(), "names are distinct");
        assert_eq!(T::from_name("no such value"), None);
    }

    #[test]
    fn every_value_parses_back_from_its_name() {
        use crate::calibrate::{ImoaReference, LmMode, MethodKind};
        use crate::imu::{AccelUnit, GyroTiming, GyroUnit};
        use crate::objective::Aggregate;
        use crate::optim::Eq6Form;
        use crate::session::ClockMode;
        use crate::sim::Grade;
        use crate::workflow::{GlobalSearch, ObjectiveChoice};
        round::<GyroUnit>();
        round::<AccelUnit>();
        round::<GyroTiming>();
        round::<Aggregate>();
        round::<LmMode>();
        round::<ImoaReference>();
        round::<Eq6Form>();
        round::<MethodKind>();
        round::<Grade>();
        round::<ClockMode>();
        round::<GlobalSearch>();
        round::<ObjectiveChoice>();
        assert_eq!(MethodKind::from_name("imoa+lm"), Some(MethodKind::ImoaLm));
        assert_eq!(GyroUnit::DegPerS.to_string(), "deg/s");
        assert_eq!(GyroUnit::names(), "'rad/s', 'deg/s'");
    }
}
