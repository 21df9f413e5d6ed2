//! The fast fit: a grid over the profiled likelihood, its best local maxima polished.
//!
//! Why: the spec's fit runs a three-dimensional quasi-Newton search from 33 fixed starts,
//! some thousand likelihood evaluations per window, and was the largest part of every
//! model-based tick. With the signal variance profiled out ([`super::profile`]) the
//! problem is two-dimensional, and one evaluation of the profile on a five-sample window
//! is a few hundred floating-point operations on the stack. A coarse grid over the whole
//! `(ln ell, ln r)` box sees every basin the spec's starts reach (the lengthscale axis is
//! only 4.6 wide in log units); its best local maxima are then polished, in the spec's
//! coordinates and within the spec's box, by a bounded Newton method with the exact
//! Hessian ([`super::newton`]): all of them to a loose tolerance, which ranks them, then
//! those that could still win to the spec's gradient tolerance. The result is the best
//! polished point: it reaches at least the likelihood the 33 starts reach (the test
//! corpus checks that on every window), and it is a pure function of the window, bit for
//! bit.

use super::fit::GpFitOptions;
use super::kernel::GpHyper;
use super::newton::{newton_in_box, StagedObjective};
use super::optimizer::QuasiNewtonOptions;
use super::profile::{LikelihoodPoint, Profile, ProfilePoint};

/// Grid rows along `ln ell`.
const ROWS: usize = 9;
/// Grid columns along `ln r` (the ratio spans about 26 log units in the spec's box).
const COLS: usize = 14;
/// Grid local maxima polished, best first: at most this many in all ...
const POLISHED: usize = 8;
/// ... and at most this many on one face of the box.
const POLISHED_PER_FACE: usize = 2;
/// Grid points within this (relative to `max(1, |L|)`) of the grid's best are polished
/// too.
const NEAR_BEST: f64 = 0.05;
/// Gradient tolerance of the screening polish: enough to rank the basins.
const SCREEN_TOLERANCE: f64 = 1e-3;
/// Screened optima within this (relative to `max(1, |L|)`) of the best are finished to the
/// fit's tolerance; a screened value is within `~1e-4` of its basin's optimum.
const SCREEN_MARGIN: f64 = 1e-2;
/// Relative likelihood difference below which grid neighbours are one plateau.
const PLATEAU: f64 = 1e-9;
/// Absolute likelihood difference within which two polished optima tie (the one from
/// the better grid point wins).
const TIE_TOLERANCE: f64 = 1e-9;

/// The profiled fit's hyper-parameters, or `None` where the window is longer than the
/// fast path holds (more than sixteen samples) or no grid point can be evaluated. Data
/// and options must be validated.
pub(crate) fn fit_profiled(
    times: &[f64],
    speeds: &[f64],
    options: &GpFitOptions,
) -> Option<GpHyper> {
    match times.len() {
        0 => None,
        1..=5 => search(&Profile::<5>::new(times, speeds, options.bounds), options),
        6..=8 => search(&Profile::<8>::new(times, speeds, options.bounds), options),
        9..=16 => search(&Profile::<16>::new(times, speeds, options.bounds), options),
        _ => None,
    }
}

fn search<const M: usize>(profile: &Profile<M>, options: &GpFitOptions) -> Option<GpHyper> {
    let grid = profile.grid::<ROWS, COLS>();
    let (lower, upper) = options.bounds.log_box();
    let polish = |theta0: [f64; 3], gradient_tolerance: f64| {
        let qn = QuasiNewtonOptions {
            gradient_tolerance,
            max_iterations: options.max_iterations,
        };
        newton_in_box(&NegativeLikelihood(profile), theta0, lower, upper, &qn)
            .map(|m| (-m.value, m.x))
    };
    // Screen every candidate to a loose tolerance, best first.
    let screening = SCREEN_TOLERANCE.max(options.gradient_tolerance);
    let mut screened: Vec<(f64, [f64; 3])> = candidates(&grid)
        .into_iter()
        .filter_map(|(i, j)| grid[i][j])
        .filter_map(|start| polish(options.bounds.clamp(start.hyper).to_theta(), screening))
        .collect();
    screened.sort_by(|a, b| b.0.total_cmp(&a.0));
    let leader = screened.first()?.0;
    // Finish those that could still win to the fit's tolerance.
    let mut best: Option<(f64, [f64; 3])> = None;
    for (value, theta) in screened {
        if value < leader - SCREEN_MARGIN * leader.abs().max(1.0) {
            break;
        }
        let (value, theta) = polish(theta, options.gradient_tolerance).unwrap_or((value, theta));
        if best.is_none_or(|(best_value, _)| value > best_value + TIE_TOLERANCE) {
            best = Some((value, theta));
        }
    }
    best.map(|(_, theta)| options.bounds.hyper_at(&theta))
}

/// What Newton's method minimises: the negative log likelihood in the spec's coordinates.
struct NegativeLikelihood<'a, const M: usize>(&'a Profile<M>);

impl<const M: usize> StagedObjective<3> for NegativeLikelihood<'_, M> {
    type Point = LikelihoodPoint<M>;

    fn value(&self, theta: &[f64; 3]) -> Option<(f64, LikelihoodPoint<M>)> {
        let point = self.0.likelihood_value(theta)?;
        Some((-point.value, point))
    }

    fn derivatives(&self, point: LikelihoodPoint<M>) -> Option<([f64; 3], [[f64; 3]; 3])> {
        let (g, h) = self.0.likelihood_derivatives(&point)?;
        Some((g.map(|v| -v), h.map(|row| row.map(|v| -v))))
    }
}

