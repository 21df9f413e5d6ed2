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
    let roles = problem
        .binaries
        .iter()
        .map(|&b| {
            let is = |v: &Var| *v == Var::Free(b);
            if let Some(k) = l.xi_e.iter().position(is) {
                Role::GapFlag(k)
            } else if let Some(k) = l.xi_v.iter().position(is) {
                Role::SpeedFlag(k)
            } else {
                let (k, j) =
                    l.w.iter()
                        .enumerate()
                        .find_map(|(k, step)| step.iter().position(is).map(|j| (k, j)))
                        .expect("every binary is a flag or a level");
                Role::Level(k, j)
            }
        })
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
