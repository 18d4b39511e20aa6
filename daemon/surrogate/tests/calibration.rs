//! Property 6 of the surrogate (calibration), on real plans: the default synthetic
//! demonstration (`bilboctl demo`'s), planned for both arms with the default configuration and
//! executed (FK of the planned 1 kHz joint trajectories of both arms) into surrogate bags, in the
//! paper's experiment 1 protocol (fling until area ≥ 60 % and volume ≥ 70 % of the bag's
//! demonstration maxima, at most 10 flings, measured through `compute_metrics` on the markers).
//!
//! Opt-DMP opens a hard-state bag A in a few flings; the same Opt-DMP path executed 4x slower
//! rarely does; tau-DMP and TC-DMP, which slow the whole motion down to meet the limits, do not
//! open bag A. This is a property **built into the surrogate by its calibration** (the
//! intensity references and the stiffnesses were chosen for it), not evidence about real bags.
//! Run with `--nocapture` for the figures.
#![allow(clippy::unwrap_used)]

mod common;

use std::sync::OnceLock;
use std::time::Instant;

use bilbo_config::Method;
use bilbo_demonstration::{SyntheticFling, synthetic_fling};
use bilbo_metrics::BagProfile;
use bilbo_surrogate::{
    InitialState, SurrogateBag, default_params, gripper_distance_m, tcp_positions_world,
};
use common::{Grippers, feed, hold, measure, min_jerk};

/// The executed TCP paths of the default demonstration's plans (1 kHz).
struct Plans {
    opt: Vec<Grippers>,
    tau: Vec<Grippers>,
    tc: Vec<Grippers>,
}

/// Plans once per test binary: the demonstration → both arms' joint demos → each method.
fn plans() -> &'static Plans {
    static PLANS: OnceLock<Plans> = OnceLock::new();
    PLANS.get_or_init(|| {
        let config = bilbo_config::defaults().unwrap();
        let frames = config.demonstration.frames.resolve().unwrap();
        let recording = synthetic_fling(&SyntheticFling::default()).unwrap();
        let demos = bilbo_motion_planning::from_recording::joint_demos_from_recording(
            &recording,
            &config,
            Instant::now(),
        )
        .expect("the default synthetic demonstration must pass both arms' path IK");
        let path = |method: Method| -> Vec<Grippers> {
            let t = Instant::now();
            let (l, r) =
                bilbo_motion_planning::plan_bimanual(&demos.left, &demos.right, method, &config)
                    .unwrap_or_else(|e| panic!("{method:?} must plan both arms: {e}"));
            assert_eq!(l.trajectory.len(), r.trajectory.len());
            eprintln!(
                "{}: {:.3} s ({} samples), planned in {:.2} s",
                method.name(),
                l.report.duration_s,
                l.trajectory.len(),
                t.elapsed().as_secs_f64()
            );
            l.trajectory
                .positions
                .iter()
                .zip(&r.trajectory.positions)
                .map(|(ql, qr)| tcp_positions_world(ql, qr, &frames))
                .collect()
        };
        Plans {
            opt: path(Method::Opt),
            tau: path(Method::Tau),
            tc: path(Method::Tc),
        }
    })
}

/// One dynamic-only episode (the paper's experiment 1): rest, fling, settle 1.5 s, measure
/// (median of 12 single-frame metrics at 120 Hz); if not open, back to the start slowly (a 4 s
/// minimum-jerk move, quasi-static) and fling again, at most `max_flings`. Returns the flings it
/// took to open, if it opened, and the (area, volume) ratios after each fling.
fn flings_to_open(
    bag_name: &str,
    initial: InitialState,
    seed: u64,
    fling: &[Grippers],
    dt: f64,
    max_flings: u32,
) -> (Option<u32>, Vec<(f64, f64)>) {
    let params = default_params(bag_name).unwrap();
    let profile = BagProfile::builtin(bag_name).unwrap();
    let mut bag = SurrogateBag::new(&params, initial, seed).unwrap();
    let start = fling[0];
    let end = *fling.last().unwrap();
    let mut t = hold(&mut bag, 0.0, start, 1.0);
    let mut trace = Vec::new();
    for n in 1..=max_flings {
        t = feed(&mut bag, t + dt, fling, dt);
        t = hold(&mut bag, t, end, 1.5);
        assert_eq!(bag.state().flings, n, "every execution is one fling");
        let (area, volume, _, t1) = measure(&mut bag, profile, t, 12);
        trace.push((area, volume));
        if area >= 0.6 && volume >= 0.7 {
            return (Some(n), trace);
        }
        t = feed(&mut bag, t1 + 1e-3, &min_jerk(end, start, 4.0), 1e-3);
        t = hold(&mut bag, t, start, 0.5);
    }
    (None, trace)
}

