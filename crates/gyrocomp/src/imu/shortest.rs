//! The shortest text that parses back to the same `f64`, byte for byte what Rust's `{:?}`
//! writes, at ryu's speed (Adams 2018): the log writer's formatter.
//!
//! Ryu and Rust's formatter find the same shortest digits; they differ in two places only,
//! both handled here. Layout: Rust writes `1e-5 <= |v| < 1e-4` as `1.5e-5`, ryu as
//! `0.000015`. Ties: where two shortest strings are equally close to `v` (its exact
//! decimal expansion then ends one digit past them, in a 5), Rust rounds the digit up and
//! ryu to even. A tie needs an exact expansion of at most 18 significant digits, which a
//! value with many fractional bits does not have (every value of magnitude below 2^30
//! with a full mantissa); those few values go to `{:?}` itself.

use std::fmt::Write;

/// Append `v` (finite) to `out` exactly as `write!(out, "{v:?}")` would.
pub fn push_shortest(out: &mut String, v: f64) {
    if !v.is_finite() || may_tie(v) {
        let _ = write!(out, "{v:?}");
        return;
    }
    let mut buf = ryu::Buffer::new();
    let text = buf.format_finite(v);
    let (sign, body) = match text.strip_prefix('-') {
        Some(b) => ("-", b),
        None => ("", text),
    };
    match body.strip_prefix("0.0000") {
        // ryu's 0.0000ddd (1e-5 <= |v| < 1e-4) is Rust's d.dde-5
        Some(digits) if !digits.starts_with('0') => {
            let (first, rest) = digits.split_at(1);
            out.push_str(sign);
            out.push_str(first);
            if !rest.is_empty() {
                out.push('.');
                out.push_str(rest);
            }
            out.push_str("e-5");
        }
        _ => out.push_str(text),
    }
}

/// Whether `v`'s exact decimal expansion may have 18 significant digits or fewer (a
/// shortest-digits tie is possible only then). Conservative: it may say yes where no tie
/// is, never no where one is.
fn may_tie(v: f64) -> bool {
    let bits = v.to_bits();
    let biased = ((bits >> 52) & 0x7ff) as i32;
    if biased == 0 {
        return v == 0.0; // subnormals have over 300 fractional digits; zero is exact
    }
    let e = biased - 1023; // 2^e <= |v| < 2^(e+1)
    let mantissa = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
    // fractional binary digits, each one decimal digit of the exact expansion (ending in 5)
    let frac = 52 - e - mantissa.trailing_zeros() as i32;
    if frac <= 0 {
        return true; // an integer: exact, and ties possible past 17 digits
    }
    // significant digits = integer digits + fractional digits - leading fractional zeros;
    // integer digits <= floor(e log10 2) + 1, leading zeros <= ceil(-e log10 2) for e < 0
    let int_digits = if e >= 0 { e * 30103 / 100_000 + 1 } else { 0 };
    let leading_zeros = if e < 0 {
        (-e * 30103 + 99_999) / 100_000
    } else {
        0
    };
    int_digits + frac - leading_zeros <= 19
}

#[cfg(test)]
mod tests {
    use super::*;

    fn debug(v: f64) -> String {
        format!("{v:?}")
    }

    fn ours(v: f64) -> String {
        let mut s = String::new();
        push_shortest(&mut s, v);
        s
    }

    /// Byte-identical to `{:?}` (the independent reference: the standard library's
    /// Grisu/Dragon formatter) on 2 million values from each of four families: random bit
    /// patterns (every exponent), log-uniform magnitudes from 1e-20 to 1e20, sensor-like
    /// values (rad/s, m/s², seconds at 100 Hz and in ticks), and the values with few
    /// fractional bits where the ties are; plus the layout boundaries.
    #[test]
    fn it_writes_what_debug_writes() {
        let mut s: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            s
        };
        let mut checked = 0u64;
        let mut check = |v: f64| {
            assert_eq!(ours(v), debug(v), "bits {:#x}", v.to_bits());
            checked += 1;
        };
        for i in 0..2_000_000u64 {
            let r = next();
            check(f64::from_bits(r));
            let u = (r >> 11) as f64 / (1u64 << 53) as f64;
            check((u - 0.5) * 10f64.powf(((r >> 3) % 4000) as f64 / 100.0 - 20.0));
            check(i as f64 * 0.01 + 1e4 * u);
            check((u - 0.5) * 1e-3);
            // few fractional bits: k / 2^j at large magnitudes (the ties)
            let k = (r >> 20) as f64;
            check(k / (1u64 << ((r & 31) as u32)) as f64);
            check(-(k / 1024.0));
        }
        for v in [
            0.0,
            -0.0,
            1.0,
            0.1,
            1e-4,
            1e-5,
            9.9999e-5,
            1e-5_f64.next_up(),
            1e15,
            1e16,
            1e17,
            5e-324,
            f64::MAX,
            f64::MIN_POSITIVE,
            2.5,
            0.5,
            1.5e-7,
        ] {
            check(v);
            check(-v);
        }
        assert!(checked > 12_000_000);
    }
}
