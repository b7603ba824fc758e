//! The library's choices as command-line values (`--gyro-unit deg/s`, `--method
//! imoa+lm`, ...): `clap::ValueEnum` for the library's plain enums, so that the library
//! itself never names clap.

use crate::calibrate::{ImoaReference, LmMode, MethodKind};
use crate::imu::{AccelUnit, GyroTiming, GyroUnit};
use crate::objective::Aggregate;
use crate::optim::Eq6Form;
use crate::pipeline::{GlobalSearch, ObjectiveChoice};
use crate::session::ClockMode;
use crate::sim::Grade;
use clap::builder::PossibleValue;
use clap::ValueEnum;

/// `impl ValueEnum for $t` from its variants, each with its name and help line.
macro_rules! value_enum {
    ($t:ty { $($v:ident => $name:literal, $help:literal;)+ }) => {
        impl ValueEnum for $t {
            fn value_variants<'a>() -> &'a [Self] {
                &[$(<$t>::$v),+]
            }
            fn to_possible_value(&self) -> Option<PossibleValue> {
                Some(match self {
                    $(<$t>::$v => PossibleValue::new($name).help($help),)+
                })
            }
        }
    };
}

value_enum!(GyroUnit {
    RadPerS => "rad/s", "radians per second (canonical)";
    DegPerS => "deg/s", "degrees per second";
});

value_enum!(AccelUnit {
    MPerS2 => "m/s2", "m/s^2 (canonical)";
    G => "g", "multiples of standard gravity";
});

value_enum!(Aggregate {
    Mean => "mean", "mean of the epoch angles (docs/design.md §5 default)";
    Rms => "rms", "root mean square of the epoch angles";
});

value_enum!(LmMode {
    Subspace => "subspace", "step only in the identifiable subspace (default)";
    Prior => "prior", "damp toward the nominal model with a small prior";
});

value_enum!(ImoaReference {
    Lm => "lm", "the least-squares (LM) estimate (paper eq. 8)";
    Best => "best", "the current global best";
});

value_enum!(Eq6Form {
    Working => "working", "(1-β)² e^β cos(2π a) + β X_gb with β = mean cos θ (the stated intent)";
    Printed => "printed", "as printed: β = |g_b| / |ĝ_b|, which is 1 for every candidate";
});

value_enum!(ClockMode {
    Auto => "auto", "fit t = a + T i when the steps jitter around an evident uniform rate, else keep";
    AsIs => "as-is", "keep the times as they are";
    Fit => "fit", "always fit the uniform clock (an error if the times are not uniform)";
});

value_enum!(GlobalSearch {
    Auto => "auto", "only when LM from the start leaves the log far above its noise floor";
    Always => "always", "the method as asked, without LM from the start first";
});

value_enum!(ObjectiveChoice {
    Auto => "auto", "pose to pose when every log rests in enough static poses, else eq. 5";
    Gravity => "eq5", "the paper's eq. 5: gravity carried from the start of the log";
    Poses => "poses", "pose to pose: gravity carried from each static pose to the next";
});

value_enum!(Grade {
    Mwd => "mwd", "an MWD tool's MEMS IMU, calibrated accelerometer";
    Consumer => "consumer", "a consumer IMU: uncalibrated accelerometer, g-sensitive gyro";
    Hobby => "hobby", "a hobby board: biases of deg/s, scale errors of %, ±250 deg/s, accelerometer off by up to 0.15 g";
    Factory => "factory", "a factory-calibrated IMU: only the bias is left";
});

value_enum!(GyroTiming {
    Leading => "leading", "sample k is the mean rate over [t_k, t_k+1]";
    Trailing => "trailing", "sample k is the mean rate over (t_k-1, t_k]: an integrating gyro";
    Centred => "centred", "sample k is the rate at t_k";
});

impl ValueEnum for MethodKind {
    fn value_variants<'a>() -> &'a [Self] {
        &MethodKind::ALL
    }
    fn to_possible_value(&self) -> Option<PossibleValue> {
        Some(PossibleValue::new(self.name()).help(self.help()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_value_parses_back() {
        fn round<T: ValueEnum + PartialEq + std::fmt::Debug>() {
            for v in T::value_variants() {
                let name = v.to_possible_value().unwrap().get_name().to_string();
                assert_eq!(&T::from_str(&name, false).unwrap(), v, "{name}");
            }
        }
        round::<GyroUnit>();
        round::<AccelUnit>();
        round::<Aggregate>();
        round::<LmMode>();
        round::<ImoaReference>();
        round::<Eq6Form>();
        round::<MethodKind>();
        round::<Grade>();
        round::<ClockMode>();
        round::<ObjectiveChoice>();
        assert_eq!(
            MethodKind::from_str("imoa+lm", false).unwrap(),
            MethodKind::ImoaLm
        );
    }
}
