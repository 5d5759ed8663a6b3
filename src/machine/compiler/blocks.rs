//! The algebraic network `(I − M) Y = N` solved by its strongly connected
//! blocks: the unknowns (the linear elements' outputs) ordered so that each
//! block reads only blocks before it, each block solved once its inputs are
//! known. A chain of inverters is a chain of blocks of one, substituted in
//! turn; only a loop (the airplane's K2 loop) is a block of several, solved
//! by LU. So the cost grows with the board's wires, not with the cube of
//! its size, and memory with the rows' lengths.

use std::collections::BTreeMap;

use nalgebra::DMatrix;

use crate::machine::limits::{MAX_LOOP_ELEMENTS, MAX_PROGRAM_TERMS};
use crate::machine::program::Row;

/// One unknown's equation `Y_k = Σ m[k] · Y + Σ n[k] · basis`: its row of
/// `M` over the unknowns and of `N` over the basis (repeated indices add).
#[derive(Debug, Clone, Default)]
pub(super) struct Equation {
    /// `(unknown, coefficient)` pairs.
    pub m: Vec<(usize, f64)>,
    /// `(basis index, coefficient)` pairs.
    pub n: Vec<(usize, f64)>,
}

/// The solution: each unknown's row over the basis, and `det(I − M)`.
#[derive(Debug, Clone)]
pub(super) struct Solution {
    /// Row of each unknown, in the equations' order.
    pub rows: Vec<Row>,
    /// The determinant of `I − M` (the product of the blocks').
    pub determinant: f64,
    /// The entries of `rows` in all.
    pub terms: usize,
}

/// Why a block of the network was not solved; each names an unknown of
/// the block (its first).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum BlockError {
    /// The block has no unique finite solution (loop gain exactly 1).
    Singular(usize),
    /// The block (one algebraic loop) has more than [`MAX_LOOP_ELEMENTS`]
    /// unknowns: its dense solve would cost their cube.
    TooLarge {
        /// The block's first unknown.
        first: usize,
        /// Its number of unknowns.
        size: usize,
    },
    /// The rows solved so far, this block's included, hold more than
    /// [`MAX_PROGRAM_TERMS`] entries in all.
    TooManyTerms(usize),
}

/// Solves the equations block by block, or says why the first block that
/// could not be solved was not.
pub(super) fn solve(equations: &[Equation]) -> Result<Solution, BlockError> {
    let edges: Vec<Vec<usize>> = equations
        .iter()
        .map(|e| {
            e.m.iter()
                .filter(|(_, c)| *c != 0.0)
                .map(|(j, _)| *j)
                .collect()
        })
        .collect();
    let mut rows: Vec<Option<Row>> = vec![None; equations.len()];
    let mut determinant = 1.0;
    let blocks = blocks(&edges);
    if let Some(big) = blocks.iter().find(|b| b.len() > MAX_LOOP_ELEMENTS) {
        return Err(BlockError::TooLarge {
            first: big[0],
            size: big.len(),
        });
    }
    let mut terms = 0;
    for block in blocks {
        let (solved, det) = solve_block(equations, &block, &rows)?;
        terms += solved.iter().map(|r| r.0.len()).sum::<usize>();
        if terms > MAX_PROGRAM_TERMS {
            return Err(BlockError::TooManyTerms(block[0]));
        }
        determinant *= det;
        for (k, row) in block.into_iter().zip(solved) {
            rows[k] = Some(row);
        }
    }
    Ok(Solution {
        rows: rows
            .into_iter()
            .map(|r| r.expect("every unknown is in a block"))
            .collect(),
        determinant,
        terms,
    })
}