/// Over 20 seeds: how many episodes opened within 10 flings, and the flings each took.
struct Outcome {
    opened: usize,
    flings: Vec<u32>,
}

impl Outcome {
    fn within(&self, n: u32) -> usize {
        self.flings.iter().filter(|&&f| f <= n).count()
    }
}

const SEEDS: u64 = 20;

fn over_seeds(
    bag: &str,
    initial: InitialState,
    fling: &[Grippers],
    dt: f64,
    label: &str,
) -> Outcome {
    let mut flings = Vec::new();
    let mut last = Vec::new();
    for seed in 0..SEEDS {
        let (n, trace) = flings_to_open(bag, initial, seed, fling, dt, 10);
        if let Some(n) = n {
            flings.push(n);
        }
        last.push(*trace.last().unwrap());
    }
    flings.sort_unstable();
    let mean = |f: fn(&(f64, f64)) -> f64| last.iter().map(f).sum::<f64>() / last.len() as f64;
    eprintln!(
        "{label:>8} | bag {bag} {initial:?} | opened {}/{SEEDS} within 10 flings | flings {flings:?} \
         | mean final area {:.2}, volume {:.2}",
        flings.len(),
        mean(|x| x.0),
        mean(|x| x.1),
    );
    Outcome {
        opened: flings.len(),
        flings,
    }
}

/// The rim's peak speed (m/s) and acceleration (m/s²) of an executed path, as the bag sees it.
fn rim_peaks(path: &[Grippers], dt: f64) -> (f64, f64) {
    let params = default_params("A").unwrap();
    let mut bag = SurrogateBag::new(&params, InitialState::Hard, 0).unwrap();
    let t = hold(&mut bag, 0.0, path[0], 0.5);
    let t = feed(&mut bag, t + dt, path, dt);
    hold(&mut bag, t, *path.last().unwrap(), 1.0);
    let f = bag.state().last_fling.expect("a fling");
    eprintln!(
        "rim peaks: {:.2} m/s, {:.1} m/s², raw intensity {:.3}",
        f.motion.peak_speed_m_s, f.motion.peak_acceleration_m_s2, f.raw_intensity
    );
    (f.motion.peak_speed_m_s, f.motion.peak_acceleration_m_s2)
}

#[test]
fn the_default_synthetic_demonstration_plans_for_both_arms() {
    // plans() fails the test if the path IK or a method fails for either arm.
    let p = plans();
    // Opt-DMP keeps the demonstration's 5 s; the tau-scaling methods must slow down.
    assert_eq!(p.opt.len(), 5001);
    assert!(p.tau.len() > 2 * p.opt.len() && p.tc.len() > p.opt.len());
    // The grippers start at bag A's gripper distance (0.36 m) and end near the demonstration's
    // 88 % of it. In between, the constrained DMPs distort the path (Opt-DMP by centimetres:
    // it keeps the joints' timing, not the Cartesian path); beyond the bag's range the surrogate
    // holds the rim at the range's end and flags it.
    for (name, path) in [("opt", &p.opt), ("tau", &p.tau), ("tc", &p.tc)] {
        let d: Vec<f64> = path
            .iter()
            .map(|(l, r)| gripper_distance_m(*l, *r))
            .collect();
        let (min, max) = (
            d.iter().copied().fold(1.0, f64::min),
            d.iter().copied().fold(0.0, f64::max),
        );
        let (first, last) = (d[0], d[d.len() - 1]);
        eprintln!(
            "{name}: gripper distance {first:.4} → {last:.4} m, {min:.4}..{max:.4} m on the way"
        );
        assert!((first - 0.36).abs() < 1e-3, "{name}: {first}");
        assert!((last - 0.88 * 0.36).abs() < 0.01, "{name}: {last}");
    }
    let (v_opt, a_opt) = rim_peaks(&p.opt, 1e-3);
    let (v_slow, a_slow) = rim_peaks(&p.opt, 4e-3);
    let (v_tau, _) = rim_peaks(&p.tau, 1e-3);
    let (v_tc, _) = rim_peaks(&p.tc, 1e-3);
    // The executed 4x slower path: a quarter of the speed, a sixteenth of the acceleration.
    assert!((v_slow / v_opt - 0.25).abs() < 0.01 && (a_slow / a_opt - 1.0 / 16.0).abs() < 0.01);
    // Opt-DMP's rim is much faster than the re-timing methods': 1.89 m/s against tau-DMP's
    // 0.74 and TC-DMP's 0.97 (TC-DMP bounds jerk along its rollout, which keeps its plan
    // shorter than tau-DMP's, hence the smaller factor for it).
    assert!(
        v_opt > 2.0 * v_tau && v_opt > 1.8 * v_tc,
        "{v_opt} {v_tau} {v_tc}"
    );
}

