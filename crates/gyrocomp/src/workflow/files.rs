//! A log file compensated or surveyed as a user asks for it, the decision of how to read
//! it made here and not by the front end: whole when it is short or must be whole (a
//! rebias, imu_tk's pair of files, stations by measured depth), else chunk by chunk in
//! two passes ([`super::stream`]); the params file applied the same way on both paths
//! (its model, its accelerometer block, its gyro timing). What `gyrocomp compensate` and
//! `gyrocomp survey` run.

use super::apply::{apply_calibration_owned, Applied, ApplyOptions};
use super::limits::within;
use super::settings::ReadSettings;
use super::source::{apply_setup, Params, Source};
use super::stream::{compensate_long, survey_long, WHOLE_LIMIT};
use crate::error::Result;
use crate::imu::{read_csv_bounded, write_csv, Bounded, ImuLog};
use crate::model::ErrorModel;
use crate::session::AccelModel;
use crate::spelling::opt;
use crate::survey::{survey, Station, SurveyOptions};
use std::path::Path;

/// A log file, how to read it, and the calibration to apply to it.
#[derive(Clone, Copy, Debug)]
pub struct FileRequest<'a> {
    /// The log.
    pub log: &'a Path,
    /// How to read it (its options checked before anything is read).
    pub read: &'a ReadSettings,
    /// The params file (none: the nominal gyro, no accelerometer block), read after the
    /// log's first rows, so a bad log is reported before a bad params file.
    pub params: Option<&'a Source>,
    /// How to apply it (clock, rebias, accelerometer, latitude); the params' gyro timing
    /// is taken from the params file.
    pub apply: &'a ApplyOptions,
}

/// What compensating a file did.
#[derive(Clone, Debug)]
pub struct Compensated {
    /// Samples written.
    pub samples: usize,
    /// The model applied (its bias re-estimated with a rebias).
    pub model: ErrorModel,
    /// What was done, one line each.
    pub notes: Vec<String>,
    /// What may be wrong, one line each.
    pub warnings: Vec<String>,
}

/// What surveying a file gave.
#[derive(Clone, Debug)]
pub struct Surveyed {
    /// The stations.
    pub stations: Vec<Station>,
    /// The log's first time on its decided clock, s (the stations' `t_s` count from it).
    pub t0: f64,
    /// What was done, one line each.
    pub notes: Vec<String>,
    /// What may be wrong, one line each.
    pub warnings: Vec<String>,
}

impl FileRequest<'_> {
    /// The params read and checked, with the latitude checked first (as every command
    /// checks it): the model, the accelerometer block and the options with their timing.
    fn setup(&self) -> Result<(ErrorModel, Option<AccelModel>, ApplyOptions)> {
        if let Some(v) = self.apply.latitude_deg {
            within(opt("latitude"), v, (-90.0, 90.0), " deg")?;
        }
        let params = self.params.map(Params::read).transpose()?;
        apply_setup(params.as_ref(), self.apply)
    }

    /// The log whole when it is short or must be whole (a rebias, imu_tk's pair), else its
    /// chunks.
    fn read(&self) -> Result<Bounded> {
        self.read.check()?;
        if self.apply.rebias || self.read.accel_file.is_some() {
            return Ok(Bounded::Whole(self.read.read(self.log)?));
        }
        Ok(read_csv_bounded(
            self.log,
            &self.read.options(),
            WHOLE_LIMIT,
        )?)
    }

    /// The whole log read, with the calibration applied (what a survey by measured depth
    /// needs).
    pub fn applied(&self) -> Result<Applied> {
        let raw = self.read.read(self.log)?;
        self.apply_to(raw)
    }

    fn apply_to(&self, raw: ImuLog) -> Result<Applied> {
        let (model, accel, opts) = self.setup()?;
        apply_calibration_owned(raw, &model, accel.as_ref(), &opts)
    }
}

/// Compensate the log of `req` into the CSV `out` (written whole or not at all).
pub fn compensate_file(req: &FileRequest<'_>, out: &Path) -> Result<Compensated> {
    match req.read()? {
        Bounded::Whole(raw) => {
            let ap = req.apply_to(raw)?;
            let mut log = ap.log;
            let ImuLog { gyro, accel, .. } = &mut log;
            ap.model.compensate_all(gyro, accel);
            write_csv(out, &log)?;
            Ok(Compensated {
                samples: log.len(),
                model: ap.model,
                notes: ap.notes,
                warnings: ap.warnings,
            })
        }
        Bounded::Long(chunks) => {
            let (model, accel, opts) = req.setup()?;
            let read = req.read.options();
            let (samples, notes, warnings) =
                compensate_long(req.log, &read, chunks, &model, accel.as_ref(), &opts, out)?;
            Ok(Compensated {
                samples,
                model,
                notes,
                warnings,
            })
        }
    }
}

/// Survey the log of `req` with `opts` (stations by time).
pub fn survey_file(req: &FileRequest<'_>, opts: &SurveyOptions) -> Result<Surveyed> {
    match req.read()? {
        Bounded::Whole(raw) => {
            let ap = req.apply_to(raw)?;
            Ok(Surveyed {
                stations: survey(&ap.log, &ap.model, opts),
                t0: ap.log.t[0],
                notes: ap.notes,
                warnings: ap.warnings,
            })
        }
        Bounded::Long(chunks) => {
            let (model, accel, apply) = req.setup()?;
            let read = req.read.options();
            let r = survey_long(req.log, &read, chunks, &model, accel.as_ref(), &apply, opts)?;
            Ok(Surveyed {
                stations: r.stations,
                t0: r.t0,
                notes: r.notes,
                warnings: r.warnings,
            })
        }
    }
}
