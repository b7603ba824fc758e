//! The figure of `gyrocomp allan`: each sensor's Allan deviation per axis on log-log
//! axes, with the lines of the noise terms read off it (dashed, in the axis' colour).

use super::figure::{colors, Figure, Marker, Panel, Series, Style};
use gyrocomp::noise::{AxisNoise, NoiseReport};

/// The look of x, y, z: the axis colours, and nested markers and line widths (a large
/// open circle and a wide line for x, an open square for y, a small filled triangle and
/// a thin line for z), so that where the three curves coincide (the white-noise slope
/// usually) all three stay visible.
fn axis_series(k: usize, name: &str, pts: Vec<(f64, f64)>) -> Series {
    let s = Series::line(name, colors::AXES[k], pts).with_style(Style::LinePoints);
    match k {
        0 => s.with_width(4).with_marker(Marker::Circle, 7).hollow(),
        1 => s.with_width(2).with_marker(Marker::Square, 4).hollow(),
        _ => s.with_width(1).with_marker(Marker::Triangle, 3),
    }
}

/// The two panels (gyro, accelerometer) on log-log axes over the curves' cluster times.
pub fn allan_figure(r: &NoiseReport) -> Figure {
    let panel = |axes: &[AxisNoise], what: &str, unit: &str| {
        let taus = axes.iter().flat_map(|a| a.curve.iter().map(|p| p.tau_s));
        let (lo, hi) = taus.fold((f64::INFINITY, 0.0f64), |(a, b), t| (a.min(t), b.max(t)));
        let (lo, hi) = if lo.is_finite() && hi > lo {
            (lo, hi)
        } else {
            (0.01, 100.0)
        };
        // the lines stay within the curves' ranges (no axis stretched by a term that
        // only matters outside it)
        let ys = axes.iter().flat_map(|a| a.curve.iter().map(|p| p.adev));
        let (ymin, ymax) = ys.fold((f64::INFINITY, 0.0f64), |(a, b), y| (a.min(y), b.max(y)));
        let mut series = Vec::new();
        let mut drawn = [false; 5];
        for (k, a) in axes.iter().enumerate() {
            for (j, line) in term_lines(a, lo, hi) {
                let line: Vec<(f64, f64)> = line
                    .into_iter()
                    .filter(|p| p.1 >= ymin / 3.0 && p.1 <= ymax * 3.0)
                    .collect();
                drawn[j] |= !line.is_empty();
                let (style, _) = TERM_LOOK[j];
                let s = Series::line("", colors::AXES[k], line)
                    .with_style(style)
                    .with_width(if j == SUM { 2 } else { 1 });
                series.push(if j == SUM { s.with_opacity(0.45) } else { s });
            }
        }
        for (k, a) in axes.iter().enumerate() {
            let pts: Vec<(f64, f64)> = a.curve.iter().map(|p| (p.tau_s, p.adev)).collect();
            // the error bar as a band, symmetric on the log axis: adev / (1 + e), adev (1 + e)
            let band = a
                .curve
                .iter()
                .map(|p| {
                    let e = 1.0 + (p.err / p.adev).max(0.0);
                    (p.tau_s, p.adev / e, p.adev * e)
                })
                .collect();
            let name = format!("{} axis (band: its error bar)", ["x", "y", "z"][k.min(2)]);
            series.push(axis_series(k, &name, pts).with_band(band));
        }
        // legend entries only, in grey: the lines are in their axis' colour
        for (j, &(style, name)) in TERM_LOOK.iter().enumerate() {
            if drawn[j] {
                series.push(
                    Series::line(
                        &format!("{name} (the axis' colour)"),
                        colors::RAW,
                        Vec::new(),
                    )
                    .with_style(style)
                    .with_width(if j == SUM { 2 } else { 1 }),
                );
            }
        }
        Panel {
            title: format!("{what}: Allan deviation (markers) and the fitted noise terms"),
            x_label: "cluster time tau (s, log scale)".into(),
            y_label: format!("Allan deviation ({unit}, log scale)"),
            log_x: true,
            log_y: true,
            series,
            ..Panel::default()
        }
    };
    let mut fig = Figure::new(
        &format!(
            "Overlapping Allan deviation of {} ({} samples, {:.0} s at {:.1} Hz)",
            r.log, r.samples, r.duration_s, r.rate_hz
        ),
        vec![
            panel(&r.axes[..3], "Gyro", "deg/h"),
            panel(&r.axes[3..], "Accelerometer", "mg"),
        ],
    )
    .with_shared_legend();
    fig.row_height = 400;
    fig
}

