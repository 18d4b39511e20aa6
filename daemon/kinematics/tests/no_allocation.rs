//! FK, the Jacobian, the analytical IK and the damped-least-squares IK allocate nothing per
//! call (fixed-size nalgebra types throughout, including the SVD and the eigen-decomposition),
//! so the real-time side may call them in its loop. Counted with a counting global allocator.

use bilbo_kinematics::analytic_ik::{solve, solve_case_consistent};
use bilbo_kinematics::dls_ik::{DlsConfig, solve_dls};
use bilbo_kinematics::forward::{flange_pose, link_frames, tcp_pose};
use bilbo_kinematics::jacobian::jacobian;
use bilbo_kinematics::{JointLimits, Tool};
use std::hint::black_box;

#[test]
fn kinematics_calls_do_not_allocate() {
    let tool = Tool::franka_hand();
    let limits = JointLimits::FER;
    let q = [0.3, 0.2, -0.4, -1.5, 0.6, 2.0, -0.7];
    let pose = tcp_pose(&q, &tool);
    let seed = [0.35, 0.15, -0.35, -1.55, 0.65, 2.05, -0.65];
    let config = DlsConfig::with_rest(seed);

    let info = allocation_counter::measure(|| {
        black_box(tcp_pose(black_box(&q), &tool));
        black_box(flange_pose(black_box(&q)));
        black_box(link_frames(black_box(&q)));
        black_box(jacobian(black_box(&q), &tool));
        let sols = solve(black_box(&pose), q[6], &tool, &limits, &q).expect("solvable");
        black_box(sols.nearest(&q));
        black_box(solve_case_consistent(&pose, q[6], &tool, &limits, &q).expect("solvable"));
        black_box(solve_dls(&pose, &seed, &tool, &limits, &config).expect("converges"));
    });
    assert_eq!(info.count_total, 0, "{info:?}");
}

#[test]
fn the_counter_sees_allocations() {
    // Guards the test above against a counter that counts nothing.
    let info = allocation_counter::measure(|| {
        black_box(vec![1.0_f64; 7]);
    });
    assert_eq!(info.count_total, 1);
}
