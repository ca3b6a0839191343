//! Shared fixtures of the integration tests and the benchmark.
//!
//! The env's defaults live in Python (`drift_env.envs.config.DriftConfig`); this is one
//! explicit configuration for Rust-only tests, written out in full.

use drift_core::env::{EnvConfig, RandomFamily, RewardWeights, Scenario, StartNoise};
use drift_core::sim::ModelKind;
use drift_core::VehicleParams;

/// The random family of (R, V, β) targets: 5-20 m, 4-12 m/s, -55° to -5°.
pub fn random_family() -> Scenario {
    Scenario::Random(RandomFamily {
        radius: (5.0, 20.0),
        speed: (4.0, 12.0),
        sideslip: ((-55f64).to_radians(), (-5f64).to_radians()),
        max_front_slip: None,
        max_rear_spin: None,
    })
}

/// A 100 Hz, 5 s, ±5 kN m configuration of the paper preset on `scenario`.
pub fn env_config(scenario: Scenario) -> EnvConfig {
    EnvConfig {
        params: VehicleParams::paper(),
        scenario,
        model: ModelKind::Base,
        target_model: drift_core::Planar::Base,
        control_dt: 0.01,
        episode_steps: 500,
        torque_limit: 5000.0,
        start_noise: StartNoise { speed: 0.5, sideslip: 5f64.to_radians(), yaw_rate: 0.1 },
        start_factors: None,
        friction_scale: (1.0, 1.0),
        mass_scale: (1.0, 1.0),
        yaw_inertia_scale: (1.0, 1.0),
        tire_b_scale: (1.0, 1.0),
        tire_c_scale: (1.0, 1.0),
        rear_friction_scale: (1.0, 1.0),
        rear_tire_b_scale: (1.0, 1.0),
        rear_tire_c_scale: (1.0, 1.0),
        torque_gain: (1.0, 1.0),
        torque_lag: (0.0, 0.0),
        observation_noise: [0.0; 5],
        disturbance: None,
        reward: RewardWeights {
            narrow: 0.45,
            wide: 0.45,
            effort: 0.1,
            narrow_scale: [0.5, 5f64.to_radians(), 0.2],
            wide_scale: [2.0, 20f64.to_radians(), 0.5],
            path: 0.0,
            path_scale: 0.5,
        },
        speed_floor: 1.0,
        success_band: drift_core::paper::SUCCESS_BAND,
        steering: None,
        target_pool: 0,
    }
}
