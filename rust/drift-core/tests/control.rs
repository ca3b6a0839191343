//! The paper's controllers: the LQR design and the closed loop from the paper's starts.

use drift_core::sim::{closed_loop, rolling_wheel_speeds, ModelKind};
use drift_core::{
    drifting_equilibrium, paper, steady_states, DriftError, Equilibrium, Integrator, LqrWeights, SlidingModeController,
    SlipLqr, VehicleParams,
};

const RICCATI_TOL: f64 = 1e-9;

fn paper_case(name: &str) -> Equilibrium {
    let case = paper::case(name).unwrap();
    drifting_equilibrium(case.radius, case.speed, case.sideslip(), &VehicleParams::paper()).unwrap()
}

/// The paper's start: its factors times (V*, β*, r*), wheels rolling freely.
fn paper_start(name: &str, eq: &Equilibrium) -> [f64; 5] {
    let [fv, fb, fr] = paper::case(name).unwrap().start_factors;
    let (v, beta, r) = (fv * eq.speed, fb * eq.sideslip, fr * eq.yaw_rate);
    let [wf, wr] = rolling_wheel_speeds(&VehicleParams::paper(), eq.steering, v, beta, r).unwrap();
    [v, beta, r, wf, wr]
}

#[test]
fn lqr_solves_the_riccati_equation_and_stabilises_a_sweep() {
    let params = VehicleParams::paper();
    let mut designs = 0;
    for eq in [paper_case("a"), paper_case("b")] {
        let lqr = SlipLqr::new(&eq, &params, LqrWeights::default()).unwrap();
        assert!(lqr.riccati_residual() < RICCATI_TOL, "residual {}", lqr.riccati_residual());
        let eig = lqr.closed_loop_eigenvalues();
        assert!(eig.iter().all(|e| e.re < 0.0), "{eig:?}");
        eprintln!("K = {}, closed loop {eig:?}", lqr.k);
    }
    for radius in [5.0, 7.0, 10.0, 15.0, 20.0] {
        for speed in [5.0, 7.0, 10.0] {
            for beta_deg in [-5.0_f64, -15.0, -30.0, -45.0] {
                let Ok(all) = steady_states(radius, speed, beta_deg.to_radians(), &params) else { continue };
                for eq in all {
                    match SlipLqr::new(&eq, &params, LqrWeights::default()) {
                        Ok(lqr) => {
                            assert!(lqr.riccati_residual() < RICCATI_TOL);
                            assert!(lqr.closed_loop_eigenvalues().iter().all(|e| e.re < 0.0));
                            designs += 1;
                        }
                        // Where the slips cannot move an unstable mode the design must say so.
                        Err(DriftError::ControllerDesign { .. }) => {}
                        Err(e) => panic!("{e}"),
                    }
                }
            }
        }
    }
    assert!(designs > 40, "only {designs} designs");
}

struct Run {
    rows: Vec<f64>,
    torques: Vec<[f64; 2]>,
    columns: usize,
}

fn simulate(name: &str, kind: ModelKind, control_hz: f64, feedback: bool) -> (Equilibrium, Run) {
    let params = VehicleParams::paper();
    let eq = paper_case(name);
    let ctrl = SlidingModeController::new(&eq, &params, LqrWeights::default(), 1000.0, 5000.0).unwrap();
    let dt = 1.0 / control_hz;
    let steps = (5.0 * control_hz).round() as usize;
    let (rows, torques) =
        closed_loop(&params, eq.steering, paper_start(name, &eq), kind, dt, steps, &Integrator::default(), |_, s| {
            if feedback {
                ctrl.torques(s)
            } else {
                Ok(eq.torques())
            }
        })
        .unwrap();
    (eq, Run { rows, torques, columns: kind.columns() })
}

/// Max |ΔV|, |Δβ| (deg), |Δr| over the rows of the last `seconds`.
fn final_errors(eq: &Equilibrium, run: &Run, control_hz: f64, seconds: f64) -> [f64; 3] {
    let n = run.rows.len() / run.columns;
    let from = n - (seconds * control_hz).round() as usize;
    let mut worst = [0.0_f64; 3];
    for k in from..n {
        let row = &run.rows[k * run.columns..];
        worst[0] = worst[0].max((row[0] - eq.speed).abs());
        worst[1] = worst[1].max((row[1] - eq.sideslip).abs().to_degrees());
        worst[2] = worst[2].max((row[2] - eq.yaw_rate).abs());
    }
    worst
}

fn max_abs_beta_deg(run: &Run) -> f64 {
    run.rows.chunks(run.columns).map(|r| r[1].abs().to_degrees()).fold(0.0, f64::max)
}

#[test]
fn sliding_mode_settles_both_cases_at_1khz_on_both_models() {
    for name in ["a", "b"] {
        for kind in [ModelKind::Base, ModelKind::Suspension] {
            let (eq, run) = simulate(name, kind, 1000.0, true);
            let [dv, db, dr] = final_errors(&eq, &run, 1000.0, 1.0);
            let peak = run.torques.iter().flatten().fold(0.0_f64, |m, t| m.max(t.abs()));
            eprintln!("case {name} {kind:?} 1 kHz: |dV| {dv:.4} m/s, |dbeta| {db:.4} deg, |dr| {dr:.4} rad/s, peak torque {peak:.0}");
            assert!(dv < 0.05 && db < 0.5 && dr < 0.02, "case {name} {kind:?}: {dv} {db} {dr}");
        }
    }
}

#[test]
fn sliding_mode_holds_both_cases_at_100hz() {
    for name in ["a", "b"] {
        for kind in [ModelKind::Base, ModelKind::Suspension] {
            let (eq, run) = simulate(name, kind, 100.0, true);
            let [dv, db, dr] = final_errors(&eq, &run, 100.0, 1.0);
            eprintln!(
                "case {name} {kind:?} 100 Hz: |dV| {dv:.4}, |dbeta| {db:.4} deg, |dr| {dr:.4}, max |beta| {:.1}",
                max_abs_beta_deg(&run)
            );
            assert!(db < 1.5, "case {name} {kind:?}: |dbeta| {db} deg");
            assert!(max_abs_beta_deg(&run) < 90.0, "spun");
        }
    }
}

#[test]
fn equilibrium_torques_without_feedback_fail() {
    let (_, run) = simulate("b", ModelKind::Base, 100.0, false);
    assert!(max_abs_beta_deg(&run) > 90.0, "(b) should spin: max |beta| {}", max_abs_beta_deg(&run));
    let (eq, run) = simulate("a", ModelKind::Base, 100.0, false);
    let [dv, db, dr] = final_errors(&eq, &run, 100.0, 1.0);
    eprintln!("(a) open loop: {dv} {db} {dr}");
    let [band_v, band_beta, band_r] = paper::SUCCESS_BAND;
    assert!(dv > band_v || db > band_beta.to_degrees() || dr > band_r, "(a) should leave the band");
}
