//! One-dimensional minimisation of a function that may have no value at
//! some points (an unstable or refused setting): a scan of the interval for
//! the best valid point, then Brent's method (golden sections with
//! parabolic steps) in the bracket around it.

/// The least value of `f` found on `[lo, hi]`: `(x, f(x))`, or `None` if no
/// scanned point has a value. `scan` points (at least 3) are tried evenly,
/// then Brent's method refines the bracket around the best of them until
/// the bracket is narrower than `tol` (absolute, in `x`). A point where `f`
/// is `None` counts as +∞.
pub fn minimize(
    f: &(dyn Fn(f64) -> Option<f64> + Sync),
    lo: f64,
    hi: f64,
    scan: usize,
    tol: f64,
) -> Option<Minimum> {
    let n = scan.max(3) - 1;
    let xs: Vec<f64> = (0..=n)
        .map(|i| lo + (hi - lo) * i as f64 / n as f64)
        .collect();
    let fs: Vec<Option<f64>> = xs.iter().map(|&x| f(x)).collect();
    let (i, fi) = fs
        .iter()
        .enumerate()
        .filter_map(|(i, v)| v.filter(|v| v.is_finite()).map(|v| (i, v)))
        .min_by(|a, b| a.1.total_cmp(&b.1))?;
    let (a, b) = (xs[i.saturating_sub(1)], xs[(i + 1).min(n)]);
    let g = |x: f64| f(x).filter(|v| v.is_finite()).unwrap_or(f64::INFINITY);
    let (x, fx, evals) = brent(&g, a, b, xs[i], fi, tol);
    Some(Minimum {
        x,
        value: fx,
        at_bound: at_bound(x, lo, hi, tol),
        evaluations: xs.len() + evals,
    })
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

/// Brent's minimisation on `[a, b]` starting from `x` (with `f(x) = fx`)
/// until the bracket is narrower than `2·tol`: `(x, f(x), evaluations)`.
/// Golden-section steps where a parabola through the last three points is
/// not trusted (Brent 1973, ch. 5).
fn brent(
    f: &dyn Fn(f64) -> f64,
    mut a: f64,
    mut b: f64,
    x0: f64,
    f0: f64,
    tol: f64,
) -> (f64, f64, usize) {
    const GOLD: f64 = 0.381_966_011_250_105_1;
    let (mut x, mut w, mut v) = (x0, x0, x0);
    let (mut fx, mut fw, mut fv) = (f0, f0, f0);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    let mut evals = 0;
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        let tol1 = tol.max(1e-12 * x.abs());
        let tol2 = 2.0 * tol1;
        if (x - m).abs() <= tol2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol1 && fx.is_finite() && fw.is_finite() && fv.is_finite() {
            // Parabola through (v, fv), (w, fw), (x, fx).
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            }
            q = q.abs();
            if p.abs() < (0.5 * q * e).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < tol2 || b - u < tol2 {
                    d = if x < m { tol1 } else { -tol1 };
                }
                golden = false;
            }
        }
        if golden {
            e = if x < m { b - x } else { a - x };
            d = GOLD * e;
        }
        let u = if d.abs() >= tol1 {
            x + d
        } else {
            x + tol1.copysign(d)
        };
        let fu = f(u);
        evals += 1;
        if fu <= fx {
            if u < x {
                b = x;
            } else {
                a = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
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
