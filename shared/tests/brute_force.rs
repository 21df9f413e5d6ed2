//! Branch and bound against brute force: every binary assignment enumerated, one QP each.
//!
//! The enumeration writes each assignment's QP directly from the formulation (the logic
//! as plain bounds, no big-M, no presolve), so it shares nothing with the MLD builder or
//! the search but the clarabel engine.

use platoon_shared::corpus as common;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use platoon_shared::miqp::{solve_step, solve_step_reference, SearchStatus, SolveOptions};
use platoon_shared::step::check::{verify, FEASIBILITY_TOLERANCE};
use platoon_shared::step::reach::BigM;
use platoon_shared::step::StepInstance;

/// A row `terms . x (= or <=) rhs` over the variables' indices.
type Row = (Vec<(usize, f64)>, f64);

/// The variables of one assignment's QP: u(0..n-1), then per k = 1..n: dd, dv, a, v.
#[derive(Clone, Copy)]
struct Vars {
    n: usize,
}

impl Vars {
    /// Number of variables.
    fn count(self) -> usize {
        5 * self.n
    }

    /// Input u(k).
    fn u(self, k: usize) -> usize {
        k
    }

    /// State component `c` (dd, dv, a, v) at step k >= 1.
    fn s(self, k: usize, c: usize) -> usize {
        self.n + 4 * (k - 1) + c
    }
}

/// Minimum over one assignment; `None` if that assignment is infeasible.
fn fixed_qp(inst: &StepInstance, xi_e: &[u8], xi_v: &[u8], level: &[usize]) -> Option<f64> {
    let p = &inst.params;
    let n = p.horizon;
    let ln_pi: f64 = (0..n).map(|k| inst.probs[k][level[k]].ln()).sum();
    if ln_pi < p.ln_p_hat {
        return None;
    }
    let vars = Vars { n };
    let eq = dynamics_rows(inst, vars, level);
    let mut le = state_rows(inst, vars);
    mode_rows(inst, vars, xi_e, xi_v, &mut le);
    input_rows(inst, vars, xi_e, xi_v, &mut le);
    let obj = solve(inst, vars, &eq, &le)?;
    Some(obj - p.q_prob * ln_pi)
}

/// The dynamics from the measurement with the levels `level`, four equalities per step.
fn dynamics_rows(inst: &StepInstance, vars: Vars, level: &[usize]) -> Vec<Row> {
    let p = &inst.params;
    let (u, s) = (|k| vars.u(k), |k, c| vars.s(k, c));
    let x0 = [inst.x0[0], inst.x0[1], inst.x0[2], inst.v0];
    // state (k, c) as either a variable or a constant (k = 0)
    let term = |k: usize, c: usize, coef: f64, row: &mut Vec<(usize, f64)>, rhs: &mut f64| {
        if k == 0 {
            *rhs -= coef * x0[c];
        } else {
            row.push((s(k, c), coef));
        }
    };
    let mut eq: Vec<Row> = Vec::new();
    for k in 0..p.horizon {
        let mut r = vec![(s(k + 1, 0), 1.0)];
        let mut b = 0.0;
        term(k, 0, -1.0, &mut r, &mut b);
        term(k, 1, -p.ts, &mut r, &mut b);
        term(k, 2, p.tau * p.ts, &mut r, &mut b);
        eq.push((r, b));
        let mut r = vec![(s(k + 1, 1), 1.0)];
        let mut b = p.ts * inst.pred_accel[k] + inst.levels[k][level[k]];
        term(k, 1, -1.0, &mut r, &mut b);
        term(k, 2, p.ts, &mut r, &mut b);
        eq.push((r, b));
        let mut r = vec![(s(k + 1, 2), 1.0), (u(k), -p.ts * p.f)];
        let mut b = 0.0;
        term(k, 2, -(1.0 - p.ts * p.f), &mut r, &mut b);
        eq.push((r, b));
        let mut r = vec![(s(k + 1, 3), 1.0)];
        let mut b = 0.0;
        term(k, 3, -1.0, &mut r, &mut b);
        term(k, 2, -p.ts, &mut r, &mut b);
        eq.push((r, b));
    }
    eq
}

