//! The step problem solved end to end: build, presolve, search, check.

use super::active_set_node::ActiveSetNode;
use super::bnb::{branch_and_bound, Candidates, SearchOptions, SearchStatus};
use super::clarabel_node::ClarabelNode;
use super::node::NodeQp;
use crate::step::check::{verify, FEASIBILITY_TOLERANCE};
use crate::step::mld::{build, MiqpProblem, Var};
use crate::step::reach::BigM;
use crate::step::{StepInstance, StepSolution};

/// Options of one step solve.
#[derive(Clone, Debug, PartialEq)]
pub struct SolveOptions {
    /// Search knobs (node budget, gaps).
    pub search: SearchOptions,
    /// Big-M policy (tight by default).
    pub big_m: BigM,
    /// A plan of inputs u(0..N-1) to try as the first incumbent (the previous tick's plan
    /// shifted by one step).
    pub warm_start: Option<Vec<f64>>,
}

impl Default for SolveOptions {
    fn default() -> Self {
        Self {
            search: SearchOptions::default(),
            big_m: BigM::Tight,
            warm_start: None,
        }
    }
}

/// Result of one step solve.
#[derive(Clone, Debug, PartialEq)]
pub struct StepOutcome {
    /// How the search ended.
    pub status: SearchStatus,
    /// The optimal (or, when the budget ran out, best found) plan.
    pub solution: Option<StepSolution>,
    /// Relaxations solved.
    pub nodes: u64,
    /// Relaxations the engine could not decide.
    pub engine_trouble: u64,
    /// Relaxations the fast engine handed to the reference engine.
    pub engine_fallbacks: u64,
}

/// What each branched binary stands for.
#[derive(Clone, Copy)]
enum Role {
    GapFlag(usize),
    SpeedFlag(usize),
    Level(usize, usize),
}

struct StepCandidates<'a> {
    inst: &'a StepInstance,
    problem: &'a MiqpProblem,
    roles: Vec<Role>,
    warm_start: Option<Vec<f64>>,
}

fn flag(v: Var, x: &[f64]) -> u8 {
    u8::from(v.value(x) >= 0.5)
}

fn argmax(values: impl Iterator<Item = f64>) -> usize {
    let mut best = (0, f64::NEG_INFINITY);
    for (j, v) in values.enumerate() {
        if v > best.1 {
            best = (j, v);
        }
    }
    best.0
}

impl StepCandidates<'_> {
    fn solution(&self, x: &[f64]) -> StepSolution {
        let l = &self.problem.layout;
        let n = self.inst.horizon();
        let u = l.u.iter().map(|v| v.value(x)).collect();
        let xi_e = (0..n).map(|k| flag(l.xi_e[k], x)).collect();
        let xi_v = (0..n).map(|k| flag(l.xi_v[k], x)).collect();
        let level =
            l.w.iter()
                .map(|step| argmax(step.iter().map(|v| v.value(x))))
                .collect();
        StepSolution::simulate(self.inst, u, xi_e, xi_v, level)
    }

    /// Binary values for the plan `u` with levels `level`: the modes its trajectory is in.
    fn binaries_for(&self, u: Vec<f64>, level: Vec<usize>) -> Vec<f64> {
        let n = self.inst.horizon();
        let p = &self.inst.params;
        let plan = StepSolution::simulate(self.inst, u, vec![0; n], vec![0; n], level);
        self.roles
            .iter()
            .map(|role| {
                let on = match *role {
                    Role::GapFlag(k) => plan.dd[k] + p.d_min <= 0.0,
                    Role::SpeedFlag(k) => plan.v[k] - p.v_low >= p.eps,
                    Role::Level(k, j) => plan.level[k] == j,
                };
                f64::from(u8::from(on))
            })
            .collect()
    }
}

impl Candidates for StepCandidates<'_> {
    fn accept(&mut self, x: &[f64]) -> Option<f64> {
        let sol = self.solution(x);
        verify(self.inst, &sol, FEASIBILITY_TOLERANCE).ok()
    }

    fn round(&mut self, x: &[f64]) -> Option<Vec<f64>> {
        let sol = self.solution(x);
        Some(self.binaries_for(sol.u, sol.level))
    }

    /// Explore first the side the relaxed trajectory itself is on: the mode its states
    /// are in, the most probable level. (A relaxation leans to 1/2 on binaries that carry
    /// no cost, so its own value is a poor guide.)
    fn prefer(&mut self, x: &[f64], binary: usize, _problem: &MiqpProblem) -> f64 {
        let l = &self.problem.layout;
        let p = &self.inst.params;
        let on = match self.roles[binary] {
            Role::GapFlag(k) => l.dd[k].value(x) + p.d_min <= 0.0,
            Role::SpeedFlag(k) => l.v[k].value(x) - p.v_low >= p.eps,
            Role::Level(k, j) => argmax(self.inst.probs[k].iter().copied()) == j,
        };
        f64::from(u8::from(on))
    }

    fn initial(&mut self) -> Option<Vec<f64>> {
        let u = self.warm_start.take()?;
        if u.len() != self.inst.horizon() || u.iter().any(|x| !x.is_finite()) {
            return None;
        }
        // The most probable level of every step (the lowest index on ties).
        let level = self
            .inst
            .probs
            .iter()
            .map(|p| argmax(p.iter().copied()))
            .collect();
        Some(self.binaries_for(u, level))
    }
}

