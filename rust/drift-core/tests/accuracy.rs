//! The integrator's accuracy bound (docs/model.md §12; the harness in `common/accuracy.rs`):
//! the default integrator's relative state error against RK4 at 10 µs is ≤ 1e-5 on every
//! model, both cars, with the steering as an input too.

#[path = "common/accuracy.rs"]
mod harness;

use drift_core::sim::ModelKind;
use drift_core::Integrator;
use harness::{worst_errors, worst_steered_errors, Car, BOUND};

/// The one candidate's worst case.
fn worst(mut errors: Vec<(f64, String)>) -> (f64, String) {
    errors.remove(0)
}

/// Fails unless the worst relative error is within [`BOUND`]; prints it either way.
fn assert_within_bound(model: &str, (err, case): (f64, String)) {
    eprintln!("{model}: worst relative error {err:.2e} at {case}");
    assert!(err <= BOUND, "worst relative error {err:.2e} at {case}");
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn base_model_meets_the_accuracy_bound() {
    assert_within_bound("base", worst(worst_errors(ModelKind::Base, &Car::paper(), &[Integrator::default()])));
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn suspension_model_meets_the_accuracy_bound() {
    assert_within_bound(
        "suspension",
        worst(worst_errors(ModelKind::Suspension, &Car::paper(), &[Integrator::default()])),
    );
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn steered_base_model_meets_the_accuracy_bound() {
    assert_within_bound("base with steering", worst(worst_steered_errors(ModelKind::Base, &[Integrator::default()])));
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn four_wheel_model_meets_the_accuracy_bound() {
    assert_within_bound(
        "four-wheel",
        worst(worst_errors(ModelKind::FourWheel, &Car::paper(), &[Integrator::default()])),
    );
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn tenth_scale_car_meets_the_accuracy_bound_on_every_model() {
    let car = Car::tenth_scale();
    for kind in [ModelKind::Base, ModelKind::Suspension, ModelKind::FourWheel] {
        assert_within_bound(
            &format!("1/10 scale, {kind:?}"),
            worst(worst_errors(kind, &car, &[Integrator::default()])),
        );
    }
}

#[test]
#[ignore = "slow tier (make test-all, CI)"]
fn steered_four_wheel_model_meets_the_accuracy_bound() {
    assert_within_bound(
        "four-wheel with steering",
        worst(worst_steered_errors(ModelKind::FourWheel, &[Integrator::default()])),
    );
}
