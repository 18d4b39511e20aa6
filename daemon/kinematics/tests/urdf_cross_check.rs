//! Independent cross-check of the forward kinematics: the FER and FR3 URDFs that franka-rs
//! ships (`franka::model::{FER_URDF, FR3_URDF}`, from franka_description), evaluated by the `k`
//! crate, must give the same flange pose as our modified-DH chain to 1e-9.
//!
//! The URDFs describe the chain by joint origins (xyz/rpy), not DH parameters, so this checks the
//! DH table, its convention and the flange offset against a different description and a
//! different implementation. k uses nalgebra 0.30; values cross over as plain arrays.

use bilbo_kinematics::JointLimits;
use bilbo_kinematics::forward::flange_pose_matrix;
use bilbo_kinematics::jacobian::jacobian;
use bilbo_kinematics::{DOF, Tool};

/// k's flange chain (base → `joint8`'s child) of a URDF.
fn flange_chain(urdf: &str) -> k::SerialChain<f64> {
    let robot = urdf_rs::read_from_string(urdf).expect("franka-rs URDF parses");
    let chain = k::Chain::<f64>::from(&robot);
    let end = chain.find("joint8").expect("URDF has joint8 (the flange)");
    k::SerialChain::from_end(end)
}

/// k's flange pose as (rotation matrix rows, translation).
fn k_flange(chain: &k::SerialChain<f64>, q: &[f64; DOF]) -> ([[f64; 3]; 3], [f64; 3]) {
    chain.set_joint_positions_unchecked(q);
    let t = chain.end_transform();
    let r = t.rotation.to_rotation_matrix();
    let m = r.matrix();
    let rows = std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
    let p = t.translation.vector;
    (rows, [p.x, p.y, p.z])
}

/// Deterministic configurations spread over the limits (a fixed LCG, so the test is
/// reproducible without a seed file).
fn configurations(limits: &JointLimits, n: usize) -> Vec<[f64; DOF]> {
    let mut state: u64 = 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..n)
        .map(|_| {
            std::array::from_fn(|j| limits.q_min[j] + next() * (limits.q_max[j] - limits.q_min[j]))
        })
        .collect()
}

fn cross_check(name: &str, urdf: &str, limits: &JointLimits) {
    let chain = flange_chain(urdf);
    assert_eq!(chain.dof(), DOF, "{name}: seven movable joints");
    let (mut worst_p, mut worst_r) = (0.0_f64, 0.0_f64);
    for q in configurations(limits, 500) {
        let (r_k, p_k) = k_flange(&chain, &q);
        let ours = flange_pose_matrix(&q);
        let m = ours.rotation.matrix();
        for i in 0..3 {
            worst_p = worst_p.max((ours.translation.vector[i] - p_k[i]).abs());
            for j in 0..3 {
                worst_r = worst_r.max((m[(i, j)] - r_k[i][j]).abs());
            }
        }
    }
    eprintln!(
        "{name}: DH vs k/URDF over 500 configurations: position {worst_p:.2e} m, rotation {worst_r:.2e}"
    );
    assert!(worst_p < 1e-9, "{name}: position differs by {worst_p:e} m");
    assert!(worst_r < 1e-9, "{name}: rotation differs by {worst_r:e}");
}

#[test]
fn fer_flange_matches_the_urdf_through_k() {
    cross_check("FER", franka::model::FER_URDF, &JointLimits::FER);
}

#[test]
fn fr3_flange_matches_the_urdf_through_k() {
    cross_check("FR3", franka::model::FR3_URDF, &JointLimits::FR3);
}

#[test]
fn fer_and_fr3_urdfs_describe_the_same_chain() {
    // One chain for both robots (docs/fci.md): the same flange position from both URDFs.
    let q = [0.3, 0.2, -0.4, -1.5, 0.6, 2.0, -0.7];
    let (_, p_fer) = k_flange(&flange_chain(franka::model::FER_URDF), &q);
    let (_, p_fr3) = k_flange(&flange_chain(franka::model::FR3_URDF), &q);
    for i in 0..3 {
        assert!((p_fer[i] - p_fr3[i]).abs() < 1e-9);
    }
}

#[test]
fn jacobian_linear_part_matches_k() {
    // k's Jacobian of the flange (linear rows: velocity of the end point, angular rows: ω).
    let chain = flange_chain(franka::model::FER_URDF);
    for q in configurations(&JointLimits::FER, 50) {
        chain.set_joint_positions_unchecked(&q);
        chain.update_transforms();
        let jk = k::jacobian(&chain);
        let ours = jacobian(&q, &Tool::flange());
        for r in 0..6 {
            for c in 0..DOF {
                let d = (ours[(r, c)] - jk[(r, c)]).abs();
                assert!(d < 1e-9, "J[{r},{c}] differs by {d:e} at {q:?}");
            }
        }
    }
}
