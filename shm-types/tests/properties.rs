//! Whatever bytes a peer writes, validation answers without panicking, and what it accepts
//! meets the documented invariants; well-formed values are always accepted.
// Helpers outside #[test] fns unwrap too: a failed set-up is a failed test.
#![allow(clippy::unwrap_used)]

use bilbo_shm_types::bounds::{MAX_ABS_DDQ, MAX_ABS_DQ, MAX_ABS_Q};
use bilbo_shm_types::*;
use proptest::prelude::*;

/// Any f64, with NaN, ±∞, huge and tiny values well represented.
fn any_f64() -> impl Strategy<Value = f64> + Clone {
    prop_oneof![
        proptest::num::f64::ANY,
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(f64::NEG_INFINITY),
        -10.0..10.0f64,
    ]
}

fn joints(s: impl Strategy<Value = f64> + Clone) -> impl Strategy<Value = Joints> {
    proptest::array::uniform7(s)
}

fn small_u8() -> impl Strategy<Value = u8> {
    prop_oneof![0u8..8, any::<u8>()]
}

prop_compose! {
    fn any_setpoint()(version in prop_oneof![Just(1u32), any::<u32>()], sample in prop_oneof![0u32..3, any::<u32>()],
        seq in prop_oneof![0u64..3, any::<u64>()], t_ns in any::<u64>(), plan_id in prop_oneof![0u64..2, any::<u64>()],
        q in joints(any_f64()), dq in joints(any_f64()), ddq in joints(any_f64())) -> JointSetpoint {
        JointSetpoint { version, sample, seq, t_ns, plan_id, q, dq, ddq, q_history: [q; 32], plan_history: [plan_id; 32], sample_history: [sample; 32] }
    }
}

prop_compose! {
    fn any_arm_state()(arm in small_u8(), mode in small_u8(), robot_model in small_u8(), backend in small_u8(),
        seq in prop_oneof![0u64..3, any::<u64>()], flags in prop_oneof![Just(0u64), 0u64..(1 << 41), any::<u64>()],
        q in joints(any_f64()), dq in joints(any_f64()), qc in joints(any_f64())) -> ArmState {
        ArmState { version: 1, arm, mode, robot_model, backend, seq, t_ns: 0, last_setpoint_seq: 0,
            error_flags: flags, q, dq, q_commanded: qc }
    }
}

fn in_bounds(v: &Joints, bound: f64) -> bool {
    v.iter().all(|x| x.is_finite() && x.abs() <= bound)
}

