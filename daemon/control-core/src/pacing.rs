//! How many setpoints one arm thread makes in one tick of the daemon's grid: as many as its
//! robot has consumed, so that the robot's clock, not the daemon's, sets the pace.
//!
//! A Franka controller runs its own 1 kHz clock and takes exactly one command per cycle; the
//! PC's clock is a different one (libfranka#184), and a robot whose clock runs slower than the
//! daemon's grid would be fed more setpoints than it takes (its buffer overflows: setpoints are
//! dropped), a faster one fewer (it starves: cycles without a command, which FCI counts as lost
//! and, twenty in a row, aborts on). So each arm thread keeps a fixed **lead**: the number of
//! setpoints written but not yet consumed by the robot, as the arm reports it in its state
//! (`last_setpoint_seq`). Each tick it writes what brings the lead back to its target —
//! usually one, sometimes none (a slower robot), sometimes two (a faster one), more after a
//! stall of the daemon — up to what the arm can rebuild from one setpoint's history. The
//! stream the robot sees is then the verified sequence, one sample per robot cycle, at the
//! robot's own rate, however far and however long its clock is off.
//!
//! While the arm does not report consuming this stream (not connected yet, reconnecting, an
//! arm in error or paused for longer than [`Pacing::stall_ticks`]), the
//! thread falls back to the grid: one setpoint per tick plus the catch-up of the periods it
//! lost, as before. That keeps a stream alive for an arm that is (re)connecting — its intake
//! begins a stream only on a new write — and an arm that stopped consuming is the
//! supervisor's to stop, by state age, error flags or the divergence of the two arms.
//!
//! Pure: the tick and the counts are parameters; nothing allocates.

/// The pacing rule's settings.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pacing {
    /// Setpoints kept written ahead of the robot's consumption. The arm reports consumption
    /// one cycle late, so the robot may run `lead − 1` cycles between two writes (a late
    /// wake-up, a burst of its cycles) before it misses one; and a stop reaches the robot
    /// about `lead` cycles after the daemon decided it (the stop is planned from the last
    /// *written* command, so this is delay, never a jump).
    pub lead: u64,
    /// The most setpoints one tick may write: what the arm can rebuild from one setpoint's
    /// history if it reads only the last of them.
    pub max_per_tick: u64,
    /// Ticks without the arm's consumption advancing after which the thread falls back to
    /// the grid. Short (twice the lead): an arm that reconnects drops what it had buffered
    /// and starts a stream only on a new write, so a pacer that kept waiting for consumption
    /// would starve it into Franka's 20-lost-packets rule.
    pub stall_ticks: u64,
    /// The most setpoints written beyond the arm's consumption while on the grid.
    pub max_ahead: u64,
}

impl Pacing {
    /// A lead of `lead` setpoints (the daemon's default, 4: the arm's jitter depth of 2, one
    /// cycle between the arm publishing its state and consuming, and one of the daemon's
    /// phase), up to `history` per tick (what one setpoint repeats of the ones before it),
    /// a fall back to the grid after twice the lead without consumption, and on the grid at
    /// most `2 × lead + 8` ahead of the consumption (below the arm's jitter buffer of 256 for
    /// a lead up to 100).
    pub const fn new(lead: u64, history: u64) -> Pacing {
        Pacing {
            lead,
            max_per_tick: history,
            stall_ticks: 2 * lead,
            max_ahead: 2 * lead + 8,
        }
    }
}

/// One arm thread's pacing state.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Pacer {
    pacing: Pacing,
    last_consumed: u64,
    last_advance_tick: Option<u64>,
    last_keepalive: Option<u64>,
    paced_ticks: u64,
    grid_ticks: u64,
}

/// What [`Pacer::due`] decided.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Due {
    /// Setpoints to write this tick.
    pub count: u64,
    /// Whether the robot's consumption set the count (false: the grid did).
    pub paced: bool,
}

impl Pacer {
    /// A pacer that has seen no consumption yet.
    pub fn new(pacing: Pacing) -> Pacer {
        Pacer {
            pacing,
            last_consumed: 0,
            last_advance_tick: None,
            last_keepalive: None,
            paced_ticks: 0,
            grid_ticks: 0,
        }
    }

