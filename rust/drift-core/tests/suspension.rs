//! The suspension model at a steady state carries the loads of static load transfer (docs/model.md §4),
//! up to the cos θ geometry: its pitch balance is §4's with h replaced by (h + z) / cos θ.

use drift_core::model::{suspension_loads, SUSPENSION_STATES};
use drift_core::sim::initial_state;
use drift_core::{steady_states, BaseModel, Dynamics, SuspensionModel, VehicleParams};

/// Heave and pitch (z, θ) where z̈ = θ̈ = 0 with the planar state held at `planar`.
fn settle(model: &SuspensionModel, planar: [f64; 5], torques: [f64; 2]) -> [f64; 2] {
    let accel = |zt: [f64; 2]| {
        let mut x: [f64; SUSPENSION_STATES] = initial_state(planar);
        x[8] = zt[0];
        x[10] = zt[1];
        let d = model.rates(&x, torques);
        [d[9], d[11]]
    };
    let mut zt = [0.0, 0.0];
    for _ in 0..50 {
        let f = accel(zt);
        let h = 1e-7;
        let fz = accel([zt[0] + h, zt[1]]);
        let ft = accel([zt[0], zt[1] + h]);
        let j = [[(fz[0] - f[0]) / h, (ft[0] - f[0]) / h], [(fz[1] - f[1]) / h, (ft[1] - f[1]) / h]];
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        zt[0] -= (j[1][1] * f[0] - j[0][1] * f[1]) / det;
        zt[1] -= (-j[1][0] * f[0] + j[0][0] * f[1]) / det;
    }
    let f = accel(zt);
    assert!(f[0].abs() < 1e-10 && f[1].abs() < 1e-10, "not settled: {f:?}");
    zt
}

#[test]
fn settled_suspension_loads_match_static_load_transfer() {
    let params = VehicleParams::paper();
    for beta_deg in [-10.4_f64, -51.0] {
        for eq in steady_states(7.0, 7.0, beta_deg.to_radians(), &params).unwrap() {
            let base = BaseModel::new(params.clone(), eq.steering).unwrap();
            let model = SuspensionModel { base: base.clone() };
            let [z, pitch] = settle(&model, eq.state(), eq.torques());
            let loads = suspension_loads(&params, z, 0.0, pitch, 0.0);

            // §4 with the effective lever arm (h + z) / cos θ: equal to rounding.
            let lever = VehicleParams { cg_height: (params.cg_height + z) / pitch.cos(), ..params.clone() };
            let geometric = BaseModel::new(lever, eq.steering).unwrap();
            let [vx, vy] = [eq.speed * eq.sideslip.cos(), eq.speed * eq.sideslip.sin()];
            let mu = base.friction(vx, vy, eq.yaw_rate, [eq.omega_front, eq.omega_rear]);
            let want = geometric.transfer_loads(mu[0], mu[1]);
            for (got, want) in loads.iter().zip(want) {
                assert!((got - want).abs() < 1e-8 * want, "{loads:?} vs {want:?}");
            }
            // And §4 itself (rigid h) up to that geometric correction: with the soft
            // springs (5 kN/m) case (b) pitches by 0.20 rad and heaves 5 cm, moving the loads
            // by 2.4 %.
            for (got, rigid) in loads.iter().zip([eq.load_front, eq.load_rear]) {
                let rel = (got - rigid).abs() / rigid;
                assert!(rel < 0.05, "beta {beta_deg}: load differs by {rel:.2e} (z {z}, theta {pitch})");
            }
        }
    }
}
