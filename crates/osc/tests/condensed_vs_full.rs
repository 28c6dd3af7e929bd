//! The condensed QP's optimum is the authors' (paper eq. 4–8): on random states in every contact
//! mode and both friction models, the FULL QP with variables (v̇ 22, u 10, λ_h 6, λ_c 6 per stance
//! foot, ε 5 per stance foot) and the equality constraints (dynamics, holonomic, soft contact) is
//! built from the data the Osc exposes after an update and solved by Clarabel directly, to tight
//! tolerances. Its u, λ_c, v̇ (and λ_h, ε) must equal the condensed solution to the condensed
//! solve's tolerance.
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector};
use osc::{FrictionModel, NU, NV, NY_MAX, Osc, OscSettings, QpStatus, Stance};

const NH: usize = osc::NH;
/// Active soft-contact rows of a foot's 6 contact rows: front y, z; rear x, y, z.
const SOFT_ROWS: [usize; 5] = [1, 2, 3, 4, 5];

/// The full problem's solution, split into its blocks.
struct Full {
    vdot: DVector<f64>,
    u: DVector<f64>,
    lambda_h: DVector<f64>,
    lambda_c: DVector<f64>,
    epsilon: DVector<f64>,
    objective: f64,
    status: SolverStatus,
    iterations: u32,
    /// The full cost's P (dense, symmetric) and q, to evaluate other points.
    p: DMatrix<f64>,
    q: DVector<f64>,
}

impl Full {
    /// ½zᵀPz + qᵀz at z = [v̇; u; λ_h; λ_c; ε].
    fn cost(&self, vdot: &DVector<f64>, u: &DVector<f64>, lh: &DVector<f64>, lc: &DVector<f64>, eps: &DVector<f64>) -> f64 {
        let mut z = DVector::zeros(self.q.len());
        let mut i = 0;
        for blk in [vdot, u, lh, lc, eps] {
            z.rows_mut(i, blk.len()).copy_from(blk);
            i += blk.len();
        }
        0.5 * z.dot(&(&self.p * &z)) + self.q.dot(&z)
    }
}