/// The grid points no neighbour (of the eight) on the same face of the box beats, best
/// first (earlier index on a tie).
///
/// Per face, because an optimum on a face (`sigma_n^2` on a bound, say) often sits just
/// past the edge where the profile enters that face, on a ridge narrower than a grid
/// cell: the grid point beyond the ridge is the face's best but a neighbour off the face
/// beats it. Polished in the box's coordinates it climbs the face to the ridge.
fn local_maxima<const R: usize, const C: usize>(
    grid: &[[Option<ProfilePoint>; C]; R],
) -> Vec<(usize, usize)> {
    let value = |i: usize, j: usize| grid[i][j].map_or(f64::NEG_INFINITY, |p| p.value);
    let mut found = Vec::new();
    for i in 0..R {
        for j in 0..C {
            let Some(p) = grid[i][j] else {
                continue;
            };
            // On a plateau (a window the data explain equally well over a range of
            // noise ratios) values differ by round-off only: a neighbour within it
            // beats the point, so that a plateau yields one candidate, not a dozen.
            let plateau = PLATEAU * p.value.abs().max(1.0);
            let beaten = neighbours(i, j, R, C).any(|(k, l)| {
                grid[k][l].is_some_and(|q| {
                    q.face == p.face
                        && (q.value > p.value + plateau
                            || (q.value >= p.value - plateau && (k, l) < (i, j)))
                })
            });
            if !beaten {
                found.push((i, j));
            }
        }
    }
    found.sort_by(|&(a, b), &(c, d)| {
        value(c, d)
            .total_cmp(&value(a, b))
            .then((a, b).cmp(&(c, d)))
    });
    found
}

/// The grid points to polish: the grid's local maxima, best first, at most
/// [`POLISHED_PER_FACE`] per face; then, up to [`POLISHED`] in all, the other points
/// within [`NEAR_BEST`] of the best, best first.
///
/// The second kind is for long length scales, where the likelihood is nearly flat in
/// `ell` and two local maxima a grid row apart can differ by a few thousandths: the
/// better one's row need not be a grid maximum.
fn candidates<const R: usize, const C: usize>(
    grid: &[[Option<ProfilePoint>; C]; R],
) -> Vec<(usize, usize)> {
    let value = |(i, j): (usize, usize)| grid[i][j].map_or(f64::NEG_INFINITY, |p| p.value);
    // Indexed by `Face as usize`.
    let mut per_face = [0usize; 5];
    let mut chosen = Vec::new();
    for (i, j) in local_maxima(grid) {
        let Some(p) = grid[i][j] else {
            continue;
        };
        let count = &mut per_face[p.face as usize];
        if *count < POLISHED_PER_FACE && chosen.len() < POLISHED {
            *count += 1;
            chosen.push((i, j));
        }
    }
    let Some(best) = chosen.first().map(|&c| value(c)) else {
        return chosen;
    };
    let mut near: Vec<(usize, usize)> = (0..R)
        .flat_map(|i| (0..C).map(move |j| (i, j)))
        .filter(|&c| value(c) >= best - NEAR_BEST * best.abs().max(1.0) && !chosen.contains(&c))
        .collect();
    near.sort_by(|&a, &b| value(b).total_cmp(&value(a)).then(a.cmp(&b)));
    chosen.extend(near.into_iter().take(POLISHED.saturating_sub(chosen.len())));
    chosen
}

/// The up to eight grid neighbours of `(i, j)`.
fn neighbours(
    i: usize,
    j: usize,
    rows: usize,
    cols: usize,
) -> impl Iterator<Item = (usize, usize)> {
    let range = |k: usize, count: usize| k.saturating_sub(1)..(k + 2).min(count);
    range(i, rows)
        .flat_map(move |k| range(j, cols).map(move |l| (k, l)))
        .filter(move |&p| p != (i, j))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::gp::profile::Face;

    fn point(value: f64, face: Face) -> Option<ProfilePoint> {
        let hyper = GpHyper {
            lengthscale: 1.0,
            signal_var: 1.0,
            noise_var: 1.0,
        };
        Some(ProfilePoint { value, face, hyper })
    }

    #[test]
    fn local_maxima_are_found_per_face_best_first() {
        let mut grid = [[point(0.0, Face::Inside); 5]; 4];
        grid[1][1] = point(3.0, Face::Inside);
        grid[3][4] = point(5.0, Face::Inside);
        grid[0][4] = None;
        // A face's best point, beaten by a neighbour on another face.
        grid[0][3] = point(-1.0, Face::NoiseHigh);
        let found = local_maxima(&grid);
        assert_eq!(found[0], (3, 4));
        assert_eq!(found[1], (1, 1));
        assert_eq!(found.last(), Some(&(0, 3)));
        assert!(!found.contains(&(0, 4)), "no value is never a maximum");
        assert!(!found.contains(&(2, 2)), "beaten by (1, 1)");
    }

    #[test]
    fn neighbours_stay_on_the_grid() {
        assert_eq!(neighbours(0, 0, 3, 3).count(), 3);
        assert_eq!(neighbours(1, 1, 3, 3).count(), 8);
        assert_eq!(neighbours(2, 1, 3, 3).count(), 5);
    }
}
