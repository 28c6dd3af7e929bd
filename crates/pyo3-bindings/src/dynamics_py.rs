//! `cassie_control.Dynamics`: the rigid-body dynamics of `crates/dynamics`.

use dynamics::{Cassie, Data};
use nalgebra::{DMatrix, Vector3};
use numpy::{PyArray1, PyArray2, PyReadonlyArrayDyn};
use pyo3::prelude::*;

use crate::errors::{ModelError, UnknownNameError, mat_to_py, state_err, vec_of};

/// A vector and a matrix returned to Python.
type VecMat<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// Cassie's rigid-body dynamics, from the shipped model or a given URDF.
#[pyclass(module = "cassie_control")]
pub struct Dynamics {
    pub(crate) cassie: Cassie,
    data: Data,
}

impl Dynamics {
    fn frame_point(&self, body: &str, point: &[f64; 3]) -> PyResult<(usize, Vector3<f64>)> {
        let model = &self.cassie.model;
        let f = model.frame_index(body).ok_or_else(|| UnknownNameError::new_err(format!("unknown body or frame `{body}`")))?;
        let fr = &model.frames[f];
        Ok((fr.body, fr.translation + fr.rotation * Vector3::from(*point)))
    }
    fn point3(point: &PyReadonlyArrayDyn<'_, f64>) -> PyResult<[f64; 3]> {
        let v = vec_of("point", point, 3)?;
        Ok([v[0], v[1], v[2]])
    }
}

#[pymethods]
impl Dynamics {
    /// Loads `urdf` (a path) with the shipped robot table, or the shipped model when None.
    #[new]
    #[pyo3(signature = (urdf=None))]
    fn new(urdf: Option<std::path::PathBuf>) -> PyResult<Self> {
        let cassie = match urdf {
            None => Cassie::shipped(),
            Some(p) => std::fs::read_to_string(&p)
                .map_err(|e| dynamics::ModelBuildError::Io { path: p.display().to_string(), reason: e.to_string() })
                .and_then(|text| Cassie::from_strs(&text, dynamics::cassie::SHIPPED_TABLE)),
        }
        .map_err(|e| ModelError::new_err(e.to_string()))?;
        let data = Data::new(&cassie.model);
        Ok(Dynamics { cassie, data })
    }

