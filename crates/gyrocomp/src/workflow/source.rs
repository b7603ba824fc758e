//! JSON inputs (params files, sections files) named by a file or given as text: the
//! command line reads files, the Python package also takes dicts and calibration objects
//! (as their JSON text), and both parse them here the same way.
//!
//! A params document given as text is read exactly as the same text in a file would be
//! ([`ParamsFile::parse`]), so a calibration handed on in memory gives the bits a
//! params.json on disk gives.

use super::apply::{apply_calibration_owned, Applied, ApplyOptions};
use super::params::ParamsFile;
use crate::error::{Error, Result};
use crate::imu::{GyroLag, ImuLog};
use crate::model::ErrorModel;
use crate::session::{parse_sections, read_sections, AccelModel, Section};
use crate::spelling::opt;
use std::path::PathBuf;

/// A JSON input: a file, or text with the name messages give it.
#[derive(Clone, Debug, PartialEq)]
pub enum Source {
    /// A file.
    File(PathBuf),
    /// JSON text.
    Text {
        /// Its name in messages (e.g. `<sections>`).
        name: String,
        /// The JSON.
        text: String,
    },
}

impl Source {
    /// The name messages give it (the file's path, or the text's name).
    pub fn name(&self) -> String {
        match self {
            Source::File(p) => p.display().to_string(),
            Source::Text { name, .. } => name.clone(),
        }
    }

    /// The sections it holds, against a log of `log_len` samples.
    pub fn sections(&self, log_len: usize) -> Result<Vec<Section>> {
        Ok(match self {
            Source::File(p) => read_sections(p, log_len)?,
            Source::Text { name, text } => parse_sections(text, name, log_len)?,
        })
    }
}

/// A params document (params.json, truth.json, or any JSON with `P` and `bias_rad_s`,
/// or `q`) read as a [`ParamsFile`]: the gyro model it holds and the file.
#[derive(Clone, Debug)]
pub struct Params {
    /// Where it came from.
    pub source: Source,
    /// The gyro model.
    pub model: ErrorModel,
    /// The file.
    pub file: ParamsFile,
}

impl Params {
    /// Read the file and its model ([`ParamsFile::parse`]).
    pub fn read(source: &Source) -> Result<Self> {
        let name = source.name();
        let file = match source {
            Source::File(p) => {
                let text =
                    std::fs::read_to_string(p).map_err(|e| Error::io(p, "cannot read", e))?;
                ParamsFile::parse(&text, &name)?
            }
            Source::Text { text, .. } => ParamsFile::parse(text, &name)?,
        };
        let model = file.model().map_err(|e| crate::model::ModelError::InFile {
            path: name,
            inner: Box::new(e),
        })?;
        Ok(Self {
            source: source.clone(),
            model,
            file,
        })
    }

    /// The gyro timing of its `gyro_timing` block ([`ParamsFile::timing`]).
    pub fn timing(&self) -> Result<GyroLag> {
        self.file.timing(&self.source.name())
    }

    /// The accelerometer model of its `accel` block (`None` when absent or null).
    pub fn accel(&self) -> Result<Option<AccelModel>> {
        Ok(self.file.accel.clone())
    }
}

/// The model, the accelerometer block and the options of applying `params` (none: the
/// nominal gyro, no accelerometer block, gyrocomp's own timing) with `opts`, the params'
/// gyro timing in the options; checked as every front end checks them (`rebias` keeps P
/// and G from the params, so it needs them).
pub fn apply_setup(
    params: Option<&Params>,
    opts: &ApplyOptions,
) -> Result<(ErrorModel, Option<AccelModel>, ApplyOptions)> {
    if opts.rebias && params.is_none() {
        return Err(Error::bad_input(format!(
            "{} needs {} (it keeps P and G from them)",
            opt("rebias"),
            opt("params")
        )));
    }
    let model = params.map_or_else(ErrorModel::nominal, |p| p.model);
    let accel = params.map(Params::accel).transpose()?.flatten();
    let opts = ApplyOptions {
        timing: params.map(Params::timing).transpose()?.unwrap_or_default(),
        ..opts.clone()
    };
    Ok((model, accel, opts))
}

/// `raw` with `params` applied ([`apply_setup`], then
/// [`super::apply::apply_calibration_owned`]): what `gyrocomp compensate` and `survey`
/// and the Python package's `compensate` and `survey` use.
pub fn apply_params(raw: ImuLog, params: Option<&Params>, opts: &ApplyOptions) -> Result<Applied> {
    let (model, accel, opts) = apply_setup(params, opts)?;
    apply_calibration_owned(raw, &model, accel.as_ref(), &opts)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_reads_as_the_same_file_does() {
        let dir = tempfile::tempdir().unwrap();
        let accel =
            AccelModel::new([0.001, 0.0, -0.002], [1.0, 1.01, 0.99], [0.1, 0.2, 0.3]).unwrap();
        let doc = serde_json::json!({
            "P": [[1.01, 0.002, 0.0], [0.0, 0.99, 0.0], [0.0, 0.0001, 1.0]],
            "bias_rad_s": [0.001, -0.002, 0.0003],
            "accel": accel,
        });
        let text = serde_json::to_string_pretty(&doc).unwrap();
        let path = dir.path().join("p.json");
        std::fs::write(&path, &text).unwrap();
        let f = Params::read(&Source::File(path)).unwrap();
        let t = Params::read(&Source::Text {
            name: "<params>".into(),
            text: text.clone(),
        })
        .unwrap();
        assert_eq!(f.model, t.model);
        assert_eq!(f.file, t.file);
        assert_eq!(f.accel().unwrap(), Some(accel));
        assert_eq!(t.accel().unwrap(), f.accel().unwrap());
        // a broken accel block is refused when the file is read, before anything is applied
        let broken = text.replace("bias_m_s2", "bias");
        let e = Params::read(&Source::Text {
            name: "<params>".into(),
            text: broken,
        })
        .unwrap_err();
        assert!(
            e.to_string().starts_with("<params>: the accel block"),
            "{e}"
        );
        let bad = Params::read(&Source::Text {
            name: "<params>".into(),
            text: "{\"q\": [1, 2]}".into(),
        })
        .unwrap_err();
        assert_eq!(bad.kind(), crate::Kind::BadInput);
        assert!(bad.to_string().starts_with("<params>: "), "{bad}");
    }
}
