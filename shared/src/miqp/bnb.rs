//! Depth-first branch and bound over a [`NodeQp`].
//!
//! Exactness comes from three rules: a node is pruned only when its relaxation bound is
//! within the optimality gap of the incumbent; a candidate becomes the incumbent only
//! after the caller's `accept` (an independent feasibility check) returns its exact
//! objective; and a node is closed as integral only when the candidate built by fixing
//! its rounded binaries is within the gap of the node's own bound. The work budget is a
//! count of relaxations solved, never a time, so a search is reproducible bit for bit.
//!
//! Search order: depth first, the child on the side the relaxation leans to first
//! (dives reach an incumbent quickly), branching on the earliest fractional binary. Choosing a scenario binary w_j(k) = 1 also sets the other levels of
//! step k to 0.

use super::node::{NodeOutcome, NodeQp};
use super::MiqpProblem;

/// Knobs of the search.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SearchOptions {
    /// Maximum number of relaxations solved (heuristic solves included).
    pub node_budget: u64,
    /// Absolute optimality gap.
    pub gap_abs: f64,
    /// Relative optimality gap.
    pub gap_rel: f64,
}

impl Default for SearchOptions {
    fn default() -> Self {
        Self {
            node_budget: DEFAULT_NODE_BUDGET,
            gap_abs: 1e-9,
            gap_rel: 1e-9,
        }
    }
}

/// The default node budget: enough to prove optimality on every N = 7 instance seen.
pub const DEFAULT_NODE_BUDGET: u64 = 1_000_000;

/// How the search ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SearchStatus {
    /// The incumbent is optimal within the gap.
    Optimal,
    /// No feasible point exists.
    Infeasible,
    /// The node budget ran out first (an incumbent may exist).
    BudgetExhausted,
    /// No feasible point was found, but the engine could not decide some relaxations
    /// (numerical trouble): infeasibility is not proven.
    NumericalError,
}

/// Result of a search.
#[derive(Clone, Debug, PartialEq)]
pub struct SearchOutcome {
    /// How it ended.
    pub status: SearchStatus,
    /// The best accepted point and its exact objective.
    pub best: Option<(Vec<f64>, f64)>,
    /// Relaxations solved.
    pub nodes: u64,
    /// Relaxations the engine could not decide.
    pub engine_trouble: u64,
    /// Relaxations the engine passed to its fallback engine.
    pub engine_fallbacks: u64,
}

struct Node<W> {
    lower: Vec<f64>,
    upper: Vec<f64>,
    parent_bound: f64,
    warm: Option<W>,
}

/// The caller's side of the search: checking candidates and proposing roundings.
pub trait Candidates {
    /// Exact objective of `x` if it is feasible for the original problem, else `None`.
    fn accept(&mut self, x: &[f64]) -> Option<f64>;
    /// Binary values (indexed like `problem.binaries`) to try as an incumbent, derived
    /// from the relaxed point `x`, or `None`.
    fn round(&mut self, x: &[f64]) -> Option<Vec<f64>>;
    /// Binary values of a plan known in advance (the shifted previous plan), or `None`.
    fn initial(&mut self) -> Option<Vec<f64>>;
    /// The value (0 or 1) of binary `i` to explore first at the relaxed point `x`;
    /// by default the side the relaxation leans to.
    fn prefer(&mut self, x: &[f64], binary: usize, problem: &MiqpProblem) -> f64 {
        x[problem.binaries[binary]]
    }
}

struct Search<'a, Q: NodeQp, C: Candidates> {
    problem: &'a MiqpProblem,
    qp: &'a mut Q,
    candidates: &'a mut C,
    options: SearchOptions,
    /// The one-hot groups: the branched scenario binaries of one step each.
    groups: Vec<Vec<usize>>,
    /// The group of each binary (`None` for the emergency flags).
    group_of: Vec<Option<usize>>,
    best: Option<(Vec<f64>, f64)>,
    nodes: u64,
    trouble: u64,
}

