//! Latency statistics of one real-time loop, preallocated (`docs/realtime.md`, "What a tick may
//! do").
//!
//! Mean and standard deviation hide the tail, so the loop keeps HDR histograms (3 significant
//! digits, 1 ns .. 1 s) of its wake-up latency (wake-up minus deadline), its period error (the
//! measured interval between wake-ups minus the nominal one) and its compute time, plus counters of
//! missed deadlines (wake-ups later than a budget) and skipped periods. The histograms are sized
//! once with `auto(false)`, so recording never resizes, and values outside the range are clamped
//! (and counted) instead of failing. Each arm's RT thread owns one [`LoopStats`]; the status
//! service reads a [`LoopStatsSnapshot`].

use hdrhistogram::Histogram;
use serde::Serialize;

use crate::schedule::Wake;

/// Lowest recordable value (ns).
pub const LOWEST_NS: u64 = 1;
/// Highest recordable value (ns): 1 s. A longer stall is clamped to it and counted.
pub const HIGHEST_NS: u64 = 1_000_000_000;
const SIGFIG: u8 = 3;

/// Statistics could not be set up.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, thiserror::Error)]
pub enum StatsError {
    /// The nominal period must be positive.
    #[error("the loop period must be positive, got {period_ns} ns")]
    ZeroPeriod {
        /// The period given.
        period_ns: u64,
    },
    /// hdrhistogram refused the bounds (cannot happen with the fixed bounds; kept as an error
    /// rather than a panic).
    #[error("histogram creation failed: {0}")]
    Histogram(String),
}

/// Percentiles of one histogram (ns).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Default)]
pub struct HistogramSummary {
    /// Values recorded.
    pub count: u64,
    /// Smallest value.
    pub min_ns: u64,
    /// Mean.
    pub mean_ns: f64,
    /// Median.
    pub p50_ns: u64,
    /// 99th percentile.
    pub p99_ns: u64,
    /// 99.9th percentile.
    pub p99_9_ns: u64,
    /// Largest value (clamped at 1 s).
    pub max_ns: u64,
}

impl HistogramSummary {
    fn of(h: &Histogram<u64>) -> Self {
        if h.is_empty() {
            return HistogramSummary::default();
        }
        HistogramSummary {
            count: h.len(),
            min_ns: h.min(),
            mean_ns: h.mean(),
            p50_ns: h.value_at_quantile(0.5),
            p99_ns: h.value_at_quantile(0.99),
            p99_9_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
        }
    }
}

/// What the status service reports for one loop.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoopStatsSnapshot {
    /// Nominal period (ns).
    pub period_ns: u64,
    /// Budget beyond which a wake-up counts as a missed deadline (ns).
    pub deadline_budget_ns: u64,
    /// Wake-ups recorded.
    pub cycles: u64,
    /// Wake-ups later than the budget.
    pub missed_deadlines: u64,
    /// Overrun events (the next deadline had already passed).
    pub overruns: u64,
    /// Whole periods skipped by those overruns.
    pub skipped_periods: u64,
    /// Values clamped into the histogram range (stalls longer than 1 s).
    pub clamped: u64,
    /// Wake-up latency: wake-up minus deadline.
    pub wakeup_latency: HistogramSummary,
    /// |measured interval between consecutive wake-ups − nominal interval|.
    pub period_error: HistogramSummary,
    /// Compute time per tick.
    pub compute_time: HistogramSummary,
}

/// Preallocated latency statistics of one loop.
#[derive(Debug, Clone)]
pub struct LoopStats {
    period_ns: u64,
    deadline_budget_ns: u64,
    wakeup_latency: Histogram<u64>,
    period_error: Histogram<u64>,
    compute_time: Histogram<u64>,
    last: Option<(u64, u64)>,
    cycles: u64,
    missed_deadlines: u64,
    overruns: u64,
    skipped_periods: u64,
    clamped: u64,
}

impl LoopStats {
    /// Statistics of a loop with period `period_ns`; a wake-up later than
    /// `deadline_budget_ns` counts as a missed deadline (the period itself is the natural budget;
    /// the robot's is tighter: a cycle without a new command is already a lost packet,
    /// `docs/fci.md`).
    pub fn new(period_ns: u64, deadline_budget_ns: u64) -> Result<Self, StatsError> {
        if period_ns == 0 {
            return Err(StatsError::ZeroPeriod { period_ns });
        }
        let make = || -> Result<Histogram<u64>, StatsError> {
            let mut h = Histogram::new_with_bounds(LOWEST_NS, HIGHEST_NS, SIGFIG)
                .map_err(|e| StatsError::Histogram(e.to_string()))?;
            h.auto(false);
            Ok(h)
        };
        Ok(LoopStats {
            period_ns,
            deadline_budget_ns,
            wakeup_latency: make()?,
            period_error: make()?,
            compute_time: make()?,
            last: None,
            cycles: 0,
            missed_deadlines: 0,
            overruns: 0,
            skipped_periods: 0,
            clamped: 0,
        })
    }

    /// Records one wake-up (allocation-free).
    pub fn record_wake(&mut self, wake: &Wake) {
        self.cycles += 1;
        let lateness = wake.lateness_ns();
        if lateness > self.deadline_budget_ns {
            self.missed_deadlines += 1;
        }
        if wake.skipped > 0 {
            self.overruns += 1;
            self.skipped_periods += wake.skipped;
        }
        Self::record(&mut self.wakeup_latency, &mut self.clamped, lateness);
        if let Some((tick, woke)) = self.last
            && wake.tick > tick
        {
            let nominal = (wake.tick - tick).saturating_mul(self.period_ns);
            let measured = wake.woke_ns.saturating_sub(woke);
            Self::record(
                &mut self.period_error,
                &mut self.clamped,
                measured.abs_diff(nominal),
            );
        }
        self.last = Some((wake.tick, wake.woke_ns));
    }

