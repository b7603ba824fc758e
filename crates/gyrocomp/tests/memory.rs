//! Calibration memory grows by at most 64 bytes a sample (issue 12, item 5): the peak of
//! the bytes allocated while `calibrate` runs on a long drilling log, counted by this
//! test's allocator (exact and deterministic, unlike a resident-set size), at two log
//! lengths; the difference over the difference in samples is what a sample costs, the
//! fixed part (two clock segments, a chunk of reading, the threads) cancels.
//!
//! Both lengths are past two clock segments (`session::CLOCK_SEGMENT`), so both take the
//! path every long log takes. Eq. 5 with two PSO iterations runs the track, the
//! evaluations and the identifiability's normal equations (what LM steps from).

use gyrocomp::calibrate::MethodKind;
use gyrocomp::sim::drilling::{simulate, DrillingParams};
use gyrocomp::workflow::{calibrate_with_settings_owned, CalibrateSettings, ObjectiveChoice};
use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};

/// The system allocator, counting the bytes live and their peak.
struct Counting;

static LIVE: AtomicUsize = AtomicUsize::new(0);
static PEAK: AtomicUsize = AtomicUsize::new(0);

fn grew(by: usize) {
    let now = LIVE.fetch_add(by, Ordering::Relaxed) + by;
    PEAK.fetch_max(now, Ordering::Relaxed);
}

// SAFETY: every call is forwarded to `System` with the caller's layout; the counters
// are plain atomics and allocate nothing.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let p = unsafe { System.alloc(layout) };
        if !p.is_null() {
            grew(layout.size());
        }
        p
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) };
        LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        // counted as a new block beside the old one until the old is freed: the worst
        // case of a copy, what a realloc may cost
        let p = unsafe { System.realloc(ptr, layout, new_size) };
        if !p.is_null() {
            grew(new_size);
            LIVE.fetch_sub(layout.size(), Ordering::Relaxed);
        }
        p
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

/// Peak bytes live while calibrating a drilling log of `seconds` at 100 Hz, the log
/// itself included (it is handed over, as `gyrocomp calibrate` hands over what it read),
/// beyond what was live before the log was made; and the log's samples.
fn calibration_peak(seconds: f64) -> (usize, usize) {
    let p = DrillingParams {
        duration_s: seconds,
        ..Default::default()
    };
    let before = LIVE.load(Ordering::Relaxed);
    // the simulation's truth (attitudes, times) is dropped here: only the log stays
    let log = simulate(&p, 5).expect("simulation").log;
    let n = log.len();
    let settings = CalibrateSettings {
        objective: ObjectiveChoice::Gravity,
        method: MethodKind::Pso,
        optim: gyrocomp::workflow::OptimSettings {
            iters: Some(2),
            pop: 8,
            threads: Some(1),
            ..Default::default()
        },
        ..Default::default()
    };
    PEAK.store(LIVE.load(Ordering::Relaxed), Ordering::Relaxed);
    let (r, _) =
        calibrate_with_settings_owned(vec![log], &settings.check().expect("checked"), None)
            .expect("calibration");
    assert!(r.calibration.objective.is_finite());
    (n, PEAK.load(Ordering::Relaxed).saturating_sub(before))
}

#[test]
fn calibration_holds_at_most_64_bytes_a_sample() {
    // lengths one clock segment apart, so the last segment (the clock analysis' own
    // working memory, up to two segments) is the same length in both
    let seg = gyrocomp::session::CLOCK_SEGMENT as f64;
    let (n1, m1) = calibration_peak(6_000.0);
    let (n2, m2) = calibration_peak(6_000.0 + seg / 100.0);
    assert_eq!(n2 - n1, gyrocomp::session::CLOCK_SEGMENT);
    let per_sample = (m2 as f64 - m1 as f64) / (n2 - n1) as f64;
    eprintln!(
        "peak {:.1} MB at {n1} samples, {:.1} MB at {n2}: {per_sample:.1} bytes a sample, \
         the log's own included",
        m1 as f64 / 1e6,
        m2 as f64 / 1e6
    );
    assert!(
        per_sample <= 64.0,
        "calibration holds {per_sample:.1} bytes a sample"
    );
}