    /// The settings.
    pub fn pacing(&self) -> Pacing {
        self.pacing
    }

    /// The last count the arm reported consuming of this stream (0: none).
    pub fn consumed(&self) -> u64 {
        self.last_consumed
    }

    /// Ticks paced by the robot and ticks on the grid so far.
    pub fn counts(&self) -> (u64, u64) {
        (self.paced_ticks, self.grid_ticks)
    }

    /// How many setpoints to write at grid tick `tick`, `skipped` grid periods after the
    /// previous one, with `written` setpoints of this stream written so far and the arm
    /// reporting `consumed` as the last one it took (`None`: no state this tick). A `consumed`
    /// beyond `written` belongs to another writer's stream and is not this stream's pace.
    pub fn due(&mut self, tick: u64, skipped: u64, written: u64, consumed: Option<u64>) -> Due {
        if let Some(c) = consumed.filter(|&c| c > 0 && c <= written) {
            if c > self.last_consumed || self.last_advance_tick.is_none() {
                self.last_advance_tick = Some(tick);
            }
            self.last_consumed = c;
        } else if consumed.is_some_and(|c| c == 0 || c > written) {
            // The arm consumes nothing of this stream (yet): nothing to pace by.
            self.last_advance_tick = None;
            self.last_consumed = 0;
        }
        let consuming = self
            .last_advance_tick
            .is_some_and(|t| tick.saturating_sub(t) <= self.pacing.stall_ticks);
        if consuming {
            self.paced_ticks += 1;
            let target = self.last_consumed + self.pacing.lead;
            return Due {
                count: target.saturating_sub(written).min(self.pacing.max_per_tick),
                paced: true,
            };
        }
        self.grid_ticks += 1;
        // On the grid, but never more than `max_ahead` beyond what the arm consumed: an arm
        // that stalls (a motion start on a real robot blocks its loop for a command exchange;
        // a process descheduled) would otherwise be buried under setpoints its buffer cannot
        // hold, and the ones it drops become holes in its stream later. Beyond the bound one
        // setpoint every `stall_ticks` keeps the stream alive for an arm that needs a new
        // write to (re)connect.
        let ahead = written.saturating_sub(self.last_consumed);
        let room = self.pacing.max_ahead.saturating_sub(ahead);
        let count = if room > 0 {
            (1 + skipped).min(room)
        } else if self
            .last_keepalive
            .is_none_or(|t| tick.saturating_sub(t) >= self.pacing.stall_ticks)
        {
            1
        } else {
            0
        };
        if room == 0 && count > 0 {
            self.last_keepalive = Some(tick);
        }
        Due {
            count: count.min(self.pacing.max_per_tick),
            paced: false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PACING: Pacing = Pacing::new(4, 32);

    /// A robot whose clock runs at `rate` (cycles per daemon tick), consuming one setpoint per
    /// cycle from what was written, reporting what it consumed with one tick's delay.
    struct Robot {
        rate: f64,
        phase: f64,
        consumed: u64,
        reported: u64,
        misses: u64,
    }

    impl Robot {
        fn new(rate: f64) -> Robot {
            Robot {
                rate,
                phase: 0.0,
                consumed: 0,
                reported: 0,
                misses: 0,
            }
        }

        /// One daemon tick's worth of robot cycles.
        fn run(&mut self, written: u64) {
            self.reported = self.consumed;
            self.phase += self.rate;
            while self.phase >= 1.0 {
                self.phase -= 1.0;
                if self.consumed < written {
                    self.consumed += 1;
                } else {
                    self.misses += 1;
                }
            }
        }
    }

    fn run(rate: f64, ticks: u64, stall_at: Option<(u64, u64)>) -> (Robot, u64, u64) {
        let mut pacer = Pacer::new(PACING);
        let mut robot = Robot::new(rate);
        let mut written = 0u64;
        let mut max_lead = 0;
        let mut tick = 0;
        let mut skipped = 0;
        while tick < ticks {
            let due = pacer.due(tick, skipped, written, Some(robot.reported));
            written += due.count;
            max_lead = max_lead.max(written - robot.consumed);
            robot.run(written);
            skipped = 0;
            if let Some((at, len)) = stall_at
                && tick == at
            {
                // The daemon sleeps through `len` ticks; the robot's clock goes on.
                for _ in 0..len {
                    robot.run(written);
                }
                skipped = len;
                tick += len;
            }
            tick += 1;
        }
        (robot, written, max_lead)
    }

    #[test]
    fn a_robot_clock_five_percent_off_either_way_is_fed_one_setpoint_per_cycle() {
        for rate in [0.95, 0.97, 1.0, 1.04, 1.05] {
            let ticks = 60_000;
            let (robot, written, max_lead) = run(rate, ticks, None);
            // Beyond the start-up (the grid fills the lead first), no cycle without a setpoint,
            // and nothing piles up: the lead stays bounded.
            assert!(robot.misses <= 2, "rate {rate}: {} misses", robot.misses);
            assert!(max_lead <= PACING.lead + 2, "rate {rate}: lead {max_lead}");
            let expected = (ticks as f64 * rate) as u64;
            assert!(robot.consumed.abs_diff(expected) <= 2, "rate {rate}");
            assert!(written - robot.consumed <= PACING.lead + 2);
        }
    }

    #[test]
    fn a_stall_of_the_daemon_shorter_than_the_lead_costs_the_robot_nothing() {
        let (robot, _, _) = run(1.03, 20_000, Some((10_000, 3)));
        assert!(robot.misses <= 2, "{}", robot.misses);
        // A longer stall starves the robot for the rest of it, then the lead is rebuilt.
        let (robot, written, _) = run(1.03, 20_000, Some((10_000, 15)));
        assert!(robot.misses >= 15 - PACING.lead - 1);
        assert!(written - robot.consumed <= PACING.lead + 2);
    }

    #[test]
    fn without_consumption_the_grid_paces_one_per_tick_plus_the_lost_periods() {
        let mut pacer = Pacer::new(PACING);
        assert_eq!(pacer.due(0, 0, 0, None).count, 1);
        assert_eq!(pacer.due(1, 0, 1, Some(0)).count, 1);
        let d = pacer.due(5, 3, 2, None);
        assert_eq!((d.count, d.paced), (4, false));
        // At most 2 × 4 + 8 = 16 ahead of the (absent) consumption.
        assert_eq!(pacer.due(6, 40, 6, None).count, 10, "bounded by max_ahead");
        let wide = Pacing {
            max_ahead: 1000,
            ..PACING
        };
        assert_eq!(
            Pacer::new(wide).due(6, 40, 6, None).count,
            32,
            "bounded by the history"
        );
    }

    #[test]
    fn an_arm_that_stalls_is_not_buried_but_kept_alive_one_setpoint_per_stall_bound() {
        let mut pacer = Pacer::new(PACING);
        let mut written = 0;
        let mut per_tick = Vec::new();
        for t in 0..100 {
            let d = pacer.due(t, 0, written, Some(0));
            written += d.count;
            per_tick.push(d.count);
        }
        assert_eq!(per_tick[..16], [1; 16], "the grid up to max_ahead");
        // Then one every stall_ticks (8).
        let keepalives: Vec<usize> = (16..100).filter(|&t| per_tick[t] == 1).collect();
        assert_eq!(keepalives[..3], [16, 24, 32]);
        assert_eq!(written, 16 + keepalives.len() as u64);
    }

    #[test]
    fn an_arm_that_stops_consuming_falls_back_to_the_grid_after_the_stall_bound() {
        let mut pacer = Pacer::new(PACING);
        let d = pacer.due(100, 0, 10, Some(8));
        assert_eq!((d.count, d.paced), (2, true));
        for t in 101..=108 {
            assert!(pacer.due(t, 0, 12, Some(8)).paced, "tick {t}");
        }
        let d = pacer.due(109, 0, 12, Some(8));
        assert_eq!((d.count, d.paced), (1, false));
        // Consumption resumes: paced again.
        let d = pacer.due(110, 0, 13, Some(11));
        assert_eq!((d.count, d.paced), (2, true));
    }

    #[test]
    fn a_consumed_count_of_another_stream_is_not_a_pace() {
        let mut pacer = Pacer::new(PACING);
        // The arm still reports the previous daemon's numbering (far beyond this stream's).
        let d = pacer.due(0, 0, 3, Some(50_000));
        assert_eq!((d.count, d.paced), (1, false));
    }
}
