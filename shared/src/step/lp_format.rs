//! A step problem in the LP file format, for solvers outside this project.
//!
//! Why: the speed target is a ratio against an independent commercial-grade MIQP
//! solver on the *same* problem. Re-deriving the formulation in another language would
//! test two formulations, not two solvers; writing out the very [`MiqpProblem`] our search
//! solves (after the same presolve and big-M values) compares the solvers alone. The LP
//! format (CPLEX's, read by Gurobi, CPLEX, Xpress, SCIP and HiGHS) holds a QP with a
//! diagonal quadratic objective, linear rows and binaries, which is all a step problem is.
//!
//! Every number is written in the shortest form that reads back to the same `f64`, so the
//! file is the problem bit for bit. Variables are free (the problem's limits are rows)
//! except the branched binaries, in [0, 1], and the objective's constant is the cost of a
//! variable fixed at 1. A problem that presolve proved infeasible
//! gets one row that no point satisfies, so a reader finds it infeasible too.

use std::fmt::Write;

use super::mld::{MiqpProblem, RowList, Var};

/// The name of variable `i` in the written file: its role and step, e.g. `u_0`, `v_3`,
/// `w_2_4` (level 2 at step 4); `x<i>` for any variable the layout does not name.
pub fn variable_names(problem: &MiqpProblem) -> Vec<String> {
    let mut names: Vec<String> = (0..problem.n_vars).map(|i| format!("x{i}")).collect();
    let l = &problem.layout;
    let mut name = |slots: &[Var], role: &str| {
        for (k, slot) in slots.iter().enumerate() {
            if let Var::Free(i) = *slot {
                names[i] = format!("{role}_{k}");
            }
        }
    };
    name(&l.u, "u");
    name(&l.dd, "dd");
    name(&l.dv, "dv");
    name(&l.a, "a");
    name(&l.v, "v");
    name(&l.xi_e, "xie");
    name(&l.xi_v, "xiv");
    name(&l.xi_big_e, "xiE");
    for (k, levels) in l.w.iter().enumerate() {
        for (j, slot) in levels.iter().enumerate() {
            if let Var::Free(i) = *slot {
                names[i] = format!("w_{j}_{k}");
            }
        }
    }
    names
}

/// Name of the one variable of the contradiction row of a presolve-infeasible problem.
const CONTRADICTION: &str = "presolve_contradiction";

/// Name of the variable, fixed at 1, whose cost is the objective's constant.
pub const OBJECTIVE_CONSTANT: &str = "objective_constant";

impl MiqpProblem {
    /// The problem in LP format: minimise `sum quad x^2 + lin x + constant` subject to the
    /// equality and `<=` rows, every variable free but the binaries. `title` goes into a
    /// comment on the first line (control characters become spaces, and it is cut at
    /// the line limit). Rows are named `c_eq_<i>` and `c_le_<i>`, in the problem's order
    /// (a name must not start with `e`, which LP readers take for an exponent).
    pub fn to_lp(&self, title: &str) -> String {
        let names = variable_names(self);
        let mut out = String::with_capacity(64 * (self.eq.len() + self.ineq.len() + 8));
        // Writing to a String cannot fail, hence the ignored results below.
        let title: String = title
            .chars()
            .map(|c| if c.is_control() { ' ' } else { c })
            .take(LINE_LIMIT)
            .collect();
        let _ = writeln!(out, "\\ {title}");
        out.push_str("Minimize\n obj:");
        let mut any = false;
        for (i, &l) in self.lin.iter().enumerate() {
            if l != 0.0 {
                push_term(&mut out, l, &names[i], !any);
                any = true;
            }
        }
        // The constant is the coefficient of a variable fixed at 1: readers differ on
        // constants in the objective (Gurobi 14 drops them without a word, which the
        // comparison in tests/benches/commercial_ratio.py found), none on a fixed variable.
        let has_quad = self.quad.iter().any(|&q| q != 0.0);
        let constant_term = self.constant != 0.0 || !(any || has_quad);
        if constant_term {
            push_term(&mut out, self.constant, OBJECTIVE_CONSTANT, !any);
            any = true;
        }
        if has_quad {
            out.push_str(if any { " + [" } else { " [" });
            let mut first = true;
            for (i, &q) in self.quad.iter().enumerate() {
                if q != 0.0 {
                    // LP format halves the bracket: [ 2q x ^ 2 ] / 2 is q x^2 (2q is exact).
                    push_term(&mut out, 2.0 * q, &format!("{} ^ 2", names[i]), first);
                    first = false;
                }
            }
            out.push_str(" ] / 2");
        }
        out.push_str("\nSubject To\n");
        push_rows(&mut out, &self.eq, &names, "c_eq_", "=");
        push_rows(&mut out, &self.ineq, &names, "c_le_", "<=");
        // A row on constants alone never reaches a solver (presolve checks it), but should
        // one appear, the format needs a variable in it: the contradiction variable, at 0.
        let empty_row = self.eq.iter().chain(&self.ineq).any(|r| r.terms.is_empty());
        if self.infeasible_by_presolve {
            let _ = writeln!(out, " presolve: 1e0 {CONTRADICTION} >= 1e0");
        }
        out.push_str("Bounds\n");
        let mut binary = vec![false; self.n_vars];
        for &b in &self.binaries {
            binary[b] = true;
        }
        for (i, name) in names.iter().enumerate() {
            if !binary[i] {
                let _ = writeln!(out, " {name} free");
            }
        }
        if constant_term {
            let _ = writeln!(out, " {OBJECTIVE_CONSTANT} = 1e0");
        }
        if self.infeasible_by_presolve || empty_row {
            let _ = writeln!(out, " {CONTRADICTION} = 0");
        }
        if !self.binaries.is_empty() {
            out.push_str("Binaries\n");
            for &b in &self.binaries {
                let _ = writeln!(out, " {}", names[b]);
            }
        }
        out.push_str("End\n");
        out
    }
}

