//! Contour lines of a function sampled on a grid, by marching squares
//! (written here; no crate needed): each cell whose four corners all have
//! a value is cut where the level crosses its edges, linearly between the
//! corners, and a cell whose corners alternate above and below the level
//! (a saddle) is resolved by the mean of its corners. A cell with a corner
//! that has no value (an invalid point of a map) has no contour.

/// A piece of a contour line: its two ends, in the axes' values.
pub type Segment = ((f64, f64), (f64, f64));

/// The pieces of the contour `f = level` of `values` sampled on the grid
/// `xs × ys` (row by row: `values[j * xs.len() + i]` at `(xs[i], ys[j])`;
/// `None` where there is no value).
pub fn contour(xs: &[f64], ys: &[f64], values: &[Option<f64>], level: f64) -> Vec<Segment> {
    let nx = xs.len();
    let mut out = Vec::new();
    if nx < 2 || ys.len() < 2 || values.len() != nx * ys.len() {
        return out;
    }
    for j in 0..ys.len() - 1 {
        for i in 0..nx - 1 {
            let at = |di: usize, dj: usize| values[(j + dj) * nx + i + di];
            // Corners anticlockwise from the lower left.
            let (Some(a), Some(b), Some(c), Some(d)) = (at(0, 0), at(1, 0), at(1, 1), at(0, 1))
            else {
                continue;
            };
            let corners = [
                ((xs[i], ys[j]), a),
                ((xs[i + 1], ys[j]), b),
                ((xs[i + 1], ys[j + 1]), c),
                ((xs[i], ys[j + 1]), d),
            ];
            out.extend(cell(&corners, level));
        }
    }
    out
}

/// The contour pieces in one cell of four corners (anticlockwise).
fn cell(corners: &[((f64, f64), f64); 4], level: f64) -> Vec<Segment> {
    let above = |k: usize| corners[k].1 > level;
    // Where the level crosses edge k (from corner k to corner k+1), if it does.
    let cross = |k: usize| {
        let (p, u) = corners[k];
        let (q, v) = corners[(k + 1) % 4];
        if above(k) == above((k + 1) % 4) {
            return None;
        }
        let t = (level - u) / (v - u);
        Some((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)))
    };
    let hits: Vec<(usize, (f64, f64))> = (0..4).filter_map(|k| Some((k, cross(k)?))).collect();
    match hits.as_slice() {
        [(_, p), (_, q)] => vec![(*p, *q)],
        [(_, p0), (_, p1), (_, p2), (_, p3)] => {
            // A saddle (corners alternate): the centre, the mean of the
            // corners, joins corners 0 and 2 when it is on their side, and
            // the lines then cut off corners 1 and 3; else the reverse.
            let centre = corners.iter().map(|c| c.1).sum::<f64>() / 4.0;
            if (centre > level) == above(0) {
                vec![(*p0, *p1), (*p2, *p3)]
            } else {
                vec![(*p0, *p3), (*p1, *p2)]
            }
        }
        _ => Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_cone_gives_points_on_its_circle() {
        // f = x² + y² on a fine grid: every end of every piece of f = 1 lies
        // on the unit circle to the interpolation's error.
        let xs: Vec<f64> = (0..=40).map(|i| -2.0 + 0.1 * f64::from(i)).collect();
        let values: Vec<Option<f64>> = xs
            .iter()
            .flat_map(|&y| xs.iter().map(move |&x| Some(x * x + y * y)))
            .collect();
        let pieces = contour(&xs, &xs, &values, 1.0);
        assert!(pieces.len() > 40);
        for (p, q) in pieces {
            for (x, y) in [p, q] {
                assert!((x.hypot(y) - 1.0).abs() < 5e-3, "{x} {y}");
            }
        }
    }

    #[test]
    fn a_saddle_is_cut_by_its_centre() {
        // Corners 0 and 2 above 1, 1 and 3 below; the centre (1.25) is above:
        // the lines cut off corners 1 and 3.
        let xs = [0.0, 1.0];
        // Row by row: (0,0) = 2, (1,0) = 0, (0,1) = 0, (1,1) = 3.
        let values = [Some(2.0), Some(0.0), Some(0.0), Some(3.0)];
        let pieces = contour(&xs, &xs, &values, 1.0);
        let want = [
            ((0.5, 0.0), (1.0, 1.0 / 3.0)),
            ((1.0 / 3.0, 1.0), (0.0, 0.5)),
        ];
        assert_eq!(pieces.len(), 2);
        for (got, want) in pieces.iter().zip(want) {
            for (g, w) in [(got.0, want.0), (got.1, want.1)] {
                assert!(
                    (g.0 - w.0).abs() < 1e-12 && (g.1 - w.1).abs() < 1e-12,
                    "{got:?}"
                );
            }
        }
    }

    #[test]
    fn a_cell_with_no_value_has_no_contour() {
        let xs = [0.0, 1.0];
        let values = [Some(0.0), Some(2.0), None, Some(2.0)];
        assert!(contour(&xs, &xs, &values, 1.0).is_empty());
    }
}