/// Index of the fitted sum in [`TERM_LOOK`] (after the four terms).
const SUM: usize = 4;

/// Each term's line style and legend name (0 quantisation, 1 white noise, 2 bias
/// instability, 3 random walk, as [`gyrocomp::stats::allan::NoiseTerms::component`]; then
/// the sum): the slope on the log-log axes says which term a line is, the style says it
/// too.
const TERM_LOOK: [(Style, &str); 5] = [
    (Style::Dotted, "quantisation, slope -1"),
    (Style::Dashed, "white noise (ARW / VRW), slope -1/2"),
    (Style::LongDashed, "bias instability, flat"),
    (Style::Dotted, "random walk (RRW / AcRW), slope +1/2"),
    (Style::Line, "fitted sum of the terms (pale)"),
];

/// Each determined term's share of the curve, `sqrt(component)`, over the plot (in the
/// curve's unit), and the whole fit (index [`SUM`]), with the term's index.
fn term_lines(a: &AxisNoise, lo: f64, hi: f64) -> Vec<(usize, Vec<(f64, f64)>)> {
    let (l0, l1) = (lo.log10(), hi.log10());
    let xs: Vec<f64> = (0..=40)
        .map(|i| 10f64.powf(l0 + (l1 - l0) * i as f64 / 40.0))
        .collect();
    let mut out: Vec<(usize, Vec<(f64, f64)>)> = (0..4)
        .filter(|&j| xs.iter().any(|&x| a.fit.component(j, x) > 0.0))
        .map(|j| {
            let line = xs
                .iter()
                .map(|&x| (x, a.fit.component(j, x).sqrt()))
                .collect();
            (j, line)
        })
        .collect();
    if !out.is_empty() {
        out.push((SUM, xs.iter().map(|&x| (x, a.fit.sigma(x))).collect()));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyrocomp::sim::{turntable, TurntableParams};

    /// The Allan figure of a static log reads well: the three axes' curves lie on top of
    /// each other where white noise dominates, yet the nested markers keep them apart
    /// (no look-alike entries), the legend is off the plots and the x axis ends where the
    /// curves end.
    #[test]
    fn allan_figure_reads_well() {
        let p = TurntableParams {
            table_rate_deg_s: 0.0,
            rate_hz: 100.0,
            samples: 30_000,
            ..Default::default()
        };
        let sim = turntable::simulate(&p, 3).unwrap();
        let r = gyrocomp::noise::analyse(&sim.log);
        let fig = allan_figure(&r);
        assert_eq!(crate::figure::problems(&fig).unwrap(), Vec::<String>::new());
        let rendered = crate::figure::render(&fig).unwrap();
        let legend = rendered.legend.expect("one legend under both panels");
        assert!(rendered.panels.iter().all(|l| !l.plot.overlaps(&legend)));
        let panel = &fig.panels[0];
        assert!(panel.log_x && panel.log_y && panel.x_range.is_none());
        let last_tau = r.axes[0].curve.iter().map(|c| c.tau_s).fold(0.0, f64::max);
        let xmax = panel
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|q| q.0))
            .fold(0.0, f64::max);
        assert!(
            xmax <= last_tau * 1.0001,
            "{xmax} beyond the last cluster time {last_tau}"
        );
    }
}
