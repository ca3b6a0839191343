//! The four-wheel model (docs/model.md §15) against the single-track model it extends: its
//! loads balance, and with no load transfer and zero track width it is the single track.

use drift_core::model::{FourWheelModel, BASE_STATES};
use drift_core::sim::initial_state;
use drift_core::{
    drifting_equilibrium, drifting_equilibrium_of, four_wheel_steady_states, BaseModel, Dynamics, Equilibrium, Planar,
    VehicleParams,
};

/// Drifting equilibria of the paper's car over radius, speed and sideslip.
fn equilibria(params: &VehicleParams) -> Vec<Equilibrium> {
    let mut out = Vec::new();
    for (radius, speed) in [(7.0, 7.0), (10.0, 9.0), (15.0, 12.0)] {
        for beta_deg in [-10.0_f64, -30.0, -50.0] {
            if let Ok(eq) = drifting_equilibrium(radius, speed, beta_deg.to_radians(), params) {
                out.push(eq);
            }
        }
    }
    assert!(out.len() >= 6, "{} equilibria", out.len());
    out
}

/// States at and around each equilibrium, with its steering and torques.
fn states(params: &VehicleParams) -> Vec<(f64, [f64; BASE_STATES], [f64; 2])> {
    let mut out = Vec::new();
    for eq in equilibria(params) {
        for (dv, dbeta, dr, dw) in [(0.0, 0.0, 0.0, 0.0), (0.7, 0.1, -0.2, 3.0), (-1.0, -0.15, 0.3, -5.0)] {
            let [v, beta, r, wf, wr] = eq.state();
            let x = initial_state([v + dv, beta + dbeta, r + dr, wf + dw, wr - dw]);
            out.push((eq.steering, x, eq.torques()));
        }
    }
    out
}

fn largest_relative_difference(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs() / y.abs().max(1.0)).fold(0.0, f64::max)
}

/// No load transfer (h = 0) and a track of 1 µm: each axle's two tires see the same slip and
/// share its load, so the rates are the single track's.
#[test]
fn with_no_load_transfer_and_zero_track_width_it_is_the_single_track() {
    let params = VehicleParams { cg_height: 0.0, track_front: 1e-6, track_rear: 1e-6, ..VehicleParams::paper() };
    for (steering, x, torques) in states(&params) {
        let base = BaseModel::new(params.clone(), steering).unwrap();
        let single = Dynamics::rates(&base, &x, torques);
        let four = FourWheelModel { base }.rates(&x, torques);
        let diff = largest_relative_difference(&four, &single);
        assert!(diff < 1e-6, "{diff:e} at {x:?}");
    }
}

/// The loads carry the weight, and their moments about the centre of mass balance the tire
/// forces' at height h: Σ F_z x_i = −h Σ F_x and Σ F_z y_i = −h Σ F_y (no wheel lifted).
#[test]
fn the_loads_carry_the_weight_and_the_transfer_moments() {
    let params = VehicleParams::paper();
    for (steering, x, _) in states(&params) {
        let model = FourWheelModel { base: BaseModel::new(params.clone(), steering).unwrap() };
        let loads = model.wheel_loads(&x);
        assert!(loads.iter().all(|&l| l > 0.0), "a wheel lifted: {loads:?}");
        let (forces, _) = model.forces(x[0], x[1], x[2], [x[3], x[4]]);
        let positions = FourWheelModel::positions(&params);
        let weight = params.mass * params.gravity;
        let sum_x: f64 = forces.iter().map(|f| f[0]).sum();
        let sum_y: f64 = forces.iter().map(|f| f[1]).sum();
        let pitch: f64 = (0..4).map(|i| loads[i] * positions[i][0]).sum();
        let roll: f64 = (0..4).map(|i| loads[i] * positions[i][1]).sum();
        assert!((loads.iter().sum::<f64>() - weight).abs() < 1e-9 * weight);
        assert!((pitch + params.cg_height * sum_x).abs() < 1e-9 * weight, "{pitch} vs {}", -params.cg_height * sum_x);
        assert!((roll + params.cg_height * sum_y).abs() < 1e-9 * weight, "{roll} vs {}", -params.cg_height * sum_y);
    }
}

