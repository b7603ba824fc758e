//! The paper's experiments (section 3), statistics, tables, and the `demo`.
pub mod bench;
pub mod cli;
