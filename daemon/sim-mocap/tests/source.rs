//! The whole source without processes ([`SimMocap`], simulated time): the default
//! demonstration's Opt-DMP fling, executed by fake arms whose states go in at 1 kHz, opens a
//! hard bag A as the markers' metrics show; a 4x slower execution opens it less; arms out of
//! phase give the same fling; every frame passes perception; an episode start brings a fresh
//! bag; stale arms degrade; garbage states never break it.
#![allow(clippy::unwrap_used)]

mod common;

use bilbo_metrics::{BagProfile, MetricsConfig};
use bilbo_perception::Perception;
use bilbo_shm_types::{
    Arm, ArmState, EpisodeEvent, EpisodeStage, EventKind, HealthStatus, MarkerSource, WIRE_VERSION,
};
use bilbo_sim_mocap::{
    BagSetup, EventOutcome, FrameClock, FrameOutcome, InitialState, STALE_ARM_STATE_NS, SimMocap,
    SimMocapError,
};
use bilbo_surrogate::{SurrogateBag, default_params};
use common::{Pair, arm_state, config, median_metrics, planned_fling};
use proptest::prelude::*;

const MS: u64 = 1_000_000;
/// Simulated CLOCK_MONOTONIC at the start (any; not 0, so nothing relies on it).
const T0: u64 = 50_000 * MS;

fn frames_config() -> bilbo_demonstration::Frames {
    config().demonstration.frames.resolve().unwrap()
}

fn source(bag: &str, initial: InitialState, seed: u64) -> SimMocap {
    let setup = BagSetup::new(bag, initial, seed).unwrap();
    SimMocap::new(setup, frames_config(), T0).unwrap()
}

/// Two fake arms, a reader at 1 kHz and a 120 Hz mocap, in simulated time.
struct Rig {
    sim: SimMocap,
    clock: FrameClock,
    now: u64,
    seq: u64,
    last: Option<Pair>,
    /// The right arm's loop runs this much after the left's.
    right_phase_ns: u64,
    /// The frames (points) published since the last `take`, with their stamps.
    frames: Vec<(u64, Vec<[f64; 3]>)>,
    perception: Perception,
    last_frame_number: u64,
}

impl Rig {
    fn new(sim: SimMocap) -> Rig {
        let bag = BagProfile::builtin(sim.setup().bag_name()).unwrap().clone();
        Rig {
            sim,
            clock: FrameClock::new(120.0, T0).unwrap(),
            now: T0,
            seq: 0,
            last: None,
            right_phase_ns: 0,
            frames: Vec::new(),
            perception: Perception::new(bag, MetricsConfig::default()).unwrap(),
            last_frame_number: 0,
        }
    }

    /// One millisecond: both arms measure `pair` (each in its own phase), the reader reads
    /// both, a frame is published when due. With `read_before_right`, this read comes before
    /// the right arm's write of this tick (it sees the right arm's previous state).
    fn tick_with(&mut self, pair: Pair, read_before_right: bool) {
        self.now += MS;
        self.seq += 1;
        let prev = self.last.unwrap_or(pair);
        let left = arm_state(Arm::Left, self.seq, self.now, pair.0, prev.0, 1e-3);
        let right_now = arm_state(
            Arm::Right,
            self.seq,
            self.now + self.right_phase_ns,
            pair.1,
            prev.1,
            1e-3,
        );
        let right = if read_before_right && self.seq > 1 {
            // What the right arm wrote a tick earlier (its seq and stamp too).
            let before = self.last.unwrap_or(pair);
            arm_state(
                Arm::Right,
                self.seq - 1,
                self.now - MS + self.right_phase_ns,
                before.1,
                before.1,
                1e-3,
            )
        } else {
            right_now
        };
        let read_at = self.now + self.right_phase_ns + 100_000;
        self.sim.arm_states(&left, &right, read_at);
        self.last = Some(pair);
        if let Some(capture) = self.clock.due(read_at) {
            match self.sim.frame(capture) {
                FrameOutcome::Frame(f) => {
                    f.validate().unwrap();
                    assert_eq!(f.source, MarkerSource::Sim.code());
                    assert_eq!(f.t_ns, capture);
                    assert_eq!(f.frame_number, self.last_frame_number + 1);
                    self.last_frame_number = f.frame_number;
                    // Perception takes every one of them, as it takes NatNet's.
                    self.perception.process(f).unwrap();
                    self.frames.push((capture, f.points().to_vec()));
                }
                FrameOutcome::Empty => assert_eq!(self.last_frame_number, 0),
                FrameOutcome::Rejected(e) => panic!("a surrogate frame was rejected: {e}"),
            }
        }
    }

