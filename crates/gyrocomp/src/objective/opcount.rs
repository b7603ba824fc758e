//! The kernel's arithmetic, counted: a one-lane [`Lanes`] type that tallies every
//! operation it performs, run through the same generic kernel as the registers. What
//! `gyrocomp bench` divides by a machine's floating-point throughput to state the
//! kernel's limit there (`gyrocomp_report::experiment::machine`).

use super::epochs::Track;
use super::simd::Lanes;
use crate::model::NQ;
use serde::Serialize;
use std::cell::Cell;

/// Operations per sample per candidate, by the pipe that executes them.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct OpCounts {
    /// Fused multiply-adds (and multiply-subtracts).
    pub fma: f64,
    /// Multiplies.
    pub mul: f64,
    /// Adds and subtracts.
    pub add: f64,
    /// Divisions and square roots.
    pub div_sqrt: f64,
    /// Exact operations: abs, compares, selects, mask logic.
    pub other: f64,
}

impl OpCounts {
    /// Floating-point operations that occupy an arithmetic pipe (all but `other`).
    pub fn arithmetic(&self) -> f64 {
        self.fma + self.mul + self.add + self.div_sqrt
    }
}

thread_local! {
    static TALLY: Cell<[u64; 5]> = const { Cell::new([0; 5]) };
}

fn tally(k: usize) {
    TALLY.with(|t| {
        let mut v = t.get();
        v[k] += 1;
        t.set(v);
    });
}

/// One `f64` lane that counts its operations (FMA 0, MUL 1, ADD 2, DIV/SQRT 3, other 4).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Counted(f64);

impl Lanes for Counted {
    const N: usize = 1;
    type Mask = bool;
    fn splat(x: f64) -> Self {
        Counted(x)
    }
    fn load(a: &[f64]) -> Self {
        Counted(a[0])
    }
    fn store(self, a: &mut [f64]) {
        a[0] = self.0;
    }
    fn add(self, o: Self) -> Self {
        tally(2);
        Counted(self.0 + o.0)
    }
    fn sub(self, o: Self) -> Self {
        tally(2);
        Counted(self.0 - o.0)
    }
    fn mul(self, o: Self) -> Self {
        tally(1);
        Counted(self.0 * o.0)
    }
    fn div(self, o: Self) -> Self {
        tally(3);
        Counted(self.0 / o.0)
    }
    fn sqrt(self) -> Self {
        tally(3);
        Counted(self.0.sqrt())
    }
    fn fma(self, b: Self, c: Self) -> Self {
        tally(0);
        Counted(self.0.mul_add(b.0, c.0))
    }
    fn fms(self, b: Self, c: Self) -> Self {
        tally(0);
        Counted(self.0.mul_add(b.0, -c.0))
    }
    fn abs(self) -> Self {
        tally(4);
        Counted(self.0.abs())
    }
    fn gt(self, o: Self) -> bool {
        tally(4);
        self.0 > o.0
    }
    fn le(self, o: Self) -> bool {
        tally(4);
        self.0 <= o.0
    }
    fn eq(self, o: Self) -> bool {
        tally(4);
        self.0 == o.0
    }
    fn select(m: bool, a: Self, b: Self) -> Self {
        tally(4);
        if m {
            a
        } else {
            b
        }
    }
    fn and_not(a: bool, b: bool) -> bool {
        tally(4);
        a && !b
    }
    fn any(m: bool) -> bool {
        m
    }
    fn all(m: bool) -> bool {
        m
    }
}

/// The kernel's operations per sample for one candidate `q` on `track` (the same
/// generic code the registers run; per-epoch work is included, spread over the samples).
pub fn count(track: &Track, q: &[f64; NQ]) -> OpCounts {
    TALLY.with(|t| t.set([0; 5]));
    let _ = super::kernel::eval_chunk_with::<Counted>(track, &[*q]);
    let v = TALLY.with(|t| t.get());
    let n = track.rot.len().max(1) as f64;
    OpCounts {
        fma: v[0] as f64 / n,
        mul: v[1] as f64 / n,
        add: v[2] as f64 / n,
        div_sqrt: v[3] as f64 / n,
        other: v[4] as f64 / n,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::objective::{Objective, ObjectiveOptions};
    use crate::sim::{turntable, TurntableParams};

    /// The counting lane computes what the registers do (the same J), and counts what the
    /// module docs of the kernel say a sample costs: Rodrigues' 18 fused operations are
    /// within the arithmetic, and the count does not depend on the candidate (no lane
    /// leaves the polynomial path on a turntable at 180 deg/s, 30 Hz).
    #[test]
    fn counts_are_the_kernels_and_per_sample() {
        let p = TurntableParams {
            samples: 600,
            ..Default::default()
        };
        let log = turntable::simulate(&p, 1).unwrap().log;
        let opts = ObjectiveOptions {
            epoch_every: Some(1),
            accel_window_s: 0.0,
            ..Default::default()
        };
        let obj = Objective::new(&log, &opts).unwrap();
        let q = crate::model::ErrorModel::nominal().to_q();
        let (sums, _) = super::super::kernel::eval_chunk_with::<Counted>(obj.track(), &[q]);
        let j = sums[0] / obj.epochs().len() as f64;
        assert!(
            (j - obj.eval(&q)).abs() <= 1e-15 * j.abs().max(1e-300),
            "{j}"
        );
        let c = count(obj.track(), &q);
        assert!(c.arithmetic() >= 18.0 && c.arithmetic() < 200.0, "{c:?}");
        let mut q2 = q;
        q2[9] += 1e-3;
        assert_eq!(count(obj.track(), &q2), c);
    }
}
