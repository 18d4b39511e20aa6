//! Configuration names ↔ wire codes: which robot model an arm is, which method a request names.

use bilbo_config::{Method, RobotModel};
use bilbo_shm_types::{MethodCode, RobotModelCode};

/// The wire code of a configured robot model (same names on both sides).
pub fn model_code(model: RobotModel) -> RobotModelCode {
    match model {
        RobotModel::Fer => RobotModelCode::Fer,
        RobotModel::Fr3 => RobotModelCode::Fr3,
        RobotModel::Fr3_2025 => RobotModelCode::Fr3_2025,
    }
}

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