    fn tick(&mut self, pair: Pair) {
        self.tick_with(pair, false);
    }

    fn hold(&mut self, pair: Pair, ms: u64) {
        for _ in 0..ms {
            self.tick(pair);
        }
    }

    /// The fling executed `slowdown` times slower (1: as planned): the same path, its time
    /// stretched, positions interpolated between the planned samples.
    fn fling(&mut self, path: &[Pair], slowdown: u64) {
        let ticks = (path.len() as u64 - 1) * slowdown;
        for i in 1..=ticks {
            let (k, frac) = (
                (i / slowdown) as usize,
                (i % slowdown) as f64 / slowdown as f64,
            );
            let (a, b) = (path[k], path[(k + 1).min(path.len() - 1)]);
            let mut p = a;
            for j in 0..7 {
                p.0[j] += frac * (b.0[j] - a.0[j]);
                p.1[j] += frac * (b.1[j] - a.1[j]);
            }
            self.tick(p);
        }
    }

    fn take_frames(&mut self) -> Vec<Vec<[f64; 3]>> {
        std::mem::take(&mut self.frames)
            .into_iter()
            .map(|(_, p)| p)
            .collect()
    }
}

/// Hold 1 s at the fling's start, measure, fling, hold 2 s (the fling's effect applies once
/// the motion has settled), measure. Returns the (area, volume) ratios before and after.
fn fling_once(rig: &mut Rig, slowdown: u64) -> ((f64, f64), (f64, f64)) {
    let path = planned_fling();
    let (start, end) = (path[0], *path.last().unwrap());
    rig.hold(start, 500);
    rig.take_frames();
    rig.hold(start, 500);
    let before = median_metrics(&rig.take_frames(), "A");
    rig.fling(path, slowdown);
    rig.hold(end, 1000);
    rig.take_frames();
    rig.hold(end, 1000);
    let after = median_metrics(&rig.take_frames(), "A");
    ((before.0, before.1), (after.0, after.1))
}

#[test]
fn a_planned_fling_executed_by_the_arms_opens_a_hard_bag() {
    let mut rig = Rig::new(source("A", InitialState::Hard, 7));
    assert_eq!(rig.sim.health(T0), HealthStatus::Starting);
    let (before, after) = fling_once(&mut rig, 1);
    let state = rig.sim.bag_state();
    eprintln!(
        "hard bag A, one Opt-DMP fling: area ratio {:.2} → {:.2}, volume ratio {:.2} → {:.2}; \
         {state:?}",
        before.0, after.0, before.1, after.1
    );
    assert_eq!(state.flings, 1, "the fling is one fling: {state:?}");
    assert!(
        after.0 > before.0 + 0.2 && after.1 > before.1 + 0.2,
        "{before:?} → {after:?}"
    );
    // Every frame was accepted by perception, none rejected; ~120 Hz.
    assert_eq!(rig.perception.rejected().total(), 0);
    let seconds = (rig.now - T0) as f64 * 1e-9;
    let rate = rig.perception.accepted() as f64 / seconds;
    assert!((rate - 120.0).abs() < 1.0, "{rate} Hz");
    assert_eq!(rig.sim.counts().frames_rejected, 0);
    assert_eq!(rig.sim.health(rig.now), HealthStatus::Ready);
    let l = rig.sim.arm_counts(Arm::Left);
    assert_eq!((l.accepted, l.rejected()), (rig.seq, 0));
}

#[test]
fn the_same_fling_executed_4x_slower_opens_the_bag_less() {
    let mut fast = Rig::new(source("A", InitialState::Hard, 7));
    let mut slow = Rig::new(source("A", InitialState::Hard, 7));
    let (_, fast_after) = fling_once(&mut fast, 1);
    let (_, slow_after) = fling_once(&mut slow, 4);
    let (f, s) = (fast.sim.bag_state(), slow.sim.bag_state());
    eprintln!(
        "openness after one fling: {:.3} at full speed, {:.3} 4x slower (area {:.2} vs {:.2})",
        f.openness, s.openness, fast_after.0, slow_after.0
    );
    let (fi, si) = (
        f.last_fling.unwrap().raw_intensity,
        s.last_fling.unwrap().raw_intensity,
    );
    assert!(si < 0.1 * fi, "intensity {fi} vs {si}");
    assert!(s.openness < f.openness && slow_after.0 < fast_after.0);
}

