//! The heel-spring angle, which Cassie does not measure (cassie-io leaves its slot 0, flagged by
//! `cassie_io::model::MEASURED`), solved from the four-bar: the achilles rod keeps the distance
//! between its thigh and heel points constant, so with every other joint known the heel angle is
//! the root of φ(θ) = ‖p_a − p_b‖ − L (DAIR's estimator does the same). A few Newton steps from
//! the previous solution, with the rod Jacobian's heel column as the derivative; the heel rate
//! follows from J_h·v = 0. The same path runs in simulation and on the robot: the bridge sends
//! only what the robot measures.

use dynamics::{Cassie, Data, distance_constraints, forward_kinematics};

/// Newton iterations per solve (the rod is stiff and the angle moves < 1 mrad per 0.5 ms).
const ITERATIONS: usize = 3;
/// Largest accepted residual after the solve (m).
const MAX_RESIDUAL: f64 = 1e-4;

/// Allocation-free heel solver (owns its kinematics scratch).
pub struct HeelSolver {
    data: Data,
    q: Vec<f64>,
    heel_q: [usize; 2],
    heel_v: [usize; 2],
    last: [f64; 2],
    nv: usize,
}

/// Outcome of one solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeelSolution {
    /// Heel-spring angles [left, right] (rad).
    pub angle: [f64; 2],
    /// Heel-spring rates [left, right] (rad/s).
    pub rate: [f64; 2],
    /// The solve converged (residual ≤ 0.1 mm); otherwise the previous angles are returned.
    pub ok: bool,
}

impl HeelSolver {
    /// A solver for `cassie` (heel indices from the model).
    pub fn new(cassie: &Cassie) -> Self {
        let heel_v = cassie.heel_spring_v;
        let nq = cassie.model.nq;
        let mut q = vec![0.0; nq];
        q[3] = 1.0;
        Self { data: Data::new(&cassie.model), q, heel_q: heel_v.map(|v| v + 1), heel_v, last: [0.0; 2], nv: cassie.model.nv }
    }

    /// Solves both heels. `joint_position` and `joint_velocity` are the 16 joints in model order
    /// (heel entries ignored); the base is placed at the origin (the rod does not depend on it).
    pub fn solve(&mut self, cassie: &Cassie, joint_position: &[f64; 16], joint_velocity: &[f64; 16]) -> HeelSolution {
        let model = &cassie.model;
        self.q[..7].copy_from_slice(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]);
        self.q[7..].copy_from_slice(joint_position);
        let mut heel = self.last;
        let mut ok = false;
        for _ in 0..=ITERATIONS {
            for k in 0..2 {
                self.q[self.heel_q[k]] = heel[k];
            }
            if forward_kinematics(model, &mut self.data, &self.q).is_err() || distance_constraints(model, &mut self.data).is_err() {
                break;
            }
            let r = [self.data.constraint_residual[0], self.data.constraint_residual[1]];
            if r[0].abs() <= MAX_RESIDUAL * 0.01 && r[1].abs() <= MAX_RESIDUAL * 0.01 {
                ok = true;
                break;
            }
            ok = r[0].abs() <= MAX_RESIDUAL && r[1].abs() <= MAX_RESIDUAL;
            for k in 0..2 {
                let d = self.data.constraint_jacobian[(k, self.heel_v[k])];
                if d.abs() > 1e-9 {
                    heel[k] = (heel[k] - r[k] / d).clamp(-0.5, 0.5);
                }
            }
        }
        if !ok || !heel.iter().all(|h| h.is_finite()) {
            return HeelSolution { angle: self.last, rate: [0.0; 2], ok: false };
        }
        // Rates: J_h[k, heel] θ̇_heel = −Σ_{j ≠ heel, joints} J_h[k, j] q̇_j (the base cancels).
        let mut rate = [0.0; 2];
        for k in 0..2 {
            let mut s = 0.0;
            for j in 6..self.nv {
                if j != self.heel_v[k] {
                    s += self.data.constraint_jacobian[(k, j)] * joint_velocity[j - 6];
                }
            }
            let d = self.data.constraint_jacobian[(k, self.heel_v[k])];
            rate[k] = if d.abs() > 1e-9 { -s / d } else { 0.0 };
        }
        self.last = heel;
        HeelSolution { angle: heel, rate, ok: true }
    }

    /// Joint indices (0..16) of the heel springs [left, right].
    pub fn joint_indices(&self) -> [usize; 2] {
        self.heel_v.map(|v| v - 6)
    }
}