impl<Q: NodeQp, C: Candidates> Search<'_, Q, C> {
    fn cutoff(&self) -> f64 {
        match &self.best {
            None => f64::INFINITY,
            Some((_, obj)) => obj - self.options.gap_abs.max(self.options.gap_rel * obj.abs()),
        }
    }

    fn budget_left(&self) -> bool {
        self.nodes < self.options.node_budget
    }

    fn relax(
        &mut self,
        lower: &[f64],
        upper: &[f64],
        warm: Option<&Q::Warm>,
    ) -> (NodeOutcome, Option<Q::Warm>) {
        self.nodes += 1;
        let cutoff = self.cutoff();
        let out = self.qp.solve(lower, upper, warm, cutoff);
        if out.0 == NodeOutcome::Trouble {
            self.trouble += 1;
        }
        out
    }

    /// Solves the problem with every binary fixed to `values`; offers the result.
    /// Returns the accepted objective.
    fn try_fixed(&mut self, values: &[f64], warm: Option<&Q::Warm>) -> Option<f64> {
        if !self.budget_left() {
            return None;
        }
        // No cutoff here: the point is wanted even if it does not improve.
        self.nodes += 1;
        let outcome = self.qp.solve_fixed(values, warm);
        if outcome == NodeOutcome::Trouble {
            self.trouble += 1;
        }
        let NodeOutcome::Solved { x, .. } = outcome else {
            return None;
        };
        let obj = self.candidates.accept(&x)?;
        if self.best.as_ref().is_none_or(|(_, b)| obj < *b) {
            self.best = Some((x, obj));
        }
        Some(obj)
    }

    fn rounded(&self, x: &[f64]) -> Vec<f64> {
        self.problem
            .binaries
            .iter()
            .map(|&j| x[j].round().clamp(0.0, 1.0))
            .collect()
    }

    /// Offers the relaxed point `x` of a node with every binary fixed as an incumbent.
    fn offer(&mut self, x: Vec<f64>) {
        if let Some(obj) = self.candidates.accept(&x) {
            if self.best.as_ref().is_none_or(|(_, b)| obj < *b) {
                self.best = Some((x, obj));
            }
        }
    }

    /// The binary to branch on at the relaxed point `x` of `node`, with its distance
    /// from an integer; `None` if every binary is fixed.
    ///
    /// The earliest fractional binary: the emergency flags in time order, then the
    /// scenario levels in time order. Early decisions shape the whole trajectory;
    /// measured on the seeded corpus this needs fewer nodes than the most fractional
    /// rule (p99 58 vs 97 nodes with two levels). Without a fractional one, the first
    /// free binary.
    fn branching_binary(&self, node: &Node<Q::Warm>, x: &[f64]) -> Option<(usize, f64)> {
        let nb = self.problem.binaries.len();
        let is_free = |i: &usize| node.lower[*i] < node.upper[*i];
        let first_free = (0..nb).find(is_free)?;
        let frac = |i: usize| {
            let v = x[self.problem.binaries[i]];
            (v - v.round()).abs()
        };
        let first = (first_free..nb)
            .filter(is_free)
            .find(|&i| frac(i) >= INTEGRALITY_TOLERANCE);
        Some(match first {
            Some(i) => (i, frac(i)),
            None => (first_free, frac(first_free)),
        })
    }

    /// Whether an integral node (relaxed point `x`, bound `bound`) closes: fixing its
    /// rounding gives a point within the gap of the bound. `root_rounding` is what
    /// fixing the root's rounding gave, not solved again if it is the same.
    fn integral_node_closes(
        &mut self,
        x: &[f64],
        bound: f64,
        warm: Option<&Q::Warm>,
        root_rounding: Option<(Vec<f64>, Option<f64>)>,
    ) -> bool {
        let values = self.rounded(x);
        let tolerance = self.options.gap_abs.max(self.options.gap_rel * bound.abs());
        let fixed = match root_rounding {
            Some((tried, obj)) if tried == values => obj,
            _ => self.try_fixed(&values, warm),
        };
        fixed.is_some_and(|obj| obj - bound <= tolerance)
    }

    fn run(&mut self) -> SearchStatus {
        let nb = self.problem.binaries.len();
        if let Some(values) = self.candidates.initial() {
            self.try_fixed(&values, None);
        }
        // Depth first: at most one waiting sibling per level, and a level per binary.
        let mut stack = Vec::with_capacity(nb + 2);
        stack.push(Node {
            lower: vec![0.0; nb],
            upper: vec![1.0; nb],
            parent_bound: f64::NEG_INFINITY,
            warm: None,
        });
        let mut root = true;
        while let Some(node) = stack.pop() {
            if node.parent_bound >= self.cutoff() {
                continue;
            }
            if !self.budget_left() {
                return SearchStatus::BudgetExhausted;
            }
            let (outcome, warm) = self.relax(&node.lower, &node.upper, node.warm.as_ref());
            let (x, bound) = match outcome {
                NodeOutcome::Infeasible | NodeOutcome::CutOff => continue,
                NodeOutcome::Solved { x, bound } => (x, bound),
                NodeOutcome::Trouble => {
                    // Nothing learnt: split on the first unfixed binary without a bound.
                    if let Some(i) = (0..nb).find(|&i| node.lower[i] < node.upper[i]) {
                        let warm = node.warm.clone();
                        self.push_children(&mut stack, &node, i, 0.5, node.parent_bound, warm);
                    }
                    continue;
                }
            };
            if bound >= self.cutoff() {
                continue;
            }
            // The root's rounding and what fixing it gave (the same solve again, from
            // the same start, gives the same answer: it is not repeated below).
            let mut root_rounding = None;
            if root {
                root = false;
                if let Some(values) = self.candidates.round(&x) {
                    let obj = self.try_fixed(&values, warm.as_ref());
                    root_rounding = Some((values, obj));
                }
            }
            let Some(pick) = self.branching_binary(&node, &x) else {
                self.offer(x);
                continue;
            };
            if pick.1 < INTEGRALITY_TOLERANCE
                && self.integral_node_closes(&x, bound, warm.as_ref(), root_rounding)
            {
                continue;
            }
            let v = self.candidates.prefer(&x, pick.0, self.problem);
            self.push_children(&mut stack, &node, pick.0, v, bound, warm);
        }
        match self.best {
            Some(_) => SearchStatus::Optimal,
            None => SearchStatus::Infeasible,
        }
    }

    /// Pushes both children of `node` split on binary `i`; the side `value` leans to is
    /// pushed last, so it is explored first.
    fn push_children(
        &self,
        stack: &mut Vec<Node<Q::Warm>>,
        node: &Node<Q::Warm>,
        i: usize,
        value: f64,
        bound: f64,
        warm: Option<Q::Warm>,
    ) {
        let mut down = Node {
            lower: node.lower.clone(),
            upper: node.upper.clone(),
            parent_bound: bound,
            warm: warm.clone(),
        };
        down.upper[i] = 0.0;
        let mut up = Node {
            lower: node.lower.clone(),
            upper: node.upper.clone(),
            parent_bound: bound,
            warm,
        };
        up.lower[i] = 1.0;
        if let Some(g) = self.group_of[i] {
            for &other in &self.groups[g] {
                if other != i {
                    up.upper[other] = 0.0;
                }
            }
        }
        if value >= 0.5 {
            stack.push(down);
            stack.push(up);
        } else {
            stack.push(up);
            stack.push(down);
        }
    }
}

