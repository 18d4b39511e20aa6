//! Runs the planner on the seeded families of `bilbo-families` and counts what works: shared by
//! the property tests (`tests/families.rs`) and the sweep (`examples/family_sweep.rs`).
#![allow(dead_code)]

use std::path::Path;

use bilbo_config::{BilboConfig, Method};
use bilbo_families::{JointDemoCase, TakeCase};
use bilbo_motion_planning::{
    joint_demos_from_motive, plan_bimanual, plan_joint_demo, rest_tolerance,
};
use bilbo_trajectory::verify;

/// The methods that must always produce an executable plan.
pub const METHODS: [Method; 3] = [Method::Tau, Method::Tc, Method::Opt];

/// What happened to one case with one method.
#[derive(Debug, Clone)]
pub struct Outcome {
    pub case: String,
    pub method: Method,
    /// `None`: a plan that passed the arm's own robot limits; else why not.
    pub failure: Option<String>,
    /// Warnings the plan carried (recoveries, fits).
    pub warnings: Vec<String>,
}

/// Plans a one-arm joint demonstration for the left arm and verifies it against that arm's
/// own robot limits.
pub fn run_joint_case(case: &JointDemoCase, method: Method, config: &BilboConfig) -> Outcome {
    let failure;
    let mut warnings = Vec::new();
    match plan_joint_demo(&case.demo, method, config) {
        Err(e) => failure = Some(e.to_string()),
        Ok(plan) => {
            // Planned in the strictest envelope: executable on either arm, with the arm's
            // measured position leading by up to `limits.curve_tracking_rad`.
            let (left, right) = config.tracked_arm_limits();
            failure = [left, right].iter().find_map(|limits| {
                verify(
                    &plan.trajectory.positions,
                    limits,
                    rest_tolerance(config),
                    None,
                )
                .first_violation
                .map(|v| format!("planned but not executable on {}: {v}", limits.name))
            });
            warnings = plan.report.warnings.clone();
        }
    }
    Outcome {
        case: format!("{} ({})", case.name, case.description),
        method,
        failure,
        warnings,
    }
}

/// Reads a generated take from `dir`, plans both arms and verifies each against its own robot.
pub fn run_take_case(case: &TakeCase, method: Method, config: &BilboConfig, dir: &Path) -> Outcome {
    let path = dir.join(format!("{}.csv", case.name));
    let mut warnings = Vec::new();
    let failure = (|| -> Result<(), String> {
        std::fs::write(&path, &case.csv).map_err(|e| format!("write {}: {e}", path.display()))?;
        let demos = joint_demos_from_motive(&path, config).map_err(|e| e.to_string())?;
        let (l, r) =
            plan_bimanual(&demos.left, &demos.right, method, config).map_err(|e| e.to_string())?;
        let (left, right) = config.tracked_arm_limits();
        let rest = rest_tolerance(config);
        for (plan, limits) in [(&l, &left), (&r, &right)] {
            if let Some(v) = verify(&plan.trajectory.positions, limits, rest, None).first_violation
            {
                return Err(format!(
                    "planned but not executable on {}: {v}",
                    limits.name
                ));
            }
        }
        warnings.extend(l.report.warnings.iter().cloned());
        warnings.extend(r.report.warnings.iter().cloned());
        Ok(())
    })()
    .err();
    Outcome {
        case: format!("{} ({})", case.name, case.variant.describe()),
        method,
        failure,
        warnings,
    }
}

/// "tau 28/30, tc 30/30, opt 27/30" and the failures, one per line.
pub fn summarise(family: &str, outcomes: &[Outcome]) -> String {
    let mut out = String::new();
    let mut line = format!("{family}:");
    for m in METHODS {
        let of: Vec<_> = outcomes.iter().filter(|o| o.method == m).collect();
        let ok = of.iter().filter(|o| o.failure.is_none()).count();
        line.push_str(&format!(" {} {ok}/{}", m.name(), of.len()));
    }
    out.push_str(&line);
    out.push('\n');
    for o in outcomes.iter().filter(|o| o.failure.is_some()) {
        out.push_str(&format!(
            "  FAIL {} {}: {}\n",
            o.method.name(),
            o.case,
            o.failure.as_deref().unwrap_or("")
        ));
    }
    out
}
