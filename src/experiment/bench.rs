//! `gyrocomp bench`.
use crate::cli::args::BenchCmd;
use anyhow::Result;

/// `gyrocomp bench`.
pub fn bench(_a: BenchCmd) -> Result<()> {
    anyhow::bail!("bench: under construction")
}