#[test]
fn a_hard_bag_a_opens_in_a_few_opt_dmp_flings_and_rarely_when_4x_slower() {
    let p = plans();
    let opt = over_seeds("A", InitialState::Hard, &p.opt, 1e-3, "opt");
    let slow = over_seeds("A", InitialState::Hard, &p.opt, 4e-3, "opt x4");
    // "A few": the paper's Opt-DMP needed 2–6 actions.
    assert_eq!(opt.opened, SEEDS as usize);
    assert!(opt.within(6) >= 18, "{:?}", opt.flings);
    assert!(slow.opened <= 2, "{:?}", slow.flings);
}

#[test]
fn the_tau_scaling_methods_do_not_open_a_hard_bag_a() {
    let p = plans();
    let opt = over_seeds("A", InitialState::Hard, &p.opt, 1e-3, "opt");
    let tau = over_seeds("A", InitialState::Hard, &p.tau, 1e-3, "tau");
    let tc = over_seeds("A", InitialState::Hard, &p.tc, 1e-3, "tc");
    assert!(
        tau.opened <= 2 && tc.opened <= 2,
        "{:?} {:?}",
        tau.flings,
        tc.flings
    );
    assert!(tau.opened < opt.opened && tc.opened < opt.opened);
}

/// The rest of the paper's experiment 1 pattern, built in by the per-bag stiffnesses: Opt-DMP
/// opens bags B and C from both states; tau-DMP opens only bag C from the easy state (the
/// drawstring rim keeps what each weak fling gains); stiff bag B needs more flings from the
/// hard state than bag A; bags D and E (BILBO's experiment) open with Opt-DMP too.
#[test]
fn the_paper_s_experiment_1_pattern_on_the_other_bags() {
    let p = plans();
    let a = over_seeds("A", InitialState::Hard, &p.opt, 1e-3, "opt");
    for bag in ["B", "C"] {
        for initial in [InitialState::Easy, InitialState::Hard] {
            let opt = over_seeds(bag, initial, &p.opt, 1e-3, "opt");
            assert_eq!(opt.opened, SEEDS as usize, "opt {bag} {initial:?}");
            let tau = over_seeds(bag, initial, &p.tau, 1e-3, "tau");
            if (bag, initial) == ("C", InitialState::Easy) {
                assert!(tau.opened >= 15, "tau C easy: {:?}", tau.flings);
            } else {
                assert!(tau.opened <= 5, "tau {bag} {initial:?}: {:?}", tau.flings);
            }
            if (bag, initial) == ("B", InitialState::Hard) {
                let mean =
                    |o: &Outcome| o.flings.iter().sum::<u32>() as f64 / o.flings.len() as f64;
                assert!(
                    mean(&opt) >= mean(&a) + 0.5,
                    "{:?} vs {:?}",
                    opt.flings,
                    a.flings
                );
            }
        }
    }
    for bag in ["D", "E"] {
        let opt = over_seeds(bag, InitialState::Hard, &p.opt, 1e-3, "opt");
        assert_eq!(opt.opened, SEEDS as usize, "opt {bag}");
    }
}

/// The bag reads the same gripper distance as the planner's refinement moves and the control
/// (`bilbo_motion_planning::moves::gripper_distance_m`) for the same joint positions.
#[test]
fn the_gripper_distance_agrees_with_the_planner_s() {
    let config = bilbo_config::defaults().unwrap();
    let frames = config.demonstration.frames.resolve().unwrap();
    let ready = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];
    let bent = [0.3, -0.5, 0.2, -2.0, 0.1, 1.8, 0.5];
    for (ql, qr) in [(ready, ready), (ready, bent), (bent, ready)] {
        let (l, r) = tcp_positions_world(&ql, &qr, &frames);
        let ours = gripper_distance_m(l, r);
        let planner = bilbo_motion_planning::moves::gripper_distance_m(&ql, &qr, &config).unwrap();
        assert!((ours - planner).abs() < 1e-12, "{ours} vs {planner}");
    }
}