/// Longest a line may grow before the next term goes on a new line. A term or a right-
/// hand side adds at most about 60 characters (a 24-character number, a name, signs), so
/// lines stay under 255 characters, the shortest limit among LP readers.
const LINE_LIMIT: usize = 180;

/// A new line if the current one is past [`LINE_LIMIT`] (a statement may continue on
/// the next line anywhere between its tokens).
fn wrap(out: &mut String) {
    let line_start = out.rfind('\n').map_or(0, |i| i + 1);
    if out.len() - line_start > LINE_LIMIT {
        out.push('\n');
    }
}

/// ` + c name` or ` - |c| name` (no sign before the first term of a positive `c`); on a
/// new line when the current one is long. Every number of a step problem is finite
/// (the instance is validated), which the format needs: it has no NaN.
fn push_term(out: &mut String, c: f64, name: &str, first: bool) {
    debug_assert!(c.is_finite(), "{name}: {c}");
    wrap(out);
    let sign = if c < 0.0 {
        " - "
    } else if first {
        " "
    } else {
        " + "
    };
    let _ = write!(out, "{sign}{:e} {name}", c.abs());
}

/// Every row of `rows` as ` <prefix><i>: terms <sense> rhs`.
fn push_rows(out: &mut String, rows: &RowList, names: &[String], prefix: &str, sense: &str) {
    for (r, row) in rows.iter().enumerate() {
        let _ = write!(out, " {prefix}{r}:");
        if row.terms.is_empty() {
            let _ = write!(out, " 0 {CONTRADICTION}");
        }
        for (k, &(j, c)) in row.terms.iter().enumerate() {
            push_term(out, c, &names[j], k == 0);
        }
        debug_assert!(row.rhs.is_finite(), "{prefix}{r}: {}", row.rhs);
        wrap(out);
        let _ = writeln!(out, " {sense} {:e}", row.rhs);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::step::mld::build;
    use crate::step::reach::BigM;
    use std::collections::HashMap;

    /// What a reader of the file learns: the problem, with rows as (terms by name, rhs).
    #[derive(Debug, Default, PartialEq)]
    struct Read {
        lin: HashMap<String, f64>,
        quad: HashMap<String, f64>,
        constant: f64,
        eq: Vec<(Vec<(String, f64)>, f64)>,
        le: Vec<(Vec<(String, f64)>, f64)>,
        ge: Vec<(Vec<(String, f64)>, f64)>,
        free: Vec<String>,
        fixed_zero: Vec<String>,
        fixed_one: Vec<String>,
        binaries: Vec<String>,
    }

    /// Why [`read`] refused a file.
    #[derive(Debug, PartialEq, thiserror::Error)]
    enum ReadError {
        /// A row with fewer than three tokens.
        #[error("row {0}")]
        ShortRow(String),
        /// A token that should have been a number.
        #[error("not a number: {0}")]
        Number(String),
        /// A row's sense that is not `=`, `<=` or `>=`.
        #[error("sense {0}")]
        Sense(String),
        /// A bound that is not `free`, `= 0` or `= 1e0`.
        #[error("bound {0}")]
        Bound(String),
        /// A line before the first section.
        #[error("text outside a section: {0}")]
        OutsideSection(String),
        /// The objective without its `obj:` label.
        #[error("objective without its label: {0}")]
        ObjectiveLabel(String),
        /// A `[ ... ]` not followed by `/ 2`.
        #[error("bracket not halved")]
        BracketNotHalved,
        /// A term in the bracket that is not a square.
        #[error("square of {0}")]
        Square(String),
        /// The file ends without `End`.
        #[error("no End")]
        NoEnd,
    }

    /// `token` as a number.
    fn number(token: &str) -> Result<f64, ReadError> {
        token
            .parse()
            .map_err(|_| ReadError::Number(token.to_string()))
    }

    /// A reader for the subset of the LP format that [`MiqpProblem::to_lp`] writes,
    /// written from the format's description (signs, `[ ... ] / 2`, sections), not from
    /// the writer: every token it does not expect is an error.
    fn read(text: &str) -> Result<Read, ReadError> {
        let mut r = Read::default();
        let mut section = "";
        let mut objective = String::new();
        let mut lines = text.lines().peekable();
        while let Some(line) = lines.next() {
            if line.starts_with('\\') {
                continue;
            }
            match line.trim() {
                s @ ("Minimize" | "Subject To" | "Bounds" | "Binaries") => {
                    section = s;
                    continue;
                }
                "End" => {
                    read_objective(&objective, &mut r)?;
                    // A variable fixed at 1 adds its cost to the constant.
                    for one in &r.fixed_one {
                        r.constant += r.lin.remove(one).unwrap_or(0.0);
                    }
                    return Ok(r);
                }
                _ => {}
            }
            if section == "Minimize" {
                // The objective may run over several lines: read it whole at the end.
                objective.push_str(line);
                objective.push(' ');
                continue;
            }
            // So may a row: a line that starts with a sign or a sense continues the one
            // before.
            let mut joined = String::new();
            if section == "Subject To" {
                while lines
                    .peek()
                    .is_some_and(|l| l.trim_start().starts_with(['+', '-', '<', '>', '=']))
                {
                    joined.push(' ');
                    joined.push_str(lines.next().unwrap_or_default());
                }
            }
            let whole = format!("{line}{joined}");
            read_statement(section, &whole, &mut r)?;
        }
        Err(ReadError::NoEnd)
    }

    /// One whole statement `line` of `section` (not the objective's) into `r`.
    fn read_statement(section: &str, line: &str, r: &mut Read) -> Result<(), ReadError> {
        let (label, body) = match line.split_once(':') {
            Some((l, b)) if section != "Bounds" && section != "Binaries" => (l.trim(), b),
            _ => ("", line),
        };
        let tokens: Vec<&str> = body.split_whitespace().collect();
        match section {
            "Subject To" => read_row(label, &tokens, r)?,
            "Bounds" => match tokens.as_slice() {
                [n, "free"] => r.free.push((*n).to_string()),
                [n, "=", "0"] => r.fixed_zero.push((*n).to_string()),
                [n, "=", "1e0"] => r.fixed_one.push((*n).to_string()),
                t => return Err(ReadError::Bound(format!("{t:?}"))),
            },
            "Binaries" => r.binaries.extend(tokens.iter().map(|t| (*t).to_string())),
            _ => return Err(ReadError::OutsideSection(line.to_string())),
        }
        Ok(())
    }

    /// The row `label: terms <sense> rhs` (as tokens) into `r`.
    fn read_row(label: &str, tokens: &[&str], r: &mut Read) -> Result<(), ReadError> {
        let n = tokens.len();
        if n < 3 {
            return Err(ReadError::ShortRow(label.to_string()));
        }
        let rhs = number(tokens[n - 1])?;
        let mut terms = Vec::new();
        let mut sign = 1.0;
        let mut i = 0;
        while i < n - 2 {
            match tokens[i] {
                "+" => sign = 1.0,
                "-" => sign = -1.0,
                t => {
                    let c = number(t)?;
                    terms.push((tokens[i + 1].to_string(), sign * c));
                    sign = 1.0;
                    i += 1;
                }
            }
            i += 1;
        }
        match tokens[n - 2] {
            "=" => r.eq.push((terms, rhs)),
            "<=" => r.le.push((terms, rhs)),
            ">=" => r.ge.push((terms, rhs)),
            s => return Err(ReadError::Sense(s.to_string())),
        }
        Ok(())
    }

    /// The objective `obj: terms` into `r`.
    fn read_objective(text: &str, r: &mut Read) -> Result<(), ReadError> {
        let Some(("obj", body)) = text.split_once(':').map(|(l, b)| (l.trim(), b)) else {
            return Err(ReadError::ObjectiveLabel(text.to_string()));
        };
        let tokens: Vec<&str> = body.split_whitespace().collect();
        let mut sign = 1.0;
        let mut in_bracket = false;
        let mut i = 0;
        while i < tokens.len() {
            match tokens[i] {
                "+" => sign = 1.0,
                "-" => sign = -1.0,
                "[" => in_bracket = true,
                "]" => {
                    if tokens.get(i + 1..i + 3) != Some(&["/", "2"]) {
                        return Err(ReadError::BracketNotHalved);
                    }
                    in_bracket = false;
                    i += 2;
                }
                number_token => {
                    let c = number(number_token)?;
                    match tokens.get(i + 1).copied() {
                        Some(n) if !matches!(n, "+" | "-" | "]") => {
                            if in_bracket {
                                if tokens.get(i + 2..i + 4) != Some(&["^", "2"]) {
                                    return Err(ReadError::Square(n.to_string()));
                                }
                                *r.quad.entry(n.into()).or_default() += sign * c / 2.0;
                                i += 3;
                            } else {
                                *r.lin.entry(n.into()).or_default() += sign * c;
                                i += 1;
                            }
                        }
                        _ => r.constant += sign * c,
                    }
                    sign = 1.0;
                }
            }
            i += 1;
        }
        Ok(())
    }

    fn rows_by_name(rows: &RowList, names: &[String]) -> Vec<(Vec<(String, f64)>, f64)> {
        rows.iter()
            .map(|row| {
                let terms = row
                    .terms
                    .iter()
                    .map(|&(j, c)| (names[j].clone(), c))
                    .collect();
                (terms, row.rhs)
            })
            .collect()
    }

    #[test]
    fn the_file_reads_back_as_the_same_problem_bit_for_bit() {
        let mut checked = 0;
        // N = 12 with five levels: long chance rows, which must wrap.
        for (horizon, levels) in [(7, 1), (7, 2), (7, 3), (12, 5)] {
            for inst in crate::corpus::corpus(11, 40, horizon, levels) {
                let problem = build(&inst, BigM::Tight);
                if problem.infeasible_by_presolve {
                    continue;
                }
                let names = variable_names(&problem);
                let unique: std::collections::HashSet<_> = names.iter().collect();
                assert_eq!(unique.len(), names.len(), "names must be unique");
                let text = problem.to_lp("corpus instance");
                assert!(
                    text.lines().all(|l| l.len() <= 255),
                    "a line over 255 characters"
                );
                let back = read(&text).unwrap();
                for (i, name) in names.iter().enumerate() {
                    assert_eq!(back.lin.get(name).copied().unwrap_or(0.0), problem.lin[i]);
                    assert_eq!(back.quad.get(name).copied().unwrap_or(0.0), problem.quad[i]);
                }
                let known = |n: &String| names.contains(n);
                assert!(back.lin.keys().chain(back.quad.keys()).all(known));
                for (terms, _) in back.eq.iter().chain(&back.le) {
                    assert!(terms.iter().map(|(n, _)| n).all(known));
                }
                assert!(
                    !back.quad.is_empty(),
                    "every step problem has a quadratic cost"
                );
                assert_eq!(back.constant, problem.constant);
                let constant_variable = (problem.constant != 0.0).then_some(OBJECTIVE_CONSTANT);
                assert_eq!(back.fixed_one, Vec::from_iter(constant_variable));
                assert_eq!(back.eq, rows_by_name(&problem.eq, &names));
                assert_eq!(back.le, rows_by_name(&problem.ineq, &names));
                assert!(back.ge.is_empty() && back.fixed_zero.is_empty());
                let binaries: Vec<String> =
                    problem.binaries.iter().map(|&b| names[b].clone()).collect();
                assert_eq!(back.binaries, binaries);
                let mut declared = back.free.clone();
                declared.extend(binaries);
                declared.sort();
                let mut all = names.clone();
                all.sort();
                assert_eq!(declared, all, "every variable is free or a binary, once");
                checked += 1;
            }
        }
        assert!(checked > 100, "only {checked} instances checked");
    }

    #[test]
    fn a_presolve_infeasible_problem_is_written_infeasible() {
        // A vehicle far above v_max cannot brake under it in one step: the reachable
        // interval of v(1) is empty.
        let mut inst = crate::corpus::corpus(1, 1, 7, 3).remove(0);
        inst.v0 = inst.params.v_max + 100.0;
        let infeasible = build(&inst, BigM::Tight);
        assert!(infeasible.infeasible_by_presolve);
        let back = read(&infeasible.to_lp("infeasible")).unwrap();
        assert_eq!(back.ge, vec![(vec![(CONTRADICTION.to_string(), 1.0)], 1.0)]);
        assert_eq!(back.fixed_zero, vec![CONTRADICTION.to_string()]);
    }

    #[test]
    fn the_reader_refuses_what_the_format_does_not_say() {
        assert!(read("Minimize\n obj: 1e0 x + [ 2e0 x ^ 2 ]\nEnd\n").is_err());
        assert!(read("Minimize\n obj: 1e0 x\nSubject To\n c: 1e0 x <> 2\nEnd\n").is_err());
        let ok = read("Minimize\n obj: - 2e0 x + [ 3e0 x ^ 2 ] / 2 - 5e-1\nEnd\n").unwrap();
        assert_eq!((ok.lin["x"], ok.quad["x"], ok.constant), (-2.0, 1.5, -0.5));
    }
}
