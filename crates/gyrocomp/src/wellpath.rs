//! Well positions from survey stations by the minimum-curvature method (the industry's
//! standard, e.g. SPE-84246; what welleng's `Survey` computes).
//!
//! Between stations 1 and 2 (measured depth ΔMD apart, inclination I, azimuth A) the
//! path is a circular arc; its dogleg angle is
//!
//! `β = 2 asin √( sin²((I₂−I₁)/2) + sin I₁ sin I₂ sin²((A₂−A₁)/2) )`
//!
//! (the haversine form of `cos β = cos(I₂−I₁) − sin I₁ sin I₂ (1 − cos(A₂−A₁))`, exact
//! for small angles), the ratio factor `RF = (2/β) tan(β/2)` (→ 1 + β²/12 as β → 0), and
//!
//! `ΔN = ΔMD/2 (sin I₁ cos A₁ + sin I₂ cos A₂) RF`,
//! `ΔE = ΔMD/2 (sin I₁ sin A₁ + sin I₂ sin A₂) RF`,
//! `ΔTVD = ΔMD/2 (cos I₁ + cos I₂) RF`.
//!
//! Angles in radians here, depths in metres. The dogleg severity is reported per 30 m.

use serde::Serialize;

/// One station: measured depth (m), inclination and azimuth (rad).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SurveyStation {
    /// Measured depth along the hole, m.
    pub md_m: f64,
    /// Inclination from vertical, rad.
    pub inc_rad: f64,
    /// Azimuth from north, rad.
    pub azi_rad: f64,
}

/// A station's position.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Position {
    /// Measured depth, m.
    pub md_m: f64,
    /// True vertical depth, m (down positive).
    pub tvd_m: f64,
    /// North, m.
    pub north_m: f64,
    /// East, m.
    pub east_m: f64,
    /// Dogleg severity from the previous station, deg per 30 m (0 at the first).
    pub dls_deg_30m: f64,
}

/// The dogleg angle between two stations (module docs), rad.
pub fn dogleg(a: &SurveyStation, b: &SurveyStation) -> f64 {
    let di = ((b.inc_rad - a.inc_rad) / 2.0).sin();
    let da = ((b.azi_rad - a.azi_rad) / 2.0).sin();
    let h = di * di + a.inc_rad.sin() * b.inc_rad.sin() * da * da;
    2.0 * h.clamp(0.0, 1.0).sqrt().asin()
}

/// The ratio factor `(2/β) tan(β/2)`, by its series below 1e-4 rad.
fn ratio_factor(beta: f64) -> f64 {
    if beta < 1e-4 {
        1.0 + beta * beta / 12.0
    } else {
        2.0 / beta * (beta / 2.0).tan()
    }
}

