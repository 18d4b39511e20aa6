//! What kind of motion a plan is, and which method made it.

use crate::codes::wire_code;

wire_code! {
    /// The two kinds of motion BILBO plans (paper §III): the learned dynamic primitive (the
    /// fling) and the small, reversible quasi-static refinement step.
    pub enum PlanKind: "plan kind" {
        /// The demonstration adapted to the limits by a constrained DMP.
        DynamicPrimitive = 1, "dynamic_primitive";
        /// A linear move that changes the gripper distance along robot x by a step.
        RefinementStep = 2, "refinement_step";
    }
}

wire_code! {
    /// The method that produced a trajectory. The first four are `bilbo_config::Method`
    /// (same names); `Linear` is the refinement step's straight-line move.
    pub enum MethodCode: "method" {
        /// The unconstrained reproduction of the demonstration (config name `none`).
        Unconstrained = 1, "none";
        /// Uniform slow-down of a classical DMP until the limits hold.
        Tau = 2, "tau";
        /// Temporal coupling (Dahlin & Karayiannidis 2021).
        Tc = 3, "tc";
        /// Optimisation-based DMP (Sidiropoulos et al. 2023).
        Opt = 4, "opt";
        /// A quasi-static linear move (refinement steps only).
        Linear = 5, "linear";
    }
}

impl PlanKind {
    /// Whether `method` can make a motion of this kind: a dynamic primitive comes from one of
    /// the DMP methods, a refinement step is always `Linear`.
    pub const fn accepts(self, method: MethodCode) -> bool {
        match self {
            PlanKind::DynamicPrimitive => !matches!(method, MethodCode::Linear),
            PlanKind::RefinementStep => matches!(method, MethodCode::Linear),
        }
    }
}