/// One block's rows over the basis and its determinant, from the rows of
/// the unknowns it reads outside it (all solved), or why not: no unique
/// finite solution, or a right-hand side of more than
/// [`MAX_PROGRAM_TERMS`] entries.
fn solve_block(
    equations: &[Equation],
    block: &[usize],
    solved: &[Option<Row>],
) -> Result<(Vec<Row>, f64), BlockError> {
    let local: BTreeMap<usize, usize> = block.iter().enumerate().map(|(i, &k)| (k, i)).collect();
    let s = block.len();
    let mut a = DMatrix::<f64>::identity(s, s);
    let mut rhs: Vec<BTreeMap<usize, f64>> = vec![BTreeMap::new(); s];
    for (i, &k) in block.iter().enumerate() {
        for &(b, c) in &equations[k].n {
            *rhs[i].entry(b).or_insert(0.0) += c;
        }
        // A coefficient of 0 (a pot at 0) reads nothing, and is no edge.
        for &(j, c) in equations[k].m.iter().filter(|(_, c)| *c != 0.0) {
            match local.get(&j) {
                Some(&l) => a[(i, l)] -= c,
                None => {
                    let row = solved[j]
                        .as_ref()
                        .expect("blocks come after what they read");
                    for &(b, v) in &row.0 {
                        *rhs[i].entry(b).or_insert(0.0) += c * v;
                    }
                }
            }
        }
    }
    if s == 1 && a[(0, 0)] == 1.0 {
        // One unknown not reading itself: substituted, exactly.
        let row = Row(rhs[0]
            .iter()
            .filter(|(_, c)| **c != 0.0)
            .map(|(b, c)| (*b, *c))
            .collect());
        return Ok((vec![row], 1.0));
    }
    let columns: Vec<usize> = {
        let mut all: Vec<usize> = rhs.iter().flat_map(|r| r.keys().copied()).collect();
        all.sort_unstable();
        all.dedup();
        all
    };
    if s * columns.len() > MAX_PROGRAM_TERMS {
        return Err(BlockError::TooManyTerms(block[0]));
    }
    let mut nn = DMatrix::<f64>::zeros(s, columns.len());
    for (i, r) in rhs.iter().enumerate() {
        for (c, &b) in columns.iter().enumerate() {
            nn[(i, c)] = r.get(&b).copied().unwrap_or(0.0);
        }
    }
    let lu = a.lu();
    let determinant = lu.determinant();
    let y = lu
        .solve(&nn)
        .filter(|y| y.iter().all(|v| v.is_finite()))
        .ok_or(BlockError::Singular(block[0]))?;
    let rows = (0..s)
        .map(|i| {
            Row(columns
                .iter()
                .enumerate()
                .map(|(c, &b)| (b, y[(i, c)]))
                .filter(|(_, v)| *v != 0.0)
                .collect())
        })
        .collect();
    Ok((rows, determinant))
}

/// The strongly connected blocks of the graph `edges` (node `k` reads the
/// nodes `edges[k]`), each sorted, every block after the blocks it reads
/// (Tarjan's algorithm, with an explicit stack so a long chain cannot
/// overflow the call stack).
pub(super) fn blocks(edges: &[Vec<usize>]) -> Vec<Vec<usize>> {
    let mut t = Tarjan::new(edges.len());
    let mut out = Vec::new();
    for root in 0..edges.len() {
        if t.index[root] != UNSEEN {
            continue;
        }
        t.enter(root);
        while let Some((v, e)) = t.calls.pop() {
            if let Some(&w) = edges[v].get(e) {
                t.calls.push((v, e + 1));
                if t.index[w] == UNSEEN {
                    t.enter(w);
                } else if t.on_stack[w] {
                    t.low[v] = t.low[v].min(t.index[w]);
                }
                continue;
            }
            if t.low[v] == t.index[v] {
                out.push(t.pop_block(v));
            }
            if let Some(&(u, _)) = t.calls.last() {
                t.low[u] = t.low[u].min(t.low[v]);
            }
        }
    }
    out
}

/// A node Tarjan's search has not reached.
const UNSEEN: usize = usize::MAX;

/// The state of Tarjan's search.
struct Tarjan {
    /// Order of discovery of each node.
    index: Vec<usize>,
    /// The least discovery order reachable from each node.
    low: Vec<usize>,
    /// Whether each node is on `stack`.
    on_stack: Vec<bool>,
    /// Nodes of blocks not yet closed.
    stack: Vec<usize>,
    /// The search's call stack: a node and its next edge.
    calls: Vec<(usize, usize)>,
    /// The next discovery order.
    next: usize,
}

impl Tarjan {
    fn new(n: usize) -> Self {
        Tarjan {
            index: vec![UNSEEN; n],
            low: vec![0; n],
            on_stack: vec![false; n],
            stack: Vec::new(),
            calls: Vec::new(),
            next: 0,
        }
    }

    /// Discovers node `v` and calls on it.
    fn enter(&mut self, v: usize) {
        self.index[v] = self.next;
        self.low[v] = self.next;
        self.next += 1;
        self.stack.push(v);
        self.on_stack[v] = true;
        self.calls.push((v, 0));
    }

