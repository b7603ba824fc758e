//! A survey as a user asks for it: its options checked once with their ranges, and the
//! stations by measured depth with what they need (a depth column, two stations).

use super::limits::{self, within};
use crate::attitude::AlignOptions;
use crate::error::{Error, Result};
use crate::imu::ImuLog;
use crate::spelling::opt;

/// The survey's options from what a user gives (`every_s` > 0, `accel_window_s` >= 0,
/// both finite), with the command line's messages.
pub fn survey_options(
    every_s: f64,
    accel_window_s: f64,
    align_window_s: f64,
    latitude_deg: Option<f64>,
) -> Result<crate::survey::SurveyOptions> {
    within(opt("every"), every_s, limits::EVERY_S, " s")?;
    within(opt("accel_window"), accel_window_s, limits::WINDOW_S, " s")?;
    within(
        opt("align_window"),
        align_window_s,
        limits::ALIGN_WINDOW_S,
        " s",
    )?;
    if let Some(v) = latitude_deg {
        within(opt("latitude"), v, (-90.0, 90.0), " deg")?;
    }
    Ok(crate::survey::SurveyOptions {
        every_s,
        accel_window_s,
        align: AlignOptions {
            window_s: align_window_s,
            use_mag: true,
        },
        latitude_deg,
    })
}

/// The stations every `every_m` metres of `log`'s measured depth (a positive finite
/// spacing, a depth column and at least two stations, else the command line's messages).
pub fn depth_survey(
    log: &ImuLog,
    model: &crate::model::ErrorModel,
    opts: &crate::survey::SurveyOptions,
    every_m: f64,
) -> Result<Vec<crate::survey::DepthStation>> {
    within(opt("every_m"), every_m, limits::EVERY_M, " m")?;
    if log.md.is_none() {
        return Err(Error::bad_input(format!(
            "{}: {} needs a measured-depth column (md, md_m, md_ft, depth, ...)",
            log.name(),
            opt("every_m")
        )));
    }
    crate::survey::survey_by_depth(log, model, opts, every_m).ok_or_else(|| {
        Error::bad_input(format!(
            "{}: fewer than two stations every {every_m} m of measured depth",
            log.name()
        ))
    })
}