#[test]
fn arms_out_of_phase_give_the_fling_its_intensity() {
    let path = planned_fling();
    let run = |phase_ns: u64, skew_reads: bool| {
        let mut rig = Rig::new(source("A", InitialState::Hard, 3));
        rig.right_phase_ns = phase_ns;
        rig.hold(path[0], 300);
        for (i, &p) in path.iter().enumerate() {
            // Now and then the read comes before the right arm's write of the tick.
            rig.tick_with(p, skew_reads && (i * 7919) % 5 < 2);
        }
        rig.hold(*path.last().unwrap(), 1000);
        rig.sim.bag_state().last_fling.unwrap()
    };
    let in_phase = run(0, false);
    let out_of_phase = run(400_000, true);
    eprintln!(
        "peaks in phase {:.3} m/s {:.2} m/s², out of phase {:.3} m/s {:.2} m/s²",
        in_phase.motion.peak_speed_m_s,
        in_phase.motion.peak_acceleration_m_s2,
        out_of_phase.motion.peak_speed_m_s,
        out_of_phase.motion.peak_acceleration_m_s2
    );
    let rel = |a: f64, b: f64| (a - b).abs() / b;
    assert!(
        rel(
            out_of_phase.motion.peak_speed_m_s,
            in_phase.motion.peak_speed_m_s
        ) < 0.01
    );
    // The acceleration too: a read that misses a state is bridged without a kink.
    assert!(
        rel(
            out_of_phase.motion.peak_acceleration_m_s2,
            in_phase.motion.peak_acceleration_m_s2
        ) < 0.01
    );
    assert!(rel(out_of_phase.raw_intensity, in_phase.raw_intensity) < 0.02);
}

fn episode_started(episode_id: u64, seq: u64, t_ns: u64) -> EpisodeEvent {
    EpisodeEvent {
        version: WIRE_VERSION,
        kind: EventKind::EpisodeStarted.code(),
        stage: EpisodeStage::Dynamic.code(),
        seq,
        t_ns,
        episode_id,
        ..EpisodeEvent::default()
    }
}

#[test]
fn an_episode_start_brings_a_fresh_bag_seeded_for_the_episode() {
    let mut rig = Rig::new(source("A", InitialState::Hard, 7));
    fling_once(&mut rig, 1);
    assert_eq!(rig.sim.bag_state().flings, 1);
    let opened = rig.sim.bag_state().openness;

    let start = episode_started(5, 1, rig.now);
    assert_eq!(
        rig.sim.episode_event(&start),
        EventOutcome::Reset {
            episode_id: 5,
            seed: 12
        }
    );
    let fresh = rig.sim.bag_state();
    let expected = SurrogateBag::new(&default_params("A").unwrap(), InitialState::Hard, 12)
        .unwrap()
        .state();
    assert_eq!(
        (fresh.flings, fresh.crumple, fresh.openness, fresh.extension),
        (0, expected.crumple, expected.openness, expected.extension)
    );
    assert!(fresh.openness < opened);
    assert_eq!(rig.sim.episode_id(), 5);
    // A duplicate delivery does not reset again; other events do nothing.
    assert_eq!(rig.sim.episode_event(&start), EventOutcome::Ignored);
    let mut action = start;
    action.kind = EventKind::ActionStarted.code();
    action.seq = 2;
    assert_eq!(rig.sim.episode_event(&action), EventOutcome::Ignored);
    // The fresh bag is held where the grippers are: frames continue at once, shut again.
    let end = *planned_fling().last().unwrap();
    rig.hold(end, 500);
    let shut = median_metrics(&rig.take_frames(), "A");
    assert!(shut.0 < 0.3, "{shut:?}");
    let mut bad = episode_started(6, 3, rig.now);
    bad.reserved = 1;
    assert!(matches!(
        rig.sim.episode_event(&bad),
        EventOutcome::Invalid(_)
    ));
    assert_eq!(rig.sim.episode_id(), 5);
    let c = rig.sim.counts();
    assert_eq!((c.resets, c.events_invalid), (1, 1));
}

#[test]
fn stale_arms_degrade_the_source_and_fresh_ones_restore_it() {
    let mut rig = Rig::new(source("B", InitialState::Easy, 1));
    let start = planned_fling()[0];
    rig.hold(start, 200);
    assert_eq!(rig.sim.health(rig.now), HealthStatus::Ready);
    // The arms stop reporting: frames keep coming (the bag stays where it was), degraded
    // after 100 ms.
    let silent_from = rig.now;
    let n = rig.frames.len();
    for _ in 0..300 {
        rig.now += MS;
        if let Some(c) = rig.clock.due(rig.now) {
            match rig.sim.frame(c) {
                FrameOutcome::Frame(f) => rig.last_frame_number = f.frame_number,
                other => panic!("{other:?}"),
            }
            rig.frames.push((c, Vec::new()));
        }
    }
    assert!(rig.frames.len() - n >= 35);
    assert_eq!(
        rig.sim.health(silent_from + STALE_ARM_STATE_NS),
        HealthStatus::Ready
    );
    assert_eq!(rig.sim.health(rig.now), HealthStatus::Degraded);
    rig.hold(start, 10);
    assert_eq!(rig.sim.health(rig.now), HealthStatus::Ready);
}

