//! Statistics: summaries and rank tests of samples, and the distribution functions the
//! model-selection tests need.
//!
//! - [`samples`]: mean, spread, quantiles; Wilcoxon's rank-sum test (independent runs).
//! - [`signed_rank`]: Wilcoxon's signed-rank test (paired items).
//! - [`autocorr`]: the integrated autocorrelation time of a series;
//! - [`dist`]: log-gamma, the incomplete beta function and the F distribution's tail;
//! - [`allan`]: the overlapping Allan deviation and the noise terms on its slopes;
//! - [`select`]: the k-th smallest of a series without a copy (radix selection);
//! - [`batch`]: a mean's standard error by batch means (correlated samples).

pub mod allan;
pub mod autocorr;
pub mod batch;
pub mod dist;
pub mod samples;
pub mod select;
pub mod signed_rank;

pub use autocorr::integrated_autocorr_time;
pub use batch::batch_means_se;
pub use dist::{chi2_survival, f_survival, gamma_q, inc_beta, ln_gamma};
pub use samples::*;
pub use select::{kth_smallest, upper_median};
pub use signed_rank::signed_rank_z;
