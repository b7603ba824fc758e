//! `gyrocomp experiment` and `gyrocomp demo`.
use crate::cli::args::{DemoCmd, ExperimentCmd};
use anyhow::Result;

/// `gyrocomp experiment`.
pub fn experiment(_a: ExperimentCmd) -> Result<()> {
    anyhow::bail!("experiment: under construction")
}

/// `gyrocomp demo`.
pub fn demo(_a: DemoCmd) -> Result<()> {
    anyhow::bail!("demo: under construction")
}