proptest! {
    #[test]
    fn accepted_setpoints_are_finite_and_in_range(sp in any_setpoint()) {
        if sp.validate().is_ok() {
            prop_assert_eq!(sp.version, WIRE_VERSION);
            if sp.is_unset() {
                prop_assert_eq!(sp, JointSetpoint::UNSET);
            } else {
                prop_assert!(in_bounds(&sp.q, MAX_ABS_Q));
                prop_assert!(in_bounds(&sp.dq, MAX_ABS_DQ));
                prop_assert!(in_bounds(&sp.ddq, MAX_ABS_DDQ));
                prop_assert!((sp.sample as usize) < MAX_TRAJECTORY_SAMPLES);
            }
        }
    }

    #[test]
    fn well_formed_setpoints_are_accepted(seq in 1u64.., plan_id in 1u64.., sample in 0u32..30_000,
        q in joints(-MAX_ABS_Q..MAX_ABS_Q), dq in joints(-10.0..10.0f64), ddq in joints(-100.0..100.0f64)) {
        let sp = JointSetpoint { version: WIRE_VERSION, sample, seq, t_ns: 0, plan_id, q, dq, ddq, q_history: [q; 32], plan_history: [plan_id; 32], sample_history: [sample; 32] };
        prop_assert_eq!(sp.validate(), Ok(()));
    }

    #[test]
    fn accepted_arm_states_have_known_codes_and_consistent_errors(s in any_arm_state()) {
        if s.validate().is_ok() && !s.is_unset() {
            let mode = s.mode().unwrap();
            let errors = s.errors().unwrap();
            prop_assert!(s.arm().is_ok());
            prop_assert!(RobotModelCode::from_code(s.robot_model).is_some());
            prop_assert!(ArmBackend::from_code(s.backend).is_some());
            prop_assert_eq!(errors.bits() & !ArmErrorFlags::KNOWN_BITS, 0);
            prop_assert!(mode != ArmMode::Error || !errors.is_empty());
            prop_assert!(mode != ArmMode::Moving || errors.is_empty());
            prop_assert!(in_bounds(&s.q, MAX_ABS_Q) && in_bounds(&s.q_commanded, MAX_ABS_Q));
        }
    }

    #[test]
    fn accepted_metrics_never_confuse_nan_with_a_value(
        validity in prop_oneof![0u32..(1 << 12), any::<u32>()],
        values in proptest::array::uniform10(any_f64()),
        open in small_u8(), refine in small_u8(),
        n in proptest::array::uniform5(0u32..100),
    ) {
        let mut m = BagMetricsMsg { validity, open, refine, mode: 1,
            n_in: n[0], n_valid: n[1], n_filtered: n[2], n_rim: n[3], hull2d_nverts: n[4],
            ..BagMetricsMsg::default() };
        for (metric, v) in Metric::ALL.iter().zip(values) {
            // Write the raw value without touching the validity bits.
            let bits = m.validity;
            m.set(*metric, Some(v));
            m.validity = bits;
        }
        if m.validate().is_ok() {
            for metric in Metric::ALL {
                let raw = m.raw(metric);
                match m.get(metric) {
                    Some(v) => {
                        let (lo, hi) = metric.range();
                        prop_assert!(v.is_finite() && v >= lo && v <= hi);
                    }
                    None => prop_assert!(raw.is_nan()),
                }
            }
            prop_assert!(m.open <= 1 && m.refine <= 1);
            prop_assert!(m.refine() != Some(true) || m.open() == Some(true));
            prop_assert!(m.n_valid <= m.n_in && m.n_rim <= m.n_filtered && m.hull2d_nverts <= m.n_rim);
        }
    }

    #[test]
    fn well_formed_metrics_are_accepted(
        values in proptest::array::uniform10(prop_oneof![Just(None), (0.0..50.0f64).prop_map(Some)]),
        open in proptest::option::of(any::<bool>()),
    ) {
        let mut m = BagMetricsMsg { mode: 2, n_in: 10, n_valid: 9, n_filtered: 8, n_rim: 5, hull2d_nverts: 4,
            ..BagMetricsMsg::default() };
        for (metric, v) in Metric::ALL.iter().zip(values) {
            m.set(*metric, v);
        }
        m.set_open(open);
        m.set_refine(open.map(|o| o && values[4].is_some()));
        prop_assert_eq!(m.validate(), Ok(()));
        for (metric, v) in Metric::ALL.iter().zip(values) {
            prop_assert_eq!(m.get(*metric), v);
        }
        prop_assert_eq!(m.open(), open);
    }

    #[test]
    fn accepted_text_is_utf8_within_capacity(len in prop_oneof![0u32..40, any::<u32>()],
        bytes in prop_oneof![
            proptest::collection::vec(any::<u8>(), 32),
            "[a-zé]{0,10}".prop_map(|s| { let mut b = s.into_bytes(); b.resize(32, 0); b }),
        ]) {
        let mut t = Name::empty();
        t.len = len;
        t.bytes.copy_from_slice(&bytes);
        let at = Field::new("T", "name");
        if t.validate(at).is_ok() {
            prop_assert!(len as usize <= 32);
            let s = t.as_str().unwrap();
            prop_assert_eq!(s.len(), len as usize);
            prop_assert!(t.bytes[len as usize..].iter().all(|&b| b == 0));
        }
    }

    #[test]
    fn any_str_that_fits_round_trips_through_a_text_field(s in "\\PC{0,80}") {
        match Text::new(&s) {
            Ok(t) => {
                prop_assert_eq!(t.as_str(), Some(s.as_str()));
                prop_assert!(t.validate(Field::new("T", "text")).is_ok());
            }
            Err(_) => prop_assert!(s.len() > TEXT_CAPACITY_FOR_TEST),
        }
        let (t, cut) = Name::new_truncated(&s);
        prop_assert!(t.validate(Field::new("T", "name")).is_ok());
        prop_assert_eq!(cut, s.len() > 32);
        prop_assert!(s.starts_with(t.as_str().unwrap()));
    }

    #[test]
    fn every_code_byte_decodes_to_its_variant_or_an_error(c in any::<u8>()) {
        macro_rules! check { ($($ty:ty),*) => { $(
            match <$ty>::from_code(c) {
                Some(v) => { prop_assert_eq!(v.code(), c); prop_assert!(<$ty>::ALL.contains(&v)); }
                None => { prop_assert!(<$ty>::ALL.iter().all(|v| v.code() != c)); prop_assert!(<$ty>::try_from(c).is_err()); }
            }
        )* } }
        check!(Arm, RobotModelCode, ArmBackend, ArmMode, PlanKind, MethodCode, PlanStatus, MetricsModeCode,
            MarkerSource, CommandCode, InitialState, EpisodeMode, EpisodeStage, EpisodePhase, ReplyStatus,
            EventKind, ProcessKind, HealthStatus);
        prop_assert!(Arm::from_code(0).is_none(), "code 0 is never assigned");
    }
}

const TEXT_CAPACITY_FOR_TEST: usize = bilbo_shm_types::text::TEXT_CAPACITY;