/// The state bounds and the gap, k = 1..n.
fn state_rows(inst: &StepInstance, vars: Vars) -> Vec<Row> {
    let p = &inst.params;
    let s = |k, c| vars.s(k, c);
    let mut le: Vec<Row> = Vec::new();
    for k in 1..=p.horizon {
        le.push((vec![(s(k, 2), 1.0)], p.a_max));
        le.push((vec![(s(k, 2), -1.0)], -p.a_min));
        le.push((vec![(s(k, 3), 1.0)], p.v_max));
        le.push((vec![(s(k, 3), -1.0)], 0.0));
        le.push((vec![(s(k, 0), -1.0), (s(k, 3), -p.tau)], p.d_standstill));
    }
    le
}

/// The modes of the assignment as plain bounds, k = 1..n-1, outside the epsilon band.
fn mode_rows(inst: &StepInstance, vars: Vars, xi_e: &[u8], xi_v: &[u8], le: &mut Vec<Row>) {
    let p = &inst.params;
    let s = |k, c| vars.s(k, c);
    for k in 1..p.horizon {
        if xi_e[k] == 1 {
            le.push((vec![(s(k, 0), 1.0)], -p.d_min));
        } else {
            le.push((vec![(s(k, 0), -1.0)], p.d_min - p.eps));
        }
        if xi_v[k] == 1 {
            le.push((vec![(s(k, 3), -1.0)], -(p.v_low + p.eps)));
        } else {
            le.push((vec![(s(k, 3), 1.0)], p.v_low));
        }
    }
}

/// The input bounds, the emergency bound and the rate limits (relaxed around
/// emergency braking), k = 0..n-1.
fn input_rows(inst: &StepInstance, vars: Vars, xi_e: &[u8], xi_v: &[u8], le: &mut Vec<Row>) {
    let p = &inst.params;
    let u = |k| vars.u(k);
    let (e0, v0, _) = inst.measured_modes();
    let big_e = |k: usize| -> u8 {
        if k == 0 {
            u8::from(e0 && v0)
        } else {
            xi_e[k] & xi_v[k]
        }
    };
    for k in 0..p.horizon {
        le.push((vec![(u(k), -1.0)], -p.u_min));
        le.push((
            vec![(u(k), 1.0)],
            if big_e(k) == 1 { p.u_min } else { p.u_max },
        ));
        let before = if k == 0 { inst.xi_e_prev } else { big_e(k - 1) };
        let relax = (p.u_max - p.u_min) * f64::from(big_e(k) + before);
        let (mut up, mut down) = (vec![(u(k), 1.0)], vec![(u(k), -1.0)]);
        let (mut bu, mut bd) = (p.ts * p.jerk_max() + relax, -(p.ts * p.jerk_min() - relax));
        if k == 0 {
            bu += inst.u_prev;
            bd -= inst.u_prev;
        } else {
            up.push((u(k - 1), -1.0));
            down.push((u(k - 1), 1.0));
        }
        le.push((up, bu));
        le.push((down, bd));
    }
}

