//! The integrator's accuracy bound (docs/model.md §12; the harness in `common/accuracy.rs`):
//! the relative state error against RK4 at 10 µs is ≤ 1e-5 on every model, both cars, with the
//! steering as an input too, with the pose in the stages (the default: rollouts and courses)
//! and by quadrature (the envs off a course).

#[path = "common/accuracy.rs"]
mod harness;

use drift_core::integrate::PoseMethod;
use drift_core::sim::ModelKind;
use drift_core::Integrator;
use harness::{worst_errors, worst_steered_errors, Car, BOUND};

/// The integrators the envs and rollouts use.
fn integrators() -> [Integrator; 2] {
    [Integrator::with_pose(PoseMethod::Stages), Integrator::with_pose(PoseMethod::Quadrature)]
}

/// Fails unless each integrator's worst relative error (as [`integrators`] orders them) is
/// within [`BOUND`]; prints them either way.
fn assert_within_bound(model: &str, worst: Vec<(f64, String)>) {
    for ((err, case), integrator) in worst.iter().zip(integrators()) {
        let Integrator::Adaptive { pose, .. } = integrator else { unreachable!() };
        eprintln!("{model}, pose {pose:?}: worst relative error {err:.2e} at {case}");
    }
    for (err, case) in worst {
        assert!(err <= BOUND, "worst relative error {err:.2e} at {case}");
    }
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn base_model_meets_the_accuracy_bound() {
    assert_within_bound("base", worst_errors(ModelKind::Base, &Car::paper(), &integrators()));
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn suspension_model_meets_the_accuracy_bound() {
    assert_within_bound("suspension", worst_errors(ModelKind::Suspension, &Car::paper(), &integrators()));
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn steered_base_model_meets_the_accuracy_bound() {
    assert_within_bound("base with steering", worst_steered_errors(ModelKind::Base, &integrators()));
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn steered_suspension_model_meets_the_accuracy_bound() {
    // At half the tolerance (`ModelKind::integrator`), which steered_rollout applies.
    assert_within_bound("suspension with steering", worst_steered_errors(ModelKind::Suspension, &integrators()));
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn four_wheel_model_meets_the_accuracy_bound() {
    assert_within_bound("four-wheel", worst_errors(ModelKind::FourWheel, &Car::paper(), &integrators()));
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn tenth_scale_car_meets_the_accuracy_bound_on_every_model() {
    let car = Car::tenth_scale();
    for kind in [ModelKind::Base, ModelKind::Suspension, ModelKind::FourWheel] {
        assert_within_bound(&format!("1/10 scale, {kind:?}"), worst_errors(kind, &car, &integrators()));
    }
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn steered_four_wheel_model_meets_the_accuracy_bound() {
    assert_within_bound("four-wheel with steering", worst_steered_errors(ModelKind::FourWheel, &integrators()));
}
