//! What the tests share: the default demonstration's planned fling, fake arm states made from
//! it, and the bag's metrics over a set of frames.
#![allow(dead_code, clippy::unwrap_used)]

use std::sync::OnceLock;
use std::time::Instant;

use bilbo_config::{BilboConfig, Method};
use bilbo_demonstration::{SyntheticFling, synthetic_fling};
use bilbo_metrics::{BagProfile, MetricsConfig, compute_metrics};
use bilbo_shm_types::{Arm, ArmBackend, ArmMode, ArmState, Joints, RobotModelCode, WIRE_VERSION};

/// Both arms' joint positions at one 1 kHz sample.
pub type Pair = (Joints, Joints);

/// The embedded default configuration.
pub fn config() -> &'static BilboConfig {
    static CONFIG: OnceLock<BilboConfig> = OnceLock::new();
    CONFIG.get_or_init(|| bilbo_config::defaults().unwrap())
}

/// The default synthetic demonstration (`bilboctl demo`'s) planned for both arms with
/// Opt-DMP and the default configuration: the fling as the arms would execute it (1 kHz).
/// Planned once per test binary.
pub fn planned_fling() -> &'static [Pair] {
    static PLAN: OnceLock<Vec<Pair>> = OnceLock::new();
    PLAN.get_or_init(|| {
        let config = config();
        let t = Instant::now();
        let recording = synthetic_fling(&SyntheticFling::default()).unwrap();
        let demos = bilbo_motion_planning::from_recording::joint_demos_from_recording(
            &recording,
            config,
            Instant::now(),
        )
        .expect("the default synthetic demonstration passes both arms' path IK");
        let (l, r) =
            bilbo_motion_planning::plan_bimanual(&demos.left, &demos.right, Method::Opt, config)
                .expect("Opt-DMP plans both arms");
        eprintln!(
            "planned the Opt-DMP fling: {} samples in {:.1} s",
            l.trajectory.len(),
            t.elapsed().as_secs_f64()
        );
        l.trajectory
            .positions
            .iter()
            .copied()
            .zip(r.trajectory.positions.iter().copied())
            .collect()
    })
}

/// The wire code of the configured robot model of `arm`.
pub fn model(arm: Arm) -> RobotModelCode {
    let robot = match arm {
        Arm::Left => config().arms.left.robot,
        Arm::Right => config().arms.right.robot,
    };
    match robot {
        bilbo_config::RobotModel::Fer => RobotModelCode::Fer,
        bilbo_config::RobotModel::Fr3 => RobotModelCode::Fr3,
        bilbo_config::RobotModel::Fr3_2025 => RobotModelCode::Fr3_2025,
    }
}

/// A valid simulated arm state: `q` measured at `t_ns`, `dq` the backward difference from
/// `previous` over `dt_s`; moving when it moved.
pub fn arm_state(
    arm: Arm,
    seq: u64,
    t_ns: u64,
    q: Joints,
    previous: Joints,
    dt_s: f64,
) -> ArmState {
    let mut dq = [0.0; 7];
    for j in 0..7 {
        dq[j] = (q[j] - previous[j]) / dt_s;
    }
    let moving = dq.iter().any(|v| *v != 0.0);
    ArmState {
        version: WIRE_VERSION,
        arm: arm.code(),
        mode: if moving {
            ArmMode::Moving
        } else {
            ArmMode::Idle
        }
        .code(),
        robot_model: model(arm).code(),
        backend: ArmBackend::Sim.code(),
        seq,
        t_ns,
        last_setpoint_seq: seq,
        error_flags: 0,
        q,
        dq,
        q_commanded: q,
    }
}

/// Median area ratio, volume ratio and elongation of single-frame metrics (bag A's profile,
/// the default BILBO-compatible pipeline); an undefined value counts as 0 (not open).
pub fn median_metrics(frames: &[Vec<[f64; 3]>], bag: &str) -> (f64, f64, f64) {
    let profile = BagProfile::builtin(bag).unwrap();
    let cfg = MetricsConfig::default();
    let (mut a, mut v, mut e) = (Vec::new(), Vec::new(), Vec::new());
    for points in frames {
        let m = compute_metrics(points, profile, &cfg).unwrap();
        a.push(m.area_ratio.unwrap_or(0.0));
        v.push(m.volume_ratio.unwrap_or(0.0));
        e.push(m.elongation.unwrap_or(0.0));
    }
    (median(&mut a), median(&mut v), median(&mut e))
}

pub fn median(v: &mut [f64]) -> f64 {
    assert!(!v.is_empty(), "median of nothing");
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}
