//! Configuration names ↔ wire codes: which robot model an arm is, which method a request names.

use bilbo_config::Method;
use bilbo_shm_types::MethodCode;

/// The wire code of a configured robot model (shared by every process).
pub use bilbo_process::robot_model_code as model_code;

/// The DMP method a wire method code names; `None` for `Linear`, which is not a DMP method
/// (refinement steps only).
pub fn dmp_method(code: MethodCode) -> Option<Method> {
    match code {
        MethodCode::Unconstrained => Some(Method::None),
        MethodCode::Tau => Some(Method::Tau),
        MethodCode::Tc => Some(Method::Tc),
        MethodCode::Opt => Some(Method::Opt),
        MethodCode::Linear => None,
    }
}

/// The wire code of a DMP method.
pub fn method_code(method: Method) -> MethodCode {
    match method {
        Method::None => MethodCode::Unconstrained,
        Method::Tau => MethodCode::Tau,
        Method::Tc => MethodCode::Tc,
        Method::Opt => MethodCode::Opt,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use bilbo_config::RobotModel;

    #[test]
    fn every_method_maps_back_to_its_code_and_linear_is_no_dmp() {
        for m in Method::ALL {
            assert_eq!(dmp_method(method_code(m)), Some(m));
            assert_eq!(method_code(m).name(), m.name());
        }
        assert_eq!(dmp_method(MethodCode::Linear), None);
        for m in RobotModel::ALL {
            assert_eq!(model_code(m).name(), m.name());
        }
    }
}
