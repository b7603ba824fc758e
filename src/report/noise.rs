//! The figure of `gyrocomp allan`: each sensor's Allan deviation per axis on log-log
//! axes, with the lines of the noise terms read off it (dashed, in the axis' colour).

use super::figure::{Figure, LegendPos, Panel, Series, Style};
use crate::noise::{AxisNoise, NoiseReport};

/// Distinct colours for x, y, z.
const AXIS_COLORS: [(u8, u8, u8); 3] = [(214, 39, 40), (44, 160, 44), (31, 119, 180)];

/// The two panels (gyro, accelerometer); x is log10 of the cluster time, labelled in s.
pub fn allan_figure(r: &NoiseReport) -> Figure {
    let panel = |axes: &[AxisNoise], what: &str, unit: &str| {
        let taus: Vec<f64> = axes
            .iter()
            .flat_map(|a| a.curve.iter().map(|p| p.tau_s.log10()))
            .collect();
        let lo = taus.iter().copied().fold(f64::INFINITY, f64::min).floor();
        let hi = taus
            .iter()
            .copied()
            .fold(f64::NEG_INFINITY, f64::max)
            .ceil();
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (-2.0, 2.0)
        };
        // the lines stay within the curves' decade range (no axis stretched by a term
        // that only matters outside it)
        let ys = axes.iter().flat_map(|a| a.curve.iter().map(|p| p.adev));
        let (ymin, ymax) = ys.fold((f64::INFINITY, 0.0f64), |(a, b), y| (a.min(y), b.max(y)));
        let mut series = Vec::new();
        for (a, &c) in axes.iter().zip(&AXIS_COLORS) {
            let pts: Vec<(f64, f64)> = a.curve.iter().map(|p| (p.tau_s.log10(), p.adev)).collect();
            series.push(Series::line(&a.axis, c, pts).with_style(Style::LinePoints));
            for line in term_lines(a, lo, hi) {
                let line: Vec<(f64, f64)> = line
                    .into_iter()
                    .filter(|p| p.1 >= ymin / 3.0 && p.1 <= ymax * 3.0)
                    .collect();
                series.push(
                    Series::line("", c, line)
                        .with_style(Style::Dashed)
                        .with_width(1),
                );
            }
        }
        Panel {
            title: format!(
                "{what}: the deviation (points) and the fitted noise terms with their sum (dashed)"
            ),
            x_label: "cluster time tau (s, log scale)".into(),
            y_label: format!("Allan deviation ({unit})"),
            log_y: true,
            x_range: Some((lo, hi)),
            x_ticks: Some(
                (lo as i32..=hi as i32)
                    .map(|k| (k as f64, format!("{}", 10f64.powi(k))))
                    .collect(),
            ),
            legend: LegendPos::UpperRight,
            series,
            ..Panel::default()
        }
    };
    Figure::new(
        &format!(
            "Overlapping Allan deviation of {} ({} samples, {:.0} s at {:.1} Hz)",
            r.log, r.samples, r.duration_s, r.rate_hz
        ),
        vec![
            panel(&r.axes[..3], "Gyro", "deg/h"),
            panel(&r.axes[3..], "Accelerometer", "mg"),
        ],
    )
}

/// Each determined term's share of the curve, `sqrt(component)`, over the plot (in the
/// curve's unit), and the whole fit.
fn term_lines(a: &AxisNoise, lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let xs: Vec<f64> = (0..=40).map(|i| lo + (hi - lo) * i as f64 / 40.0).collect();
    let mut out: Vec<Vec<(f64, f64)>> = (0..4)
        .filter(|&j| xs.iter().any(|&x| a.fit.component(j, 10f64.powf(x)) > 0.0))
        .map(|j| {
            xs.iter()
                .map(|&x| (x, a.fit.component(j, 10f64.powf(x)).sqrt()))
                .collect()
        })
        .collect();
    if !out.is_empty() {
        out.push(
            xs.iter()
                .map(|&x| (x, a.fit.sigma(10f64.powf(x))))
                .collect(),
        );
    }
    out
}