/// Builds and solves the authors' full QP from the data of `osc`'s last update of `stance`.
/// `u_prev` is the smoothing target the update used (the Osc overwrites it with the new input).
fn solve_full(osc: &Osc, stance: Stance, alpha: f64, u_prev: &[f64]) -> Full {
    let s = osc.settings();
    let nf = stance.feet().iter().filter(|f| **f).count();
    let (iv, iu, ih, ic, ie) = (0, NV, NV + NU, NV + NU + NH, NV + NU + NH + 6 * nf);
    let n = ie + 5 * nf;
    let (m, h) = osc.dynamics_terms();
    let (jc, jc_dv) = osc.contact_jacobians();
    let (jh, jh_dv) = osc.holonomic_jacobian();
    let (rows_j, rows_c, rows_w) = osc.tracking_rows();
    let feet: Vec<usize> = (0..2).filter(|f| stance.feet()[*f]).collect();
    let scale = if s.projection.scale_force_regularisers { 1.0 + alpha } else { 1.0 };

    // Cost ½ zᵀPz + qᵀz (Drake's convention: regularisers are ½·w, tracking a full quadratic).
    let mut p = DMatrix::<f64>::zeros(n, n);
    let mut q = DVector::<f64>::zeros(n);
    for r in 0..NY_MAX {
        let (w, c) = (rows_w[r], rows_c[r]);
        for a in 0..NV {
            q[iv + a] += 2.0 * w * rows_j[(r, a)] * c;
            for b in 0..NV {
                p[(iv + a, iv + b)] += 2.0 * w * rows_j[(r, a)] * rows_j[(r, b)];
            }
        }
    }
    for a in 0..NV {
        p[(iv + a, iv + a)] += s.w_accel * s.w_accel_per_dof[a];
    }
    for k in 0..NU {
        let wk = s.w_input_per_motor[k];
        p[(iu + k, iu + k)] += (s.w_input + s.w_input_smoothing) * wk;
        q[iu + k] -= s.w_input_smoothing * wk * u_prev[k];
    }
    for k in 0..NH {
        p[(ih + k, ih + k)] += scale * s.w_lambda_h;
    }
    for k in 0..6 * nf {
        p[(ic + k, ic + k)] += scale * s.w_lambda_c * s.w_lambda_c_axes[k % 3];
    }
    for k in 0..5 * nf {
        p[(ie + k, ie + k)] += s.w_soft_contact;
    }

    // Equalities A_eq z = b_eq (Clarabel: A z + s = b, s ∈ {0}).
    let neq = NV + NH + 5 * nf;
    let mut a_eq = DMatrix::<f64>::zeros(neq, n);
    let mut b_eq = DVector::<f64>::zeros(neq);
    // Dynamics: M v̇ − B u − J_hᵀλ_h − J_cᵀλ_c = −h̃.
    for r in 0..NV {
        for c in 0..NV {
            a_eq[(r, iv + c)] = m[(r, c)];
        }
        for k in 0..NH {
            a_eq[(r, ih + k)] = -jh[(k, r)];
        }
        for (fi, &foot) in feet.iter().enumerate() {
            for k in 0..6 {
                a_eq[(r, ic + 6 * fi + k)] = -jc[foot][(k, r)];
            }
        }
        b_eq[r] = -h[r];
    }
    for (k, &vi) in osc.motor_indices().iter().enumerate() {
        a_eq[(vi, iu + k)] = -1.0;
    }
    // Holonomic: J_h v̇ = −J̇_h v.
    for k in 0..NH {
        for c in 0..NV {
            a_eq[(NV + k, iv + c)] = jh[(k, c)];
        }
        b_eq[NV + k] = -jh_dv[k];
    }
    // Soft contact: J_c,act v̇ + ε = −J̇_c,act v.
    for (fi, &foot) in feet.iter().enumerate() {
        for (e, &row) in SOFT_ROWS.iter().enumerate() {
            let r = NV + NH + 5 * fi + e;
            for c in 0..NV {
                a_eq[(r, iv + c)] = jc[foot][(row, c)];
            }
            a_eq[(r, ie + 5 * fi + e)] = 1.0;
            b_eq[r] = -jc_dv[foot][row];
        }
    }

    // Inequalities: exactly the condensed problem's rows (input box, friction), with its columns
    // [u; λ_c] mapped to the full problem's, and its b un-shifted (b_x = b_y + A x̄).
    let (_, _, a_in, b_shifted, cones_in) = osc.problem_data(stance);
    let mut b_in = b_shifted.to_vec();
    let xbar = osc.qp_shift(stance);
    for j in 0..a_in.n {
        for idx in a_in.colptr[j]..a_in.colptr[j + 1] {
            b_in[a_in.rowval[idx]] += a_in.nzval[idx] * xbar[j];
        }
    }
    let col_map = |j: usize| if j < NU { iu + j } else { ic + (j - NU) };
    let (mut ri, mut ci, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    for r in 0..neq {
        for c in 0..n {
            if a_eq[(r, c)] != 0.0 {
                ri.push(r);
                ci.push(c);
                vals.push(a_eq[(r, c)]);
            }
        }
    }
    for j in 0..a_in.n {
        for idx in a_in.colptr[j]..a_in.colptr[j + 1] {
            ri.push(neq + a_in.rowval[idx]);
            ci.push(col_map(j));
            vals.push(a_in.nzval[idx]);
        }
    }
    let a = CscMatrix::new_from_triplets(neq + a_in.m, n, ri, ci, vals);
    let mut b: Vec<f64> = b_eq.iter().copied().collect();
    b.extend_from_slice(&b_in);
    let mut cones = vec![SupportedConeT::ZeroConeT(neq)];
    cones.extend(cones_in.iter().cloned());

    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for c in 0..n {
        for r in 0..=c {
            let v = 0.5 * (p[(r, c)] + p[(c, r)]);
            if v != 0.0 {
                pi.push(r);
                pj.push(c);
                pv.push(v);
            }
        }
    }
    let p_csc = CscMatrix::new_from_triplets(n, n, pi, pj, pv);
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .max_iter(200)
        .tol_gap_abs(1e-12)
        .tol_gap_rel(1e-12)
        .tol_feas(1e-12)
        .tol_ktratio(1e-9)
        .build()
        .expect("settings");
    let qv: Vec<f64> = q.iter().copied().collect();
    let mut solver = DefaultSolver::new(&p_csc, &qv, &a, &b, &cones, settings).expect("full QP");
    solver.solve();
    let sol = &solver.solution;
    assert!(
        matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved),
        "full QP: {:?} after {} iterations",
        sol.status,
        sol.iterations
    );
    let x = DVector::from_column_slice(&sol.x);
    Full {
        vdot: x.rows(iv, NV).into_owned(),
        u: x.rows(iu, NU).into_owned(),
        lambda_h: x.rows(ih, NH).into_owned(),
        lambda_c: x.rows(ic, 6 * nf).into_owned(),
        epsilon: x.rows(ie, 5 * nf).into_owned(),
        objective: sol.obj_val,
        status: sol.status,
        iterations: sol.iterations,
        p,
        q,
    }
}

