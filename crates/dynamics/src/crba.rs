//! Composite rigid body algorithm: the joint-space mass matrix M(q), armature included.

use nalgebra::DMatrix;

use crate::data::Data;
use crate::error::StateError;
use crate::kinematics::forward_kinematics;
use crate::model::Model;
use crate::rnea::update_body_inertias;

/// Mass matrix M(q) (dim nv × nv, kg·m² / kg), in the velocity coordinates of the model (base:
/// world linear, body angular), including each dof's armature. Writes `data.mass_matrix`.
pub fn crba<'a>(model: &Model, data: &'a mut Data, q: &[f64]) -> Result<&'a DMatrix<f64>, StateError> {
    forward_kinematics(model, data, q)?;
    update_body_inertias(model, data);
    crba_from_kinematics(model, data);
    Ok(&data.mass_matrix)
}

/// M(q) from placements and body inertias already in `data`.
pub(crate) fn crba_from_kinematics(model: &Model, data: &mut Data) {
    let nb = model.bodies.len();
    for i in 0..nb {
        data.composite[i] = data.inertia[i];
    }
    for i in (1..nb).rev() {
        let p = model.bodies[i].parent.unwrap_or(0);
        let c = data.composite[i];
        data.composite[p].add_assign(&c);
    }
    let r0 = data.body_rotation[0];
    let r0t = r0.transpose();
    let m = &mut data.mass_matrix;
    // Entries of joints on different branches are structurally zero.
    m.fill(0.0);
    for i in 1..nb {
        let b = &model.bodies[i];
        let iv = b.idx_v;
        let f = data.composite[i].mul_motion(&data.joint_motion[i]);
        m[(iv, iv)] = data.joint_motion[i].dot(&f) + model.dof[iv].armature;
        for &j in &b.support[1..b.support.len() - 1] {
            let jv = model.bodies[j].idx_v;
            let x = data.joint_motion[j].dot(&f);
            m[(jv, iv)] = x;
            m[(iv, jv)] = x;
        }
        // Base rows: translations (0, e_k) pair with the force, rotations (R e_k, 0) with the moment.
        let n_body = r0t * f.n;
        for k in 0..3 {
            m[(k, iv)] = f.f[k];
            m[(iv, k)] = f.f[k];
            m[(3 + k, iv)] = n_body[k];
            m[(iv, 3 + k)] = n_body[k];
        }
    }
    let c0 = data.composite[0];
    let hx = crate::spatial::skew(&c0.h);
    let m_rt = r0t * hx; // rotation rows, translation columns
    let m_rr = r0t * c0.i * r0;
    for r in 0..3 {
        for c in 0..3 {
            m[(r, c)] = if r == c { c0.m } else { 0.0 };
            m[(3 + r, c)] = m_rt[(r, c)];
            m[(c, 3 + r)] = m_rt[(r, c)];
            m[(3 + r, 3 + c)] = m_rr[(r, c)];
        }
    }
    for k in 0..6 {
        m[(k, k)] += model.dof[k].armature;
    }
}
