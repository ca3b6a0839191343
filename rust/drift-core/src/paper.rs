//! The paper's experiment, defined once: its cases (a) and (b) with their starts and Table II,
//! and the success band the evaluations use (docs/model.md §11).

/// The values the paper prints for a case in its Table II.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableRow {
    /// Steering angle δ, degrees.
    pub steering_deg: f64,
    /// Front wheel torque T_F, N m.
    pub torque_front: f64,
    /// Rear wheel torque T_R, N m.
    pub torque_rear: f64,
}

/// One of the paper's cases: a triple (R, V, β), its drifting equilibrium and its start.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperCase {
    /// "a" or "b".
    pub name: &'static str,
    /// Radius R, m.
    pub radius: f64,
    /// Speed V, m/s.
    pub speed: f64,
    /// Sideslip β, degrees.
    pub sideslip_deg: f64,
    /// The start (V, β, r) is these factors times (V*, β*, r*), wheels rolling freely.
    pub start_factors: [f64; 3],
    /// What the paper prints (its preset, g = 10 m/s²).
    pub table_ii: TableRow,
}

impl PaperCase {
    /// Sideslip β, rad.
    pub fn sideslip(&self) -> f64 {
        self.sideslip_deg.to_radians()
    }
}

/// Case (a): small steering, T_R > 0; case (b): counter-steer, T_R > 0 (Section VI).
pub const PAPER_CASES: [PaperCase; 2] = [
    PaperCase {
        name: "a",
        radius: 7.0,
        speed: 7.0,
        sideslip_deg: -10.4,
        start_factors: [1.2, 2.0, 1.2],
        table_ii: TableRow { steering_deg: 3.2, torque_front: -543.0, torque_rear: 1194.0 },
    },
    PaperCase {
        name: "b",
        radius: 7.0,
        speed: 7.0,
        sideslip_deg: -51.0,
        start_factors: [1.2, 0.5, 1.2],
        table_ii: TableRow { steering_deg: -40.7, torque_front: -56.0, torque_rear: 1471.0 },
    },
];

/// The case named `name`.
pub fn case(name: &str) -> Option<&'static PaperCase> {
    PAPER_CASES.iter().find(|c| c.name == name)
}

/// The success band: a step is inside when |ΔV| ≤ 0.25 m/s, |Δβ| ≤ 2° and |Δr| ≤ 0.1 rad/s.
pub const SUCCESS_BAND: [f64; 3] = [0.25, 2.0 * (std::f64::consts::PI / 180.0), 0.1];