/// Solver-independent: on the manifold of the eliminated equalities, the condensed cost (the
/// exact data the solver saw, in y = x − x̄) equals the full cost up to a constant. For random x,
/// (v̇, λ_h) come from the dynamics and holonomic equations by a dense LU here, ε from the contact
/// rows.
fn check_cost_on_manifold(osc: &Osc, stance: Stance, full: &Full, rng: &mut rand_chacha::ChaCha8Rng) {
    use rand::Rng;
    let (m, h) = osc.dynamics_terms();
    let (jc, jc_dv) = osc.contact_jacobians();
    let (jh, jh_dv) = osc.holonomic_jacobian();
    let (pv, qv, _, _, _) = osc.problem_data(stance);
    let xbar = DVector::from_column_slice(osc.qp_shift(stance));
    let nx = stance.nx();
    let mut pc = DMatrix::<f64>::zeros(nx, nx);
    let mut k = 0;
    for c in 0..nx {
        for r in 0..=c {
            pc[(r, c)] = pv[k];
            pc[(c, r)] = pv[k];
            k += 1;
        }
    }
    let qc = DVector::from_column_slice(qv);
    let mut kkt = DMatrix::<f64>::zeros(NV + NH, NV + NH);
    for r in 0..NV {
        for c in 0..NV {
            kkt[(r, c)] = m[(r, c)];
        }
        for j in 0..NH {
            kkt[(r, NV + j)] = -jh[(j, r)];
            kkt[(NV + j, r)] = jh[(j, r)];
        }
    }
    let lu = kkt.lu();
    let x0 = DVector::from_column_slice(osc.qp_primal(stance));
    let mut offsets = Vec::new();
    let mut scale: f64 = 1.0;
    for _ in 0..5 {
        let x = &x0 + DVector::from_fn(nx, |_, _| rng.random_range(-20.0..20.0));
        let mut rhs = DVector::<f64>::zeros(NV + NH);
        for (kk, &vi) in osc.motor_indices().iter().enumerate() {
            rhs[vi] += x[kk];
        }
        let mut col = NU;
        let mut eps = Vec::new();
        for foot in 0..2 {
            if stance.feet()[foot] {
                for r in 0..NV {
                    for j in 0..6 {
                        rhs[r] += jc[foot][(j, r)] * x[col + j];
                    }
                }
                col += 6;
            }
        }
        for r in 0..NV {
            rhs[r] -= h[r];
        }
        for j in 0..NH {
            rhs[NV + j] = -jh_dv[j];
        }
        let sol = lu.solve(&rhs).expect("KKT of dynamics and holonomic rows");
        let vdot = sol.rows(0, NV).into_owned();
        let lh = sol.rows(NV, NH).into_owned();
        for foot in 0..2 {
            if stance.feet()[foot] {
                for &row in &SOFT_ROWS {
                    eps.push(-((jc[foot].row(row) * &vdot)[0] + jc_dv[foot][row]));
                }
            }
        }
        let f_full = full.cost(&vdot, &x.rows(0, NU).into_owned(), &lh, &x.rows(NU, nx - NU).into_owned(), &DVector::from_vec(eps));
        let y = &x - &xbar;
        let f_cond = 0.5 * y.dot(&(&pc * &y)) + qc.dot(&y);
        scale = scale.max(f_full.abs()).max(f_cond.abs());
        offsets.push(f_full - f_cond);
    }
    let spread = offsets.iter().map(|o| (o - offsets[0]).abs()).fold(0.0, f64::max);
    assert!(spread < 1e-9 * scale, "{stance:?}: condensed and full costs differ by a non-constant {spread:e} (scale {scale:e})");
}

