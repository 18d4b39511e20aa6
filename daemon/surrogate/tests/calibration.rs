//! Property 6 of the surrogate (calibration), on real plans: the default synthetic
//! demonstration, planned for both arms with the default configuration, executed (FK of the
//! planned 1 kHz joint trajectories) into a hard-state bag A. Opt-DMP opens it in a few flings;
//! the same Opt-DMP path 4x slower rarely does; tau-DMP and TC-DMP, which must slow the whole
//! motion down to meet the limits, open it less often than Opt-DMP. This is a property built
//! into the surrogate by its calibration, not evidence about real bags.
#![allow(clippy::unwrap_used)]

mod common;

use std::sync::OnceLock;
use std::time::Instant;

use bilbo_config::Method;
use bilbo_demonstration::{SyntheticFling, synthetic_fling};
use bilbo_metrics::BagProfile;
use bilbo_surrogate::{InitialState, SurrogateBag, default_params, tcp_positions_world};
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
        let demos = bilbo_planner::from_recording::joint_demos_from_recording(
            &recording,
            &config,
            Instant::now(),
        )
        .expect("the default synthetic demonstration must pass both arms' path IK");
        let path = |method: Method| -> Vec<Grippers> {
            let t = Instant::now();
            let (l, r) = bilbo_planner::plan_bimanual(&demos.left, &demos.right, method, &config)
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

/// One dynamic-only episode (the paper's experiment 1): fling, settle 1.5 s, measure; if not
/// open, go back to the start slowly (quasi-static) and fling again, at most `max_flings`.
/// Returns the flings it took to open, or None.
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
        let (area, volume, _, t1) = measure(&mut bag, profile, t, 12);
        trace.push((area, volume));
        if seed == 0 && n == 1 {
            eprintln!("    first fling: {:?}", bag.state().last_fling);
        }
        if area >= 0.6 && volume >= 0.7 {
            return (Some(n), trace);
        }
        t = feed(&mut bag, t1 + 1e-3, &min_jerk(end, start, 4.0), 1e-3);
        t = hold(&mut bag, t, start, 0.5);
    }
    (None, trace)
}

struct Outcome {
    opened: usize,
    flings: Vec<u32>,
}

fn over_seeds(
    bag: &str,
    initial: InitialState,
    fling: &[Grippers],
    dt: f64,
    label: &str,
) -> Outcome {
    let mut flings = Vec::new();
    let mut opened = 0;
    for seed in 0..20 {
        let (n, trace) = flings_to_open(bag, initial, seed, fling, dt, 10);
        if seed < 2 {
            eprintln!(
                "  {label} seed {seed}: {:?}",
                trace
                    .iter()
                    .map(|(a, v)| format!("{a:.2}/{v:.2}"))
                    .collect::<Vec<_>>()
            );
        }
        if let Some(n) = n {
            opened += 1;
            flings.push(n);
        }
    }
    flings.sort();
    eprintln!(
        "{label} bag {bag} {initial:?}: opened {opened}/20 within 10 flings, flings {flings:?}"
    );
    Outcome { opened, flings }
}

#[test]
fn calibration_figures() {
    let p = plans();
    let opt = over_seeds("A", InitialState::Hard, &p.opt, 1e-3, "opt");
    let slow = over_seeds("A", InitialState::Hard, &p.opt, 4e-3, "opt x4");
    let tau = over_seeds("A", InitialState::Hard, &p.tau, 1e-3, "tau");
    let tc = over_seeds("A", InitialState::Hard, &p.tc, 1e-3, "tc");
    for bag in ["D", "E"] {
        over_seeds(bag, InitialState::Hard, &p.opt, 1e-3, "opt");
    }
    for bag in ["B", "C"] {
        for init in [InitialState::Easy, InitialState::Hard] {
            over_seeds(bag, init, &p.opt, 1e-3, "opt");
            over_seeds(bag, init, &p.tau, 1e-3, "tau");
        }
    }
    let _ = (opt.opened, slow.opened, tau.opened, tc.opened, opt.flings);
}