/// Below this distance from 0 or 1 a relaxed binary counts as integral.
pub const INTEGRALITY_TOLERANCE: f64 = 1e-6;

/// Runs the branch and bound on `problem` with node engine `qp`.
pub fn branch_and_bound<Q: NodeQp, C: Candidates>(
    problem: &MiqpProblem,
    qp: &mut Q,
    candidates: &mut C,
    options: SearchOptions,
) -> SearchOutcome {
    if problem.infeasible_by_presolve {
        return SearchOutcome {
            status: SearchStatus::Infeasible,
            best: None,
            nodes: 0,
            engine_trouble: 0,
            engine_fallbacks: 0,
        };
    }
    // One-hot groups among the binaries: the scenario binaries of one step.
    let mut binary_of = vec![None; problem.n_vars];
    for (i, &var) in problem.binaries.iter().enumerate() {
        binary_of[var] = Some(i);
    }
    let mut group_of = vec![None; problem.binaries.len()];
    let mut groups = Vec::with_capacity(problem.layout.w.len());
    for step in &problem.layout.w {
        let members: Vec<usize> = step
            .iter()
            .filter_map(|v| match v {
                crate::step::mld::Var::Free(j) => binary_of[*j],
                crate::step::mld::Var::Const(_) => None,
            })
            .collect();
        if members.is_empty() {
            continue;
        }
        for &m in &members {
            group_of[m] = Some(groups.len());
        }
        groups.push(members);
    }
    let mut search = Search {
        problem,
        qp,
        candidates,
        options,
        groups,
        group_of,
        best: None,
        nodes: 0,
        trouble: 0,
    };
    let status = search.run();
    let status = match (status, &search.best) {
        (SearchStatus::BudgetExhausted, _) => SearchStatus::BudgetExhausted,
        (_, Some(_)) => SearchStatus::Optimal,
        (_, None) if search.trouble > 0 => SearchStatus::NumericalError,
        (_, None) => SearchStatus::Infeasible,
    };
    SearchOutcome {
        status,
        best: search.best,
        nodes: search.nodes,
        engine_trouble: search.trouble,
        engine_fallbacks: search.qp.fallbacks(),
    }
}