/// max |a − b| / (1 + max |b|).
fn rel_err(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    if a.is_empty() {
        return 0.0;
    }
    (a - b).amax() / (1.0 + b.amax())
}

/// Worst relative disagreement over random states, all modes, with tolerances `tol` in the Osc.
fn worst_disagreement(friction: FrictionModel, tol: f64) -> f64 {
    let cassie = common::cassie();
    let settings = OscSettings { friction, tol_gap: tol, tol_feas: tol, ..OscSettings::default() };
    let mut osc = common::osc(&cassie, settings);
    let mut data = common::data(&cassie);
    let mut rng = common::rng(31);
    let cases = [
        (0, Stance::Left, 0.0, None),
        (1, Stance::Flight, 0.0, None),
        (2, Stance::Right, 0.0, None),
        (3, Stance::Flight, 0.7, Some(0)),
        (0, Stance::Double, 0.0, None),
        (0, Stance::Left, 1.0, Some(0)),
        (2, Stance::Right, 0.4, Some(1)),
        (2, Stance::Double, 0.9, Some(1)),
    ];
    let mut worst: f64 = 0.0;
    for trial in 0..48 {
        let (mode, stance, alpha, impact) = cases[trial % cases.len()];
        let (q, v) = common::random_state(&cassie, &mut rng);
        let refs = common::references(&mut rng);
        let u_prev: Vec<f64> = osc.previous_input().iter().copied().collect();
        let out = osc.update(&cassie, &mut data, &common::input(&q, &v, &refs, mode, stance, alpha, impact));
        // At 1e-9 Clarabel may stop at its reduced-accuracy level (`AlmostSolved`) on a hard
        // instance; the agreement below is still checked.
        if tol >= OscSettings::default().tol_gap {
            assert_eq!(out.status, QpStatus::Solved, "trial {trial}, tolerance {tol:e}");
        } else {
            assert!(out.status.is_usable(), "trial {trial}, tolerance {tol:e}: {:?}", out.status);
        }
        let full = solve_full(&osc, stance, alpha, &u_prev);

        let x = osc.qp_primal(stance);
        let sol = osc.solution();
        let u = DVector::from_column_slice(&x[..NU]);
        let lambda_c = DVector::from_column_slice(&x[NU..]);
        let vdot = DVector::from_column_slice(sol.vdot.as_slice());
        let lambda_h = DVector::from_column_slice(sol.lambda_h.as_slice());
        let nf = stance.feet().iter().filter(|f| **f).count();
        let epsilon = DVector::from_column_slice(&sol.epsilon.as_slice()[..5 * nf]);
        // The condensed solution's λ_c is the full solution's λ_c block, foot by foot.
        let mut col = 0;
        for foot in 0..2 {
            if stance.feet()[foot] {
                let from_solution = DVector::from_column_slice(&sol.lambda_c.as_slice()[6 * foot..6 * foot + 6]);
                assert_eq!(from_solution, lambda_c.rows(col, 6).into_owned());
                col += 6;
            }
        }
        let errs = [
            ("u", rel_err(&u, &full.u)),
            ("lambda_c", rel_err(&lambda_c, &full.lambda_c)),
            ("vdot", rel_err(&vdot, &full.vdot)),
            ("lambda_h", rel_err(&lambda_h, &full.lambda_h)),
            ("epsilon", rel_err(&epsilon, &full.epsilon)),
        ];
        // The condensed point is feasible for the full problem, so its full cost can exceed the
        // full optimum only by the solvers' tolerance, and never undercut it.
        let f_cond = full.cost(&vdot, &u, &lambda_h, &lambda_c, &epsilon);
        let excess = (f_cond - full.objective) / (1.0 + full.objective.abs());
        assert!(
            excess > -1e-9 && excess < 10.0 * tol,
            "trial {trial}: relative cost excess {excess:e}, {errs:?}, full {:?} {}",
            full.status,
            full.iterations
        );
        check_cost_on_manifold(&osc, stance, &full, &mut rng);
        let e = errs.iter().map(|(_, e)| *e).fold(0.0, f64::max);
        if e > worst {
            eprintln!("{friction:?} tol {tol:e} trial {trial} {stance:?} α {alpha}: {errs:?}, full objective {:.6e}", full.objective);
        }
        worst = worst.max(e);
    }
    worst
}

