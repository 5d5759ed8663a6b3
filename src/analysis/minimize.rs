//! One-dimensional minimisation of a function that may have no value at
//! some points (an unstable or refused setting): a scan of the interval for
//! the best valid point, then Brent's method (golden sections with
//! parabolic steps) in the bracket around it. Used by the optimisers'
//! line searches (the study layer's optimiser) and the paper's queries.

use rayon::prelude::*;

/// The least value of `f` found on `[lo, hi]`: `(x, f(x))`, or `None` if no
/// scanned point has a value. `scan` points (at least 3) are tried evenly,
/// in parallel; then Brent's method refines the bracket around the best of
/// them, seeded with its neighbours, until it is a few times `tol`
/// (absolute, in `x`) wide. A best point on an end is settled by one probe
/// just inside: if the function does not fall there, the end is the
/// minimum. A point where `f` is `None` counts as +∞.
pub fn minimize(
    f: &(dyn Fn(f64) -> Option<f64> + Sync),
    lo: f64,
    hi: f64,
    scan: usize,
    tol: f64,
) -> Option<Minimum> {
    let xs = scan_points(lo, hi, scan);
    let n = xs.len() - 1;
    let g = |x: f64| f(x).filter(|v| v.is_finite()).unwrap_or(f64::INFINITY);
    let fs: Vec<f64> = xs.par_iter().map(|&x| g(x)).collect();
    let (i, fi) = fs
        .iter()
        .copied()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let (l, h) = (i.saturating_sub(1), (i + 1).min(n));
    let mut evaluations = xs.len();
    let seeds = if i == 0 || i == n {
        let inward = if i == 0 {
            xs[0] + 2.0 * tol
        } else {
            xs[n] - 2.0 * tol
        };
        let f_in = g(inward);
        evaluations += 1;
        if f_in >= fi {
            return Some(Minimum {
                x: xs[i],
                value: fi,
                at_bound: Some(if i == 0 { Bound::Lower } else { Bound::Upper }),
                evaluations,
            });
        }
        let other = if i == 0 { h } else { l };
        [(inward, f_in), (xs[i], fi), (xs[other], fs[other])]
    } else {
        [(xs[i], fi), (xs[l], fs[l]), (xs[h], fs[h])]
    };
    let (x, value, evals) = brent(&g, (xs[l], xs[h]), seeds, tol);
    Some(Minimum {
        x,
        value,
        at_bound: at_bound(x, lo, hi, tol),
        evaluations: evaluations + evals,
    })
}

/// The points [`minimize`] scans on `[lo, hi]` for `scan` (at least 3),
/// evenly spaced, both ends included.
pub fn scan_points(lo: f64, hi: f64, scan: usize) -> Vec<f64> {
    let n = scan.max(3) - 1;
    (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .collect()
}

/// What [`minimize`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Minimum {
    /// Where the least value is.
    pub x: f64,
    /// The least value.
    pub value: f64,
    /// The least value sits on an end of the interval searched, so the
    /// function may still fall beyond it.
    pub at_bound: Option<Bound>,
    /// How many times the function was evaluated.
    pub evaluations: usize,
}

/// Which end of a search interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Bound {
    /// The lower end.
    Lower,
    /// The upper end.
    Upper,
}

impl Bound {
    /// "lower" or "upper".
    pub fn word(self) -> &'static str {
        match self {
            Bound::Lower => "lower",
            Bound::Upper => "upper",
        }
    }
}

/// Whether `x` is within `tol` of an end of `[lo, hi]`.
fn at_bound(x: f64, lo: f64, hi: f64, tol: f64) -> Option<Bound> {
    if x - lo <= tol {
        Some(Bound::Lower)
    } else if hi - x <= tol {
        Some(Bound::Upper)
    } else {
        None
    }
}

/// Most iterations of one Brent search (it stops at the tolerance long
/// before).
const BRENT_ITERATIONS: usize = 100;

/// Brent's minimisation (golden section with parabolic steps; Brent 1973,
/// as in Numerical Recipes' `brent`) of `f` on `(a, b)` from `seeds`: the
/// best point so far, then two others near it. Stops when the bracket is
/// within `4 tol` around the best point: `(x, f(x), evaluations)`.
/// Non-finite values (invalid settings) only allow golden steps.
fn brent(
    f: &dyn Fn(f64) -> f64,
    (mut a, mut b): (f64, f64),
    seeds: [(f64, f64); 3],
    tol: f64,
) -> (f64, f64, usize) {
    const CGOLD: f64 = 0.381_966_011_250_105_1;
    let [(mut x, mut fx), (mut w, mut fw), (mut v, mut fv)] = seeds;
    // A parabolic step may be tried at once: the seeds are near points.
    let mut e: f64 = b - a;
    let mut d: f64 = 0.0;
    let mut evals = 0;
    for _ in 0..BRENT_ITERATIONS {
        let xm = 0.5 * (a + b);
        let tol2 = 2.0 * tol;
        if (x - xm).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol && fx.is_finite() && fw.is_finite() && fv.is_finite() {
            let r = (x - w) * (fx - fv);
            let q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            let mut q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            let e_before = e;
            e = d;
            if p.abs() < (0.5 * q * e_before).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = tol.copysign(xm - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x >= xm { a - x } else { b - x };
            d = CGOLD * e;
        }
        let u = if d.abs() >= tol {
            x + d
        } else {
            x + tol.copysign(d)
        };
        let fu = f(u);
        evals += 1;
        if fu <= fx {
            if u >= x {
                a = x;
            } else {
                b = x;
            }
            (v, fv) = (w, fw);
            (w, fw) = (x, fx);
            (x, fx) = (u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv) = (w, fw);
                (w, fw) = (u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx, evals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_a_parabola_vertex() {
        let f = |x: f64| Some((x - 0.3).powi(2) + 2.0);
        let m = minimize(&f, -1.0, 2.0, 9, 1e-9).expect("a minimum");
        assert!((m.x - 0.3).abs() < 1e-7, "{m:?}");
        assert!((m.value - 2.0).abs() < 1e-12);
        assert_eq!(m.at_bound, None);
        assert!(m.evaluations < 40, "{m:?}");
    }

    #[test]
    fn skips_points_without_a_value_and_flags_a_bound() {
        // Valid only for x ≥ 0.5, falling to the upper end.
        let f = |x: f64| (x >= 0.5).then_some(-x);
        let m = minimize(&f, 0.0, 1.0, 9, 1e-9).expect("a minimum");
        assert!((m.x - 1.0).abs() < 1e-8, "{m:?}");
        assert_eq!(m.at_bound, Some(Bound::Upper));
        assert!(minimize(&|_| None, 0.0, 1.0, 9, 1e-9).is_none());
    }
}