/// Every four-wheel steady state the solver returns is one: at its steering and torques, all
/// five planar rates of the four-wheel model vanish, on both cars, and the drifting ones exist.
#[test]
fn the_four_wheel_steady_states_are_steady() {
    let mut checked = 0;
    for params in [VehicleParams::paper(), VehicleParams::tenth_scale()] {
        let length = params.wheelbase() / VehicleParams::paper().wheelbase();
        let speed_scale = (length * params.tire_d * params.gravity / 10.0).sqrt();
        for (radius, speed) in [(7.0, 7.0), (10.0, 9.0), (15.0, 12.0)] {
            for beta_deg in [-10.0_f64, -30.0, -50.0] {
                let (radius, speed) = (radius * length, speed * speed_scale);
                let Ok(all) = four_wheel_steady_states(radius, speed, beta_deg.to_radians(), &params) else { continue };
                for eq in &all {
                    assert_eq!(eq.model, Planar::FourWheel);
                    let model = FourWheelModel { base: BaseModel::new(params.clone(), eq.steering).unwrap() };
                    let x = initial_state::<BASE_STATES>(eq.state());
                    let d = model.rates(&x, eq.torques());
                    let accel = params.tire_d * params.gravity;
                    let scaled = [d[0] / accel, d[1] / accel, d[2] * params.wheelbase() / accel];
                    assert!(scaled.iter().all(|v| v.abs() < 1e-9), "chassis rates {d:?} at {eq:?}");
                    let wheels = [d[3] / eq.omega_front, d[4] / eq.omega_rear];
                    assert!(wheels.iter().all(|v| v.abs() < 1e-9), "wheel rates {d:?}");
                    checked += 1;
                }
            }
        }
    }
    assert!(checked >= 15, "only {checked} steady states checked");
}

/// With no load transfer, the four-wheel steady states tend to the single track's as the track
/// width vanishes, quadratically: the left and right tires' slips differ by O(w) either way of
/// the axle's, and the difference cancels to first order in the axle's sum.
#[test]
fn its_steady_states_tend_to_the_single_tracks_as_the_track_width_vanishes() {
    let flat = VehicleParams { cg_height: 0.0, ..VehicleParams::paper() };
    for eq in equilibria(&flat) {
        let single = [eq.steering, eq.torque_front, eq.torque_rear, eq.omega_front, eq.omega_rear];
        let mut shifts = Vec::new();
        for track in [1e-4, 1e-3, 1e-2] {
            let params = VehicleParams { track_front: track, track_rear: track, ..flat.clone() };
            let all = four_wheel_steady_states(eq.radius, eq.speed, eq.sideslip, &params).unwrap();
            let four =
                all.iter().min_by(|a, b| (a.steering - eq.steering).abs().total_cmp(&(b.steering - eq.steering).abs()));
            let four = four.unwrap();
            let solution = [four.steering, four.torque_front, four.torque_rear, four.omega_front, four.omega_rear];
            shifts.push(largest_relative_difference(&solution, &single));
        }
        assert!(shifts[0] < 1e-6, "{shifts:?}");
        for w in shifts.windows(2) {
            assert!((50.0..200.0).contains(&(w[1] / w[0])), "not quadratic in the track: {shifts:?}");
        }
    }
}

/// The drifting equilibrium of the four-wheel model exists for the paper's cases and differs
/// from the single track's: its steering and torques are the four-wheel plant's own.
#[test]
fn the_paper_cases_have_four_wheel_drifting_equilibria() {
    let params = VehicleParams::paper();
    for beta_deg in [-10.4_f64, -51.0] {
        let beta = beta_deg.to_radians();
        let single = drifting_equilibrium(7.0, 7.0, beta, &params).unwrap();
        let four = drifting_equilibrium_of(Planar::FourWheel, 7.0, 7.0, beta, &params).unwrap();
        assert_eq!(four.model, Planar::FourWheel);
        assert!(!four.is_stable());
        assert!((four.steering - single.steering).abs() > 1e-4, "{} vs {}", four.steering, single.steering);
        assert!((four.steering - single.steering).abs() < 0.2, "{} vs {}", four.steering, single.steering);
    }
}