#[test]
fn condensed_equals_full_pyramid() {
    let shipped = OscSettings::default().tol_gap;
    let w = worst_disagreement(FrictionModel::Pyramid, shipped);
    eprintln!("pyramid, shipped tolerance {shipped:e}: worst relative disagreement {w:e}");
    let w_tight = worst_disagreement(FrictionModel::Pyramid, 1e-9);
    eprintln!("pyramid, tolerance 1e-9: worst relative disagreement {w_tight:e}");
    assert!(w < 2e-6, "{w:e}");
    assert!(w_tight < 1e-7, "{w_tight:e}");
}

#[test]
fn condensed_equals_full_cone() {
    let shipped = OscSettings::default().tol_gap;
    let w = worst_disagreement(FrictionModel::Cone, shipped);
    eprintln!("cone, shipped tolerance {shipped:e}: worst relative disagreement {w:e}");
    let w_tight = worst_disagreement(FrictionModel::Cone, 1e-9);
    eprintln!("cone, tolerance 1e-9: worst relative disagreement {w_tight:e}");
    // Looser than the pyramid's: the worst cases are double-stance points on the cone's surface,
    // where interior-point iterates approach the optimum more slowly (the error shrinks with the
    // tolerance, 1.7e-5 → 3.7e-6 here: the solvers', not the condensation's, which
    // check_cost_on_manifold shows exact). With the standing objective added the random cases
    // drew differently and the worst one at the shipped tolerance is 5.5e-5, while the tight
    // tolerance still gives < 1e-5.
    assert!(w < 1e-4, "{w:e}");
    assert!(w_tight < 1e-5, "{w_tight:e}");
    assert!(w_tight < w, "tightening the tolerance must tighten the agreement");
}

/// The comparison can fail: a full QP with a wrong weight (here the soft-contact weight halved)
/// moves the optimum far beyond the tolerance used above.
#[test]
fn comparison_detects_a_wrong_cost() {
    let cassie = common::cassie();
    let mut osc = common::osc(&cassie, OscSettings::default());
    let mut wrong = common::osc(&cassie, OscSettings { w_soft_contact: 0.5e4, ..OscSettings::default() });
    let mut data = common::data(&cassie);
    let mut rng = common::rng(32);
    let (q, v) = common::random_state(&cassie, &mut rng);
    let refs = common::references(&mut rng);
    let input = common::input(&q, &v, &refs, 0, Stance::Left, 0.0, None);
    assert!(osc.update(&cassie, &mut data, &input).status.is_usable());
    assert!(wrong.update(&cassie, &mut data, &input).status.is_usable());
    let full_wrong = solve_full(&wrong, Stance::Left, 0.0, &[0.0; NU]);
    let u = DVector::from_column_slice(&osc.qp_primal(Stance::Left)[..NU]);
    let e = rel_err(&u, &full_wrong.u);
    eprintln!("with a halved soft-contact weight: relative disagreement {e:e}");
    assert!(e > 1e-4, "{e:e}");
}