/// Positions of `stations` (in order of depth), starting at (0, 0, 0).
pub fn minimum_curvature(stations: &[SurveyStation]) -> Vec<Position> {
    let mut out = Vec::with_capacity(stations.len());
    let (mut n, mut e, mut v) = (0.0, 0.0, 0.0);
    for (k, s) in stations.iter().enumerate() {
        let mut dls = 0.0;
        if k > 0 {
            let p = &stations[k - 1];
            let dmd = s.md_m - p.md_m;
            let beta = dogleg(p, s);
            let rf = ratio_factor(beta);
            let h = dmd / 2.0 * rf;
            n += h * (p.inc_rad.sin() * p.azi_rad.cos() + s.inc_rad.sin() * s.azi_rad.cos());
            e += h * (p.inc_rad.sin() * p.azi_rad.sin() + s.inc_rad.sin() * s.azi_rad.sin());
            v += h * (p.inc_rad.cos() + s.inc_rad.cos());
            if dmd > 0.0 {
                dls = beta.to_degrees() * 30.0 / dmd;
            }
        }
        out.push(Position {
            md_m: s.md_m,
            tvd_m: v,
            north_m: n,
            east_m: e,
            dls_deg_30m: dls,
        });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(md: f64, inc_deg: f64, azi_deg: f64) -> SurveyStation {
        SurveyStation {
            md_m: md,
            inc_rad: inc_deg.to_radians(),
            azi_rad: azi_deg.to_radians(),
        }
    }

    #[test]
    fn a_straight_hole_is_its_own_depth() {
        let p = minimum_curvature(&[st(0.0, 0.0, 0.0), st(500.0, 0.0, 0.0), st(1000.0, 0.0, 0.0)]);
        assert_eq!(p[2].tvd_m, 1000.0);
        assert_eq!((p[2].north_m, p[2].east_m), (0.0, 0.0));
        // a straight slant hole: every segment a line
        let p = minimum_curvature(&[st(0.0, 30.0, 60.0), st(1000.0, 30.0, 60.0)]);
        let h = 1000.0 * 30f64.to_radians().sin();
        assert!((p[1].tvd_m - 1000.0 * 30f64.to_radians().cos()).abs() < 1e-9);
        assert!(
            (p[1].north_m - h * 0.5).abs() < 1e-9
                && (p[1].east_m - h * 0.75f64.sqrt()).abs() < 1e-9
        );
    }

    #[test]
    fn a_constant_build_is_a_circle() {
        // build from vertical to 90 deg at 3 deg/30 m, due north: radius R = 30/(3 deg);
        // minimum curvature is exact on a circle, whatever the station spacing
        let r = 30.0 / 3f64.to_radians();
        for every in [1.0, 30.0, 300.0] {
            let len = r * std::f64::consts::FRAC_PI_2;
            let n = (len / every).ceil() as usize;
            let s: Vec<SurveyStation> = (0..=n)
                .map(|k| {
                    let md = (k as f64 * every).min(len);
                    st(md, (md / r).to_degrees(), 0.0)
                })
                .collect();
            let p = minimum_curvature(&s);
            let last = p.last().unwrap();
            assert!(
                (last.tvd_m - r).abs() < 1e-9 * r,
                "every {every}: tvd {}",
                last.tvd_m
            );
            assert!(
                (last.north_m - r).abs() < 1e-9 * r,
                "north {}",
                last.north_m
            );
            assert!(last.east_m.abs() < 1e-12);
            assert!(p
                .iter()
                .skip(1)
                .all(|q| (q.dls_deg_30m - 3.0).abs() < 1e-9 || q.md_m == len));
        }
    }

    #[test]
    fn the_ratio_factor_tends_to_one() {
        // tiny doglegs: the series and the closed form agree where both are accurate
        for beta in [1e-9, 1e-6, 1e-4, 1e-3] {
            let closed = 2.0 / beta * (beta / 2.0f64).tan();
            let rf = ratio_factor(beta);
            assert!((rf - closed).abs() < 1e-12, "{beta}: {rf} vs {closed}");
            assert!(rf >= 1.0);
        }
        // the dogleg of an azimuth change at zero inclination is zero
        assert_eq!(dogleg(&st(0.0, 0.0, 0.0), &st(10.0, 0.0, 90.0)), 0.0);
    }
}

#[cfg(test)]
mod welleng {
    use super::*;

    /// welleng's minimum curvature on the same 101 stations
    /// (scripts/mincurve_reference.py): every position within 1 mm over 1000 m.
    #[test]
    fn positions_match_welleng() {
        let text = include_str!("../tests/data/mincurve_reference.csv");
        let rows: Vec<Vec<f64>> = text
            .lines()
            .skip(1)
            .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
            .collect();
        let st: Vec<SurveyStation> = rows
            .iter()
            .map(|r| SurveyStation {
                md_m: r[0],
                inc_rad: r[1].to_radians(),
                azi_rad: r[2].to_radians(),
            })
            .collect();
        let p = minimum_curvature(&st);
        let mut worst = 0.0f64;
        for (q, r) in p.iter().zip(&rows) {
            for (a, b) in [(q.north_m, r[3]), (q.east_m, r[4]), (q.tvd_m, r[5])] {
                worst = worst.max((a - b).abs());
            }
            assert!(
                (q.dls_deg_30m - r[6]).abs() < 1e-6,
                "dls at {}: {} vs {}",
                r[0],
                q.dls_deg_30m,
                r[6]
            );
        }
        assert!(worst < 1e-3, "worst position difference {worst} m");
        eprintln!("worst position difference against welleng: {worst:.2e} m");
    }
}