/// Solves `inst` with the fast engine: the warm-started dual active-set QP on the
/// condensed problem, with clarabel as its fallback. The instance must be valid.
pub fn solve_step(inst: &StepInstance, options: &SolveOptions) -> StepOutcome {
    let problem = build(inst, options.big_m);
    let mut qp = ActiveSetNode::new(&problem);
    search_built(inst, &problem, &mut qp, options)
}

/// Solves `inst` with the reference engine (clarabel on every node).
pub fn solve_step_reference(inst: &StepInstance, options: &SolveOptions) -> StepOutcome {
    solve_step_with(inst, options, ClarabelNode::new)
}

/// Solves `inst` with the node engine made by `engine`. The instance must be valid.
pub fn solve_step_with<Q: NodeQp>(
    inst: &StepInstance,
    options: &SolveOptions,
    engine: impl FnOnce(&MiqpProblem) -> Q,
) -> StepOutcome {
    let problem = build(inst, options.big_m);
    let mut qp = engine(&problem);
    search_built(inst, &problem, &mut qp, options)
}

/// The search over `problem` (built from `inst`) with the engine `qp` made for it.
fn search_built<Q: NodeQp>(
    inst: &StepInstance,
    problem: &MiqpProblem,
    qp: &mut Q,
    options: &SolveOptions,
) -> StepOutcome {
    let l = &problem.layout;
    // The role of every variable, read off the layout in one pass (each binary is
    // one flag or one level; a search per binary would branch on every comparison).
    let mut role_of = vec![None; problem.n_vars];
    for (k, step) in l.w.iter().enumerate() {
        for (j, v) in step.iter().enumerate() {
            if let Var::Free(i) = *v {
                role_of[i] = Some(Role::Level(k, j));
            }
        }
    }
    for (k, v) in l.xi_v.iter().enumerate() {
        if let Var::Free(i) = *v {
            role_of[i] = Some(Role::SpeedFlag(k));
        }
    }
    for (k, v) in l.xi_e.iter().enumerate() {
        if let Var::Free(i) = *v {
            role_of[i] = Some(Role::GapFlag(k));
        }
    }
    let roles = problem
        .binaries
        .iter()
        .map(|&b| role_of[b].expect("every binary is a flag or a level"))
        .collect();
    let mut candidates = StepCandidates {
        inst,
        problem,
        roles,
        warm_start: options.warm_start.clone(),
    };
    let outcome = branch_and_bound(problem, qp, &mut candidates, options.search);
    let solution = outcome.best.as_ref().map(|(x, _)| candidates.solution(x));
    StepOutcome {
        status: outcome.status,
        solution,
        nodes: outcome.nodes,
        engine_trouble: outcome.engine_trouble,
        engine_fallbacks: outcome.engine_fallbacks,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::miqp::node::NodeOutcome;
    use crate::qp::WarmState;
    use std::rc::Rc;

    /// The fast engine, recording what it is asked: the first relaxation's point and
    /// every fixed solve's values and start (the start kept alive, so that no other
    /// state can take its address).
    struct Recording<'p> {
        inner: ActiveSetNode<'p>,
        root: Option<Vec<f64>>,
        fixed: Vec<(Vec<f64>, Option<Rc<WarmState>>)>,
    }

    impl NodeQp for Recording<'_> {
        type Warm = Rc<WarmState>;

        fn solve(
            &mut self,
            lower: &[f64],
            upper: &[f64],
            warm: Option<&Rc<WarmState>>,
            cutoff: f64,
        ) -> (NodeOutcome, Option<Rc<WarmState>>) {
            let out = self.inner.solve(lower, upper, warm, cutoff);
            if let (None, NodeOutcome::Solved { x, .. }) = (&self.root, &out.0) {
                self.root = Some(x.clone());
            }
            out
        }

        fn solve_fixed(&mut self, values: &[f64], warm: Option<&Rc<WarmState>>) -> NodeOutcome {
            self.fixed.push((values.to_vec(), warm.cloned()));
            self.inner.solve_fixed(values, warm)
        }
    }

    /// An integral root is fixed twice in a row, as the root's rounding and to close the
    /// node: the same solve from the same start, done once.
    #[test]
    fn no_fixed_solve_is_repeated_from_the_same_start() {
        let mut integral_roots = 0;
        for (i, inst) in crate::corpus::corpus(1, 120, 7, 3).iter().enumerate() {
            let problem = build(inst, BigM::Tight);
            let mut qp = Recording {
                inner: ActiveSetNode::new(&problem),
                root: None,
                fixed: Vec::new(),
            };
            search_built(inst, &problem, &mut qp, &SolveOptions::default());
            for (k, (values, start)) in qp.fixed.iter().enumerate() {
                let repeated = qp.fixed[..k].iter().any(|(v, s)| {
                    v == values
                        && match (s, start) {
                            (Some(a), Some(b)) => Rc::ptr_eq(a, b),
                            (None, None) => true,
                            _ => false,
                        }
                });
                assert!(!repeated, "#{i}: fixed solve {k} repeats an earlier one");
            }
            let integral = qp.root.is_some_and(|x| {
                problem
                    .binaries
                    .iter()
                    .all(|&j| (x[j] - x[j].round()).abs() < 1e-6)
            });
            integral_roots += usize::from(integral);
        }
        // The case the test is about.
        assert!(integral_roots >= 5, "{integral_roots} integral roots");
    }
}