    /// The block whose root is `v`, sorted, taken off the stack.
    fn pop_block(&mut self, v: usize) -> Vec<usize> {
        let mut block = Vec::new();
        while let Some(w) = self.stack.pop() {
            self.on_stack[w] = false;
            block.push(w);
            if w == v {
                break;
            }
        }
        block.sort_unstable();
        block
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Dense `(I − M)⁻¹ N` by nalgebra, for comparison.
    fn dense(equations: &[Equation], nb: usize) -> DMatrix<f64> {
        let nl = equations.len();
        let mut a = DMatrix::<f64>::identity(nl, nl);
        let mut nn = DMatrix::<f64>::zeros(nl, nb);
        for (k, e) in equations.iter().enumerate() {
            for &(j, c) in &e.m {
                a[(k, j)] -= c;
            }
            for &(b, c) in &e.n {
                nn[(k, b)] += c;
            }
        }
        a.lu().solve(&nn).unwrap()
    }

    #[test]
    fn blocks_come_after_what_they_read_and_loops_are_one_block() {
        // 0 reads 1 and 2; 1 and 2 read each other; 2 reads 3.
        let edges = vec![vec![1, 2], vec![2], vec![1, 3], vec![]];
        assert_eq!(blocks(&edges), vec![vec![3], vec![1, 2], vec![0]]);
    }

    #[test]
    fn a_chain_and_a_loop_agree_with_the_dense_solve() {
        // A chain of inverters feeding a two-unknown loop with gain 0.6,
        // and a unknown reading itself (a summer with its own output at 0.5).
        let mut eq = vec![Equation::default(); 6];
        eq[0].n = vec![(0, 2.0), (1, -1.0)];
        eq[1].m = vec![(0, -1.0)];
        eq[2].m = vec![(1, -1.0), (3, 0.6)];
        eq[3].m = vec![(2, -1.0)];
        eq[3].n = vec![(2, 0.25)];
        eq[4].m = vec![(4, 0.5), (3, 1.0)];
        eq[5].m = vec![(4, 1.0), (4, 1.0)];
        // A coefficient of 0 (a pot at 0) on an unknown solved later.
        eq[0].m = vec![(5, 0.0)];
        let s = solve(&eq).unwrap();
        let d = dense(&eq, 3);
        for (k, row) in s.rows.iter().enumerate() {
            for b in 0..3 {
                assert!((row.coef(b) - d[(k, b)]).abs() <= 1e-14, "Y{k}[{b}]");
            }
        }
        // det(I − M): the loop's 1 + 0.6 and the self-read's 1 − 0.5.
        assert!((s.determinant - 1.6 * 0.5).abs() <= 1e-15);
    }

    #[test]
    fn a_loop_of_gain_one_is_refused_naming_its_block() {
        let mut eq = vec![Equation::default(); 3];
        eq[0].n = vec![(0, 1.0)];
        eq[1].m = vec![(2, 1.0), (0, 1.0)];
        eq[2].m = vec![(1, 1.0)];
        assert_eq!(solve(&eq).unwrap_err(), BlockError::Singular(1));
    }

    #[test]
    fn a_loop_past_the_limit_is_refused_before_it_is_solved() {
        // A ring of n unknowns, each half the one before.
        let n = MAX_LOOP_ELEMENTS + 1;
        let mut eq = vec![Equation::default(); n];
        for (k, e) in eq.iter_mut().enumerate() {
            e.m = vec![((k + n - 1) % n, 0.5)];
            e.n = vec![(0, 1.0)];
        }
        assert_eq!(
            solve(&eq).unwrap_err(),
            BlockError::TooLarge { first: 0, size: n }
        );
        eq.pop();
        eq[0].m = vec![(n - 2, 0.5)];
        // Y = 1 + Y/2 around the ring: 2 on each.
        let s = solve(&eq).unwrap();
        assert!((s.rows[7].coef(0) - 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_long_chain_does_not_overflow_the_stack() {
        let n = 200_000;
        let mut eq = vec![Equation::default(); n];
        eq[0].n = vec![(0, 1.0)];
        for (k, e) in eq.iter_mut().enumerate().skip(1) {
            e.m = vec![(k - 1, -1.0)];
        }
        let s = solve(&eq).unwrap();
        assert_eq!(s.rows[n - 1].coef(0), -1.0);
    }
}