#[test]
fn a_bag_with_more_markers_than_a_frame_holds_is_refused_at_start() {
    let mut params = default_params("A").unwrap();
    params.markers.rim = 600;
    let setup = BagSetup::with_params(params, InitialState::Hard, 1).unwrap();
    let e = SimMocap::new(setup, frames_config(), T0).unwrap_err();
    assert_eq!(
        e,
        SimMocapError::TooManyMarkers {
            bag: "A".into(),
            markers: 615,
            capacity: 512
        }
    );
}

/// Any bytes a broken peer could leave in a blackboard, as an arm state.
fn any_state() -> impl Strategy<Value = ArmState> {
    (
        (0u32..3, 0u8..4, 0u8..6, 0u8..5, 0u8..4),
        (any::<u64>(), any::<u64>(), any::<u64>()),
        proptest::array::uniform7(prop_oneof![
            Just(f64::NAN),
            Just(f64::INFINITY),
            -10.0f64..10.0,
            any::<f64>()
        ]),
    )
        .prop_map(
            |((version, arm, mode, model, backend), (seq, t_ns, flags), q)| ArmState {
                version,
                arm,
                mode,
                robot_model: model,
                backend,
                seq,
                t_ns,
                last_setpoint_seq: 0,
                error_flags: flags % 4,
                q,
                dq: [0.0; 7],
                q_commanded: q,
            },
        )
        // Invalid whichever blackboard it is on (valid-looking garbage is a different test).
        .prop_filter("an invalid state", |s| s.validate().is_err())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Garbage in either blackboard, between good states: nothing panics, bad states are
    /// counted and never used, and every frame stays valid.
    #[test]
    fn garbage_arm_states_are_counted_and_never_break_the_source(
        garbage in proptest::collection::vec((any::<bool>(), any_state()), 1..60),
    ) {
        let mut sim = source("A", InitialState::Hard, 11);
        let mut clock = FrameClock::new(1000.0, T0).unwrap();
        let q = planned_fling()[0].0;
        let mut now = T0;
        let mut last_good: Option<u64> = None;
        let mut invalid = [0u64; 2];
        for (on_left, bad) in garbage {
            let seq = last_good.map_or(1, |s| s + 1);
            now += MS;
            let good_l = arm_state(Arm::Left, seq, now, q, q, 1e-3);
            let good_r = arm_state(Arm::Right, seq, now, q, q, 1e-3);
            let arm = if on_left { Arm::Left } else { Arm::Right };
            // Judged once per new seq on its blackboard (the last one there was good).
            if Some(bad.seq) != last_good {
                invalid[arm.index()] += 1;
            }
            let intake = if on_left {
                sim.arm_states(&bad, &good_r, now)
            } else {
                sim.arm_states(&good_l, &bad, now)
            };
            let verdict = if on_left { intake.left } else { intake.right };
            prop_assert!(matches!(
                verdict,
                bilbo_sim_mocap::Offer::Invalid(_) | bilbo_sim_mocap::Offer::Repeat
            ), "{:?}", verdict);
            // Whatever happened to the bad one, the good one was taken.
            let good = if on_left { intake.right } else { intake.left };
            prop_assert_eq!(good, bilbo_sim_mocap::Offer::New);
            if let Some(c) = clock.due(now) {
                match sim.frame(c) {
                    FrameOutcome::Frame(f) => prop_assert!(f.validate().is_ok()),
                    FrameOutcome::Empty => {}
                    FrameOutcome::Rejected(e) => prop_assert!(false, "rejected: {}", e),
                }
            }
            // The next good state follows the bad one on its blackboard.
            let seq = seq + 1;
            now += MS;
            let l = arm_state(Arm::Left, seq, now, q, q, 1e-3);
            let r = arm_state(Arm::Right, seq, now, q, q, 1e-3);
            let intake = sim.arm_states(&l, &r, now);
            prop_assert_eq!((intake.left, intake.right), (bilbo_sim_mocap::Offer::New, bilbo_sim_mocap::Offer::New));
            last_good = Some(seq);
        }
        for arm in Arm::BOTH {
            let c = sim.arm_counts(arm);
            prop_assert_eq!(c.invalid, invalid[arm.index()]);
            prop_assert_eq!(c.restarts, 0);
        }
        // The bag only ever saw good states: the grippers at the start pose, no motion.
        let state = sim.bag_state();
        prop_assert_eq!(state.flings + state.quasi_static_motions, 0);
        prop_assert_eq!(state.ignored_observations, 0);
    }
}