    /// Configuration dimension (23).
    #[getter]
    fn nq(&self) -> usize {
        self.cassie.model.nq
    }
    /// Velocity dimension (22).
    #[getter]
    fn nv(&self) -> usize {
        self.cassie.model.nv
    }
    /// The 16 joint names in velocity order (MuJoCo's order).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.cassie.model.joint_names.clone()
    }
    /// Names of all frames (links, contact points, imu).
    #[getter]
    fn frame_names(&self) -> Vec<String> {
        self.cassie.model.frames.iter().map(|f| f.name.clone()).collect()
    }
    /// Total mass (kg).
    #[getter]
    fn total_mass(&self) -> f64 {
        self.cassie.model.total_mass()
    }

    /// Mass matrix M(q), armature included: (nv, nv).
    fn mass_matrix<'py>(&mut self, py: Python<'py>, q: PyReadonlyArrayDyn<'py, f64>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        let m = dynamics::crba(&self.cassie.model, &mut self.data, &q).map_err(state_err)?;
        Ok(mat_to_py(py, m))
    }

    /// Bias forces h(q, v) = C(q, v) v + g(q) (MuJoCo's qfrc_bias): (nv,).
    fn bias<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArrayDyn<'py, f64>,
        v: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        let v = vec_of("v", &v, self.cassie.model.nv)?;
        let h = dynamics::nonlinear_effects(&self.cassie.model, &mut self.data, &q, &v).map_err(state_err)?;
        Ok(PyArray1::from_slice(py, h.as_slice()))
    }

    /// Gravity forces g(q): (nv,).
    fn gravity<'py>(&mut self, py: Python<'py>, q: PyReadonlyArrayDyn<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        let g = dynamics::gravity(&self.cassie.model, &mut self.data, &q).map_err(state_err)?;
        Ok(PyArray1::from_slice(py, g.as_slice()))
    }

    /// Inverse dynamics τ = M(q) a + h(q, v): (nv,).
    fn rnea<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArrayDyn<'py, f64>,
        v: PyReadonlyArrayDyn<'py, f64>,
        a: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let n = self.cassie.model.nv;
        let (q, v, a) = (vec_of("q", &q, self.cassie.model.nq)?, vec_of("v", &v, n)?, vec_of("a", &a, n)?);
        let tau = dynamics::rnea(&self.cassie.model, &mut self.data, &q, &v, &a).map_err(state_err)?;
        // RNEA has no armature; add it so that τ = M a + h with this class's M.
        let out: Vec<f64> = (0..n).map(|k| tau[k] + self.cassie.model.dof[k].armature * a[k]).collect();
        Ok(PyArray1::from_vec(py, out))
    }

    /// Spring and damper forces −k(q − q_ref) − b v (MuJoCo's qfrc_passive): (nv,).
    fn passive<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArrayDyn<'py, f64>,
        v: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        let v = vec_of("v", &v, self.cassie.model.nv)?;
        let t = dynamics::passive_forces(&self.cassie.model, &mut self.data, &q, &v).map_err(state_err)?;
        Ok(PyArray1::from_slice(py, t.as_slice()))
    }

    /// World pose of a body or frame: (position (3,), rotation (3, 3)).
    fn body_pose<'py>(&mut self, py: Python<'py>, body: &str, q: PyReadonlyArrayDyn<'py, f64>) -> PyResult<VecMat<'py>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        let f = self.cassie.model.frame_index(body).ok_or_else(|| UnknownNameError::new_err(format!("unknown body or frame `{body}`")))?;
        dynamics::forward_kinematics(&self.cassie.model, &mut self.data, &q).map_err(state_err)?;
        let (r, p) = dynamics::frame_placement(&self.cassie.model, &self.data, f).map_err(state_err)?;
        let rm = DMatrix::from_fn(3, 3, |i, j| r[(i, j)]);
        Ok((PyArray1::from_slice(py, p.as_slice()), mat_to_py(py, &rm)))
    }

    /// World-aligned linear Jacobian of `point` (in the frame of `body`): (3, nv), as mj_jac's jacp.
    fn point_jacobian<'py>(
        &mut self,
        py: Python<'py>,
        body: &str,
        point: PyReadonlyArrayDyn<'py, f64>,
        q: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        let (b, p) = self.frame_point(body, &Self::point3(&point)?)?;
        dynamics::forward_kinematics(&self.cassie.model, &mut self.data, &q).map_err(state_err)?;
        let mut j = DMatrix::zeros(3, self.cassie.model.nv);
        dynamics::point_jacobian(&self.cassie.model, &self.data, b, &p, &mut j).map_err(state_err)?;
        Ok(mat_to_py(py, &j))
    }

    /// J̇·v of `point` (in the frame of `body`): its world acceleration at zero v̇ (3,).
    fn point_jdot_v<'py>(
        &mut self,
        py: Python<'py>,
        body: &str,
        point: PyReadonlyArrayDyn<'py, f64>,
        q: PyReadonlyArrayDyn<'py, f64>,
        v: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        let v = vec_of("v", &v, self.cassie.model.nv)?;
        let (b, p) = self.frame_point(body, &Self::point3(&point)?)?;
        dynamics::forward_kinematics_vel(&self.cassie.model, &mut self.data, &q, &v).map_err(state_err)?;
        let a = dynamics::point_jdot_v(&self.cassie.model, &self.data, b, &p).map_err(state_err)?;
        Ok(PyArray1::from_slice(py, a.as_slice()))
    }

    /// Achilles-rod closures: (phi (2,) = rod length − 0.5012 m, J (2, nv)).
    fn loop_closure<'py>(&mut self, py: Python<'py>, q: PyReadonlyArrayDyn<'py, f64>) -> PyResult<VecMat<'py>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        dynamics::forward_kinematics(&self.cassie.model, &mut self.data, &q).map_err(state_err)?;
        dynamics::distance_constraints(&self.cassie.model, &mut self.data).map_err(state_err)?;
        Ok((PyArray1::from_slice(py, self.data.constraint_residual.as_slice()), mat_to_py(py, &self.data.constraint_jacobian)))
    }

    /// J̇_h·v of the achilles closures (2,).
    fn loop_closure_jdot_v<'py>(
        &mut self,
        py: Python<'py>,
        q: PyReadonlyArrayDyn<'py, f64>,
        v: PyReadonlyArrayDyn<'py, f64>,
    ) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        let v = vec_of("v", &v, self.cassie.model.nv)?;
        dynamics::forward_kinematics_vel(&self.cassie.model, &mut self.data, &q, &v).map_err(state_err)?;
        dynamics::distance_constraints(&self.cassie.model, &mut self.data).map_err(state_err)?;
        Ok(PyArray1::from_slice(py, self.data.constraint_jdot_v.as_slice()))
    }

    /// Centre of mass in world (3,).
    fn center_of_mass<'py>(&mut self, py: Python<'py>, q: PyReadonlyArrayDyn<'py, f64>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = vec_of("q", &q, self.cassie.model.nq)?;
        let c = dynamics::center_of_mass(&self.cassie.model, &mut self.data, &q).map_err(state_err)?;
        Ok(PyArray1::from_slice(py, c.as_slice()))
    }

    /// A named keyframe of the robot table, e.g. "stand" (23,).
    fn keyframe<'py>(&self, py: Python<'py>, name: &str) -> PyResult<Bound<'py, PyArray1<f64>>> {
        let q = self.cassie.keyframe(name).ok_or_else(|| UnknownNameError::new_err(format!("unknown keyframe `{name}`")))?;
        Ok(PyArray1::from_slice(py, q))
    }
}