/// The minimum of the state cost subject to `eq` and `le`, by clarabel; `None` unless
/// it is solved.
fn solve(inst: &StepInstance, vars: Vars, eq: &[Row], le: &[Row]) -> Option<f64> {
    let p = &inst.params;
    let (n, nv) = (vars.n, vars.count());
    let s = |k, c| vars.s(k, c);
    let (mut ri, mut ci, mut vi, mut b) = (vec![], vec![], vec![], vec![]);
    for (r, (terms, rhs)) in eq.iter().chain(le).enumerate() {
        for &(c, v) in terms {
            ri.push(r);
            ci.push(c);
            vi.push(v);
        }
        b.push(*rhs);
    }
    let a = CscMatrix::new_from_triplets(b.len(), nv, ri, ci, vi);
    let diag: Vec<usize> = (1..=n).flat_map(|k| [s(k, 0), s(k, 1), s(k, 2)]).collect();
    let weights: Vec<f64> = (1..=n).flat_map(|_| p.q_diag.map(|q| 2.0 * q)).collect();
    let pm = CscMatrix::new_from_triplets(nv, nv, diag.clone(), diag, weights);
    let cones = [
        SupportedConeT::ZeroConeT(eq.len()),
        SupportedConeT::NonnegativeConeT(le.len()),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .tol_gap_abs(1e-11)
        .tol_gap_rel(1e-11)
        .tol_feas(1e-11)
        .max_iter(400)
        .build()
        .unwrap();
    let mut solver = DefaultSolver::new(&pm, &vec![0.0; nv], &a, &b, &cones, settings).unwrap();
    solver.solve();
    match solver.solution.status {
        SolverStatus::Solved | SolverStatus::AlmostSolved => Some(solver.solution.obj_val),
        _ => None,
    }
}

/// The optimum over every assignment, `None` if none is feasible.
fn brute_force(inst: &StepInstance) -> Option<f64> {
    let n = inst.horizon();
    let flags = 2 * (n - 1);
    let mut best: Option<f64> = None;
    let (e0, v0, _) = inst.measured_modes();
    let level_counts: Vec<usize> = inst.levels.iter().map(Vec::len).collect();
    let combos: usize = level_counts.iter().product();
    for bits in 0..(1u32 << flags) {
        let mut xi_e = vec![u8::from(e0)];
        let mut xi_v = vec![u8::from(v0)];
        for k in 1..n {
            xi_e.push(((bits >> (2 * (k - 1))) & 1) as u8);
            xi_v.push(((bits >> (2 * (k - 1) + 1)) & 1) as u8);
        }
        for mut c in 0..combos {
            let level: Vec<usize> = level_counts
                .iter()
                .map(|&m| {
                    let j = c % m;
                    c /= m;
                    j
                })
                .collect();
            if let Some(obj) = fixed_qp(inst, &xi_e, &xi_v, &level) {
                best = Some(best.map_or(obj, |b: f64| b.min(obj)));
            }
        }
    }
    best
}

fn compare(instances: &[StepInstance]) {
    let mut feasible = 0;
    let mut infeasible = 0;
    for (i, inst) in instances.iter().enumerate() {
        inst.validate().unwrap();
        let reference = brute_force(inst);
        // Both node engines: the fast active-set path and clarabel on every node.
        let fast = solve_step(inst, &SolveOptions::default());
        let slow = solve_step_reference(inst, &SolveOptions::default());
        for (engine, out) in [("fast", fast), ("reference", slow)] {
            match reference {
                None => {
                    assert_eq!(
                        out.status,
                        SearchStatus::Infeasible,
                        "{engine} instance {i}: {inst:?}"
                    );
                    infeasible += 1;
                }
                Some(best) => {
                    assert_eq!(
                        out.status,
                        SearchStatus::Optimal,
                        "{engine} instance {i}: {inst:?}"
                    );
                    let sol = out.solution.unwrap();
                    let obj = verify(inst, &sol, FEASIBILITY_TOLERANCE).unwrap();
                    let rel = (obj - best).abs() / best.abs().max(1.0);
                    assert!(
                        rel <= 1e-7,
                        "{engine} instance {i}: B&B {obj} vs brute force {best}; {inst:?}"
                    );
                    feasible += 1;
                }
            }
        }
    }
    eprintln!("{feasible} feasible, {infeasible} infeasible (counted once per engine)");
    assert!(
        feasible >= instances.len(),
        "the corpus should be mostly feasible"
    );
    assert!(
        infeasible >= 2,
        "the corpus should contain infeasible instances"
    );
}

#[test]
fn horizon_3_with_3_levels_matches_brute_force() {
    compare(&common::corpus(3, 120, 3, 3));
}

#[test]
fn horizon_4_with_2_levels_matches_brute_force() {
    compare(&common::corpus(4, 110, 4, 2));
}

#[test]
fn loose_big_m_gives_the_same_optimum_as_tight() {
    let corpus = common::corpus(77, 60, 7, 3);
    for (i, inst) in corpus.iter().enumerate() {
        let tight = solve_step(inst, &SolveOptions::default());
        let loose = solve_step(
            inst,
            &SolveOptions {
                big_m: BigM::Loose(1e4),
                ..Default::default()
            },
        );
        assert_eq!(tight.status, loose.status, "instance {i}");
        if let (Some(a), Some(b)) = (tight.solution, loose.solution) {
            let rel = (a.objective - b.objective).abs() / a.objective.abs().max(1.0);
            assert!(
                rel <= 1e-7,
                "instance {i}: tight {} loose {}",
                a.objective,
                b.objective
            );
        }
    }
}