    /// Records the compute time of one tick (allocation-free).
    pub fn record_compute(&mut self, ns: u64) {
        Self::record(&mut self.compute_time, &mut self.clamped, ns);
    }

    fn record(h: &mut Histogram<u64>, clamped: &mut u64, value: u64) {
        if value > HIGHEST_NS {
            *clamped += 1;
        }
        // Values below LOWEST_NS (a wake-up exactly on time) land in the lowest bucket.
        h.saturating_record(value.min(HIGHEST_NS));
    }

    /// Wake-ups later than the budget so far.
    pub fn missed_deadlines(&self) -> u64 {
        self.missed_deadlines
    }

    /// The figures for the status service (allocation-free, so it may be taken on any thread
    /// that owns the stats).
    pub fn snapshot(&self) -> LoopStatsSnapshot {
        LoopStatsSnapshot {
            period_ns: self.period_ns,
            deadline_budget_ns: self.deadline_budget_ns,
            cycles: self.cycles,
            missed_deadlines: self.missed_deadlines,
            overruns: self.overruns,
            skipped_periods: self.skipped_periods,
            clamped: self.clamped,
            wakeup_latency: HistogramSummary::of(&self.wakeup_latency),
            period_error: HistogramSummary::of(&self.period_error),
            compute_time: HistogramSummary::of(&self.compute_time),
        }
    }

    /// Starts a new window (e.g. per episode or per 10 s) without reallocating.
    pub fn reset(&mut self) {
        self.wakeup_latency.reset();
        self.period_error.reset();
        self.compute_time.reset();
        self.last = None;
        self.cycles = 0;
        self.missed_deadlines = 0;
        self.overruns = 0;
        self.skipped_periods = 0;
        self.clamped = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::{Clock, SimClock};
    use crate::schedule::{Schedule, wait_for_next_tick};

    const MS: u64 = 1_000_000;

    #[test]
    fn percentiles_of_known_lateness() {
        let clock = SimClock::new(0);
        let mut s = Schedule::new(0, MS).unwrap();
        let mut stats = LoopStats::new(MS, MS).unwrap();
        // 1000 wake-ups: lateness k µs for k = 1..=1000 (each one then runs 100 µs).
        for k in 1..=1000u64 {
            clock.delay_next_wakeup_ns(k * 1_000 % 900_000);
            let w = wait_for_next_tick(&clock, &mut s);
            stats.record_wake(&w);
            stats.record_compute(100_000);
            clock.advance_ns(100_000);
        }
        let snap = stats.snapshot();
        assert_eq!(snap.cycles, 1000);
        assert_eq!(snap.missed_deadlines, 0);
        assert_eq!(snap.overruns, 0);
        let l = snap.wakeup_latency;
        assert_eq!(l.count, 1000);
        // Values 1..=899 µs then 0..=100 µs (the modulo): at most x µs are x + 101 of them for
        // x > 100, so the 500th is 399 µs.
        assert!((l.p50_ns as f64 - 399_000.0).abs() < 1_000.0, "{l:?}");
        assert!(l.max_ns >= 899_000 && l.max_ns < 900_000, "{l:?}");
        assert_eq!(snap.compute_time.p99_ns / 1000, 100);
        // Period error = difference of consecutive lateness values: mostly 1 µs.
        assert!(snap.period_error.p50_ns <= 1_001, "{:?}", snap.period_error);
        assert!(snap.period_error.max_ns >= 898_000);
        let json = serde_json::to_string(&snap).unwrap();
        assert!(json.contains("\"p99_9_ns\""), "{json}");
    }

    #[test]
    fn missed_deadlines_overruns_and_clamping_are_counted() {
        let clock = SimClock::new(0);
        let mut s = Schedule::new(0, MS).unwrap();
        let mut stats = LoopStats::new(MS, 200_000).unwrap();
        stats.record_wake(&wait_for_next_tick(&clock, &mut s));
        clock.delay_next_wakeup_ns(300_000); // over the 200 µs budget
        stats.record_wake(&wait_for_next_tick(&clock, &mut s));
        clock.advance_ns(5 * MS); // overrun: skips
        let w = wait_for_next_tick(&clock, &mut s);
        assert!(w.skipped > 0);
        stats.record_wake(&w);
        clock.delay_next_wakeup_ns(3_000_000_000); // a 3 s stall: clamped at 1 s
        stats.record_wake(&wait_for_next_tick(&clock, &mut s));
        let snap = stats.snapshot();
        assert_eq!(snap.missed_deadlines, 2);
        assert_eq!(snap.overruns, 1);
        assert_eq!(snap.skipped_periods, w.skipped);
        assert!(snap.clamped >= 1);
        assert!(snap.wakeup_latency.max_ns >= 999_000_000);
        stats.reset();
        let snap = stats.snapshot();
        assert_eq!((snap.cycles, snap.wakeup_latency.count), (0, 0));
        assert!(clock.now_ns() > 3_000_000_000);
    }

    #[test]
    fn zero_period_is_an_error() {
        assert!(matches!(
            LoopStats::new(0, 0),
            Err(StatsError::ZeroPeriod { .. })
        ));
    }
}
